//! What the monitor accumulates over a run, and `report.json`.
//!
//! [`Recorder`] takes one tick at a time and every event; [`Recorder::finish`] gives the
//! [`Report`]. Everything in the report except `wall_time` (and `origin`, the path the scenario
//! was read from) depends only on the messages, so two lockstep runs of one scenario and seed
//! give the same report apart from those fields.
//!
//! This file is the report's format (every field of `report.json`); `report/recorder.rs` builds
//! it.

use crate::check::{CarPose, Checker, Other};
use ipc_types::{AgentEvent, EventKind, PlanStats, StopReason, TrajectoryPoint};
use scenarios::Scenario;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

mod recorder;

pub use recorder::Recorder;

/// A time in seconds to the nanosecond. Times on the bus are `tick * dt`, and `dt` (0.04) has
/// no exact binary form, so tick 303 is 12.120000000000001 s; the report says 12.12. Times past
/// a million seconds are left as they are (no run is that long, and the product would lose
/// digits).
pub fn clean_time(t: f64) -> f64 {
    if t.abs() < 1e6 {
        (t * 1e9).round() / 1e9
    } else {
        t
    }
}

/// A collision: the first tick of a contact between a car and something else.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CollisionRecord {
    /// Tick of first contact.
    pub tick: u64,
    /// Simulated time of first contact, s.
    pub time: f64,
    /// The car (the lower id of two cars).
    pub agent: u32,
    /// What it touched.
    pub other: Other,
    /// Where, m.
    pub x: f64,
    /// Where, m.
    pub y: f64,
}

/// An approach: a car closer to an obstacle or a wall than the planner's clearance
/// (`planner.clearance`) without touching it, from the tick it came inside to the tick it left.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ApproachRecord {
    /// Tick it came inside the clearance.
    pub tick: u64,
    /// Simulated time of that tick, s.
    pub time: f64,
    /// The car.
    pub agent: u32,
    /// What it came close to (an obstacle or the wall).
    pub other: Other,
    /// The closest it came while inside, m.
    pub distance: f64,
    /// When it came closest, s.
    pub closest_at: f64,
}

/// An agent event as the report lists it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRecord {
    /// Tick.
    pub tick: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Who.
    pub agent: u32,
    /// `goal_reached`, `emergency_stop`, `collision_warning`, ...
    pub kind: &'static str,
    /// The other agent involved, if any.
    pub other: Option<u32>,
    /// Where, m.
    pub x: f64,
    /// Where, m.
    pub y: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Kind-specific numbers (see `ipc_types::EventKind`).
    pub values: [f64; 3],
    /// For an emergency stop, why: `no_safe_plan`, `inner_conflict`, `stops_too`, `both_stop`,
    /// `stale_agent` (`ipc_types::StopReason`).
    pub reason: Option<&'static str>,
    /// The reason given.
    pub text: String,
}

/// A smallest distance and between whom.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Separation {
    /// Footprint-to-footprint distance, m (0 on contact).
    pub distance: f64,
    /// The car.
    pub agent: u32,
    /// The other car or obstacle.
    pub other: Other,
    /// When, s.
    pub time: f64,
}

/// How far a car was from where its latest published trajectory said it would be.
///
/// Others plan around that trajectory, so this is the error they inherit: zero when the
/// agent's prediction model is the world's (the default), a few millimetres at a coarser
/// prediction step, and what a real robot's model mismatch costs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingError {
    /// Rear-axle distance between the car and its trajectory at the same time, m.
    pub distance: f64,
    /// The car.
    pub agent: u32,
    /// When, s.
    pub time: f64,
}

/// A planning agent's cycles (from its `agent/<id>/stats` topic).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanningReport {
    /// Planning cycles.
    pub cycles: u32,
    /// Mean wall-clock time of a cycle, ms (wall clock: differs between identical runs).
    pub mean_cycle_ms: f64,
    /// 99th-percentile cycle time, ms (wall clock).
    pub p99_cycle_ms: f64,
    /// Tree extensions, all cycles.
    pub extensions: u64,
    /// Closed-loop steps simulated, all cycles.
    pub steps_simulated: u64,
    /// Largest tree.
    pub max_tree_size: u32,
    /// Tree size after the last cycle.
    pub final_tree_size: u32,
    /// Cycles in which newly sensed obstacles changed the plan.
    pub replans_new_obstacles: u32,
    /// Cycles that found no plan at all.
    pub failed_cycles: u32,
    /// Cycles whose plan does not end in the goal region: no path to it known yet, or none at
    /// all (a goal walled off from the start counts every cycle, where `failed_cycles` stays 0
    /// as long as a safe plan short of it exists).
    pub cycles_without_goal_path: u32,
    /// Real time: cycles whose plan came after its start and was dropped (0 in lockstep).
    pub late_cycles: u32,
    /// Real time: planning ticks passed over because the cycle before was still running.
    pub skipped_ticks: u32,
    /// Real time: the mean time the tree was allowed to grow, ms (0 in lockstep).
    pub mean_budget_ms: f64,
}

/// One agent's line of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentReport {
    /// Robot id.
    pub id: u32,
    /// Priority (lower is more important).
    pub priority: u32,
    /// `route` (tracks its scripted route), `follower` (a formation follower: plans with CL-RRT
    /// toward its slot) or `planner` (plans with CL-RRT toward its goal).
    pub mode: &'static str,
    /// Whether it reached its goal region.
    pub reached_goal: bool,
    /// When, s.
    pub time_to_goal: Option<f64>,
    /// Distance driven, m.
    pub path_length: f64,
    /// Emergency stops it made.
    pub emergency_stops: u32,
    /// Collision warnings it raised.
    pub warnings: u32,
    /// Times it gave way to a higher-priority or scripted agent.
    pub yields: u32,
    /// Other agents it found silent (stale trajectories).
    pub stale_reports: u32,
    /// Declared dead by the world (its agent stopped commanding).
    pub dead: bool,
    /// Where it ended: x, y, theta.
    pub final_pose: [f64; 3],
    /// Distance from its goal centre at the end, m.
    pub final_goal_distance: f64,
    /// Trajectories of it the monitor received (one per planning cycle).
    pub trajectories: u64,
    /// Its messages (trajectories, events, planning statistics, commands) that never reached
    /// the monitor: gaps in their sequence numbers. Not 0 means the figures above miss what
    /// they carried (a buffer overflowed, or a link between hosts dropped them).
    pub messages_lost: u64,
    /// Its largest distance from its latest published trajectory, m (None before it
    /// published one that covers a tick it drove).
    pub max_tracking_error: Option<f64>,
    /// Its planner's figures, if it plans.
    pub planning: Option<PlanningReport>,
    /// Its longest stuck spell, s: standing short of its goal while every other car near it
    /// stood too (0 when never, and for a route follower; see `monitor::stuck`).
    pub longest_stuck: f64,
}

/// The run as a whole, the figures of the paper's Tables 5 and 6.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// Every agent reached its goal and nothing collided.
    pub success: bool,
    /// Agents at their goal.
    pub agents_at_goal: u32,
    /// Agents in the run.
    pub agents: u32,
    /// Time until the last agent reached its goal, s (None if one did not).
    pub makespan: Option<f64>,
    /// Sum of the agents' travel times to their goals, s, over those that arrived (None if none
    /// did).
    pub sum_of_travel_times: Option<f64>,
    /// Collisions.
    pub collisions: u32,
    /// Emergency stops.
    pub emergency_stops: u32,
    /// Collision warnings.
    pub warnings: u32,
    /// Yields (an agent gave way to another).
    pub yields: u32,
    /// Agents stuck for at least 10 s at a time ([`AgentReport::longest_stuck`]).
    pub stuck_agents: u32,
    /// Approaches inside the planner's clearance ([`ApproachRecord`]).
    pub approaches: u32,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// Where it was loaded from.
    pub origin: String,
    /// Its seed.
    pub seed: u64,
    /// `lockstep` or `realtime`.
    pub clock: String,
    /// `simulated` or `external`.
    pub world: String,
    /// Whether the run ended normally (all done or duration reached) rather than being cut short.
    pub complete: bool,
    /// Ticks observed: truth frames from tick 0 (the start) to the last, one more than the
    /// world's steps (its log's `last_tick`).
    pub ticks: u64,
    /// The first tick this monitor saw: 0 for the launcher's own; an observer attached mid-run
    /// saw only the ticks from there (`complete` then says the run ended normally, not that
    /// everything in it was watched).
    pub first_tick: Option<u64>,
    /// Simulated seconds.
    pub sim_time: f64,
    /// Wall-clock seconds the monitor ran (the only field that differs between identical runs).
    pub wall_time: f64,
    /// Run figures.
    pub summary: RunSummary,
    /// Per agent.
    pub agents: Vec<AgentReport>,
    /// Every collision.
    pub collisions: Vec<CollisionRecord>,
    /// The planner's clearance from obstacles and walls, m (`planner.clearance`).
    pub clearance: f64,
    /// Every approach inside it.
    pub approaches: Vec<ApproachRecord>,
    /// Every emergency stop.
    pub emergency_stops: Vec<EventRecord>,
    /// Every collision warning and stability-margin violation.
    pub warnings: Vec<EventRecord>,
    /// Every agent event, in order.
    pub events: Vec<EventRecord>,
    /// Smallest distance between two cars.
    pub min_separation: Option<Separation>,
    /// Smallest distance between a car and an obstacle.
    pub min_obstacle_clearance: Option<Separation>,
    /// Largest distance of a car from its own published trajectory ([`TrackingError`]).
    pub max_tracking_error: Option<TrackingError>,
    /// Agents declared dead.
    pub dead_agents: Vec<u32>,
    /// The formation error per follower, if the scenario has a `[formation]`.
    pub formation: Option<crate::formation::FormationReport>,
}
