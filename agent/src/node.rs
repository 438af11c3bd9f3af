//! The agent's lifecycle without the bus: start, process one tick, stop.
//!
//! The bus loop ([`crate::run`]) feeds [`Agent::process`] one [`TickInput`] per state message and
//! sends what the [`TickOutput`] holds. Time is whatever the input says, so lockstep, real time
//! and replay drive the same code.
//!
//! An agent with a `route` tracks it ([`crate::tracking`]); one without plans with CL-RRT
//! ([`crate::planner`]) on every planning tick and drives the committed plan with the
//! [`PlanExecutor`]. Each cycle is rooted where the committed plan puts the car at the next
//! planning tick, so the new plan takes over exactly there; when no safe continuation remains
//! the car brakes along its committed path and an emergency-stop event says why.

use crate::coordination::{Coordinator, Flags, Motion, Note, StopCall};
use crate::executor::PlanExecutor;
use crate::formation::Follower;
use crate::planner::{
    ClRrt, CycleResult, ExtensionBudget, Knowledge, PlanState, PlannerError, PlannerStatus,
    TerminationCondition, WallClockBudget,
};
use crate::tracking::{controllers, RouteTracker, TrackerError};
use ipc_types::{
    is_plan_tick, AgentEvent, EventKind, Header, PlanStats, StopReason, Trajectory, TrajectoryPoint,
};
use scenarios::{AgentSpec, Obstacle, OnGoal, Scenario};
use std::time::Duration;
use vehicle::{Actuation, CarState};

/// Below this speed a car in its goal region counts as stopped there.
pub const AT_REST: f64 = 0.05;

/// How much planning a cycle may do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Budget {
    /// A fixed number of extensions (lockstep: reproducible).
    Extensions(u32),
    /// A wall-clock budget (real time).
    WallClock(Duration),
}

impl Budget {
    /// The scenario's budget for a clock mode: extensions in lockstep, `budget_ms` in real time.
    pub fn for_scenario(scenario: &Scenario, lockstep: bool) -> Self {
        if lockstep {
            Budget::Extensions(scenario.planner.extensions)
        } else {
            Budget::WallClock(Duration::from_secs_f64(scenario.planner.budget_ms / 1e3))
        }
    }
}

/// What one tick brings.
#[derive(Debug, Clone)]
pub struct TickInput {
    /// The control tick.
    pub tick: u64,
    /// Its simulated time, s.
    pub time: f64,
    /// The car's measured state.
    pub state: CarState,
    /// Whether this is a planning tick.
    pub plan_due: bool,
    /// Obstacles sensed since the last tick, positioned at the given time.
    pub perception: Option<(Vec<Obstacle>, f64)>,
}

/// What one tick decides.
#[derive(Debug, Clone, Default)]
pub struct TickOutput {
    /// The command for this tick (absent once finished).
    pub command: Option<(Actuation, f64)>,
    /// A newly committed trajectory to publish.
    pub trajectory: Option<Trajectory>,
    /// Events to publish.
    pub events: Vec<AgentEvent>,
    /// The planning cycle's figures, on planning ticks of a planning agent.
    pub stats: Option<PlanStats>,
    /// The agent is done: it has reached its goal and will command no more.
    pub finished: bool,
}

/// A planning agent's parts.
#[derive(Debug)]
struct Planning {
    planner: ClRrt,
    executor: PlanExecutor,
    knowledge: Knowledge,
    coordinator: Coordinator,
    budget: Budget,
    /// Set after the first cycle: later cycles root on the committed plan.
    planned: bool,
    /// The car is braking on an emergency stop.
    stopping: bool,
    /// The coordination flags raised by the last cycle.
    flags: Flags,
    /// Its role if it follows a formation's leader (SPEC 7).
    follower: Option<Follower>,
    /// A follower's leader has finished (a follower does not finish before it).
    leader_done: bool,
    /// The last emergency stop reported (reason and the agent it was for).
    last_stop: Option<(StopReason, u32)>,
    /// The car has driven on a plan (faster than [`MOVING`]) since that stop.
    moved_since_stop: bool,
    /// Consecutive cycles standing still with a plan that goes nowhere.
    stuck_cycles: u32,
}

/// A car faster than this (m/s) is moving again after an emergency stop.
const MOVING: f64 = 0.3;

/// A plan ending within this (m) of a car at rest takes it nowhere.
const STUCK_RADIUS: f64 = 0.5;

/// How far (m) the car may be from where its committed plan predicted before the next plan is
/// rooted at the measured state (see `plan_cycle`). Below the clearance the planner keeps from
/// obstacles when its model is not exact (`PREDICTION_CLEARANCE`, 3 cm), so that what the car
/// drifts within one planning period on top of it still fits. Not smaller: a fresh tree every
/// cycle (a car far unlike its model drifts a centimetre a period) left a test car circling
/// past its goal.
const RESYNC_DISTANCE: f64 = 0.02;

/// Planning cycles going nowhere after which a car counts as stuck (1 s at 10 Hz).
const STUCK_CYCLES: u32 = 10;

/// Sampling widths of a stuck car, as factors of the scenario's (`sigma_theta`, `r`): samples
/// all around and further out.
const STUCK_WIDEN: [f64; 2] = [4.0, 1.5];

/// How the agent drives.
#[derive(Debug)]
enum Mode {
    /// Follows its route (the scenario's `route`).
    Route(Box<RouteTracker>),
    /// Plans with CL-RRT.
    Plan(Box<Planning>),
}

/// One robot.
#[derive(Debug)]
pub struct Agent {
    spec: AgentSpec,
    on_goal: OnGoal,
    mode: Mode,
    control_dt: f64,
    rates: (f64, f64),
    started: bool,
    finished: bool,
    margin_warned: bool,
    buffer: Vec<TrajectoryPoint>,
}

/// Why an agent could not start.
#[derive(Debug, thiserror::Error)]
pub enum AgentStartError {
    /// The id is not in the scenario.
    #[error("agent {0} is not in the scenario (its agents are {1:?})")]
    UnknownId(u32, Vec<u32>),
    /// Its controllers or route could not be built.
    #[error("agent {id}: {source}")]
    Tracker {
        /// The agent.
        id: u32,
        /// Why.
        source: TrackerError,
    },
    /// Its planner could not be built.
    #[error("agent {id}: {source}")]
    Planner {
        /// The agent.
        id: u32,
        /// Why.
        source: PlannerError,
    },
}

impl Agent {
    /// Starts agent `id` of `scenario`, planning with `budget` if it has no route.
    pub fn start(scenario: &Scenario, id: u32, budget: Budget) -> Result<Self, AgentStartError> {
        let spec = scenario.agent(id).cloned().ok_or_else(|| {
            AgentStartError::UnknownId(id, scenario.agents.iter().map(|a| a.id).collect())
        })?;
        let mode = match &spec.route {
            Some(route) => {
                let mut points = vec![[spec.start.x, spec.start.y]];
                points.extend(route.iter().copied());
                let tracker = RouteTracker::new(
                    &spec,
                    &scenario.control,
                    points,
                    scenario.control_period(),
                    scenario.timing.physics_dt,
                )
                .map_err(|source| AgentStartError::Tracker { id, source })?;
                Mode::Route(Box::new(tracker))
            }
            None => {
                let mut planner = ClRrt::new(&spec, scenario)
                    .map_err(|source| AgentStartError::Planner { id, source })?;
                if matches!(budget, Budget::WallClock(_)) {
                    planner.keep_clearance(crate::planner::REALTIME_CLEARANCE);
                }
                let (guidance, speed) = controllers(&spec, &scenario.control).map_err(|e| {
                    AgentStartError::Tracker {
                        id,
                        source: TrackerError::Config(e),
                    }
                })?;
                let coordinator = Coordinator::new(scenario, id).ok_or_else(|| {
                    AgentStartError::UnknownId(id, scenario.agents.iter().map(|a| a.id).collect())
                })?;
                Mode::Plan(Box::new(Planning {
                    planner,
                    executor: PlanExecutor::new(guidance, speed, scenario.control_period()),
                    knowledge: Knowledge::new(scenario.world.bounds),
                    coordinator,
                    budget,
                    planned: false,
                    stopping: false,
                    flags: Flags::Down,
                    follower: Follower::from_scenario(scenario, id),
                    leader_done: false,
                    last_stop: None,
                    moved_since_stop: false,
                    stuck_cycles: 0,
                }))
            }
        };
        Ok(Self {
            spec,
            on_goal: scenario.on_goal,
            mode,
            control_dt: scenario.control_period(),
            rates: (scenario.timing.control_hz, scenario.timing.plan_hz),
            started: false,
            finished: false,
            margin_warned: false,
            buffer: Vec::with_capacity(ipc_types::TRAJECTORY_CAPACITY),
        })
    }

    /// The spec it runs.
    pub fn spec(&self) -> &AgentSpec {
        &self.spec
    }

    /// True once it reached its goal.
    pub fn finished(&self) -> bool {
        self.finished
    }

    /// Whether it plans (no route) rather than tracks.
    pub fn plans(&self) -> bool {
        matches!(self.mode, Mode::Plan(_))
    }

    /// Takes another agent's published trajectory (validated by the caller). A route tracker
    /// ignores it: scripted traffic neither yields nor stops.
    pub fn hear(&mut self, trajectory: &Trajectory) {
        if let Mode::Plan(p) = &mut self.mode {
            p.coordinator.hear(trajectory);
        }
    }

    /// The planner's current tree as line segments (empty for a route tracker), for drawing.
    pub fn tree_edges(&self) -> Vec<([f64; 2], [f64; 2])> {
        match &self.mode {
            Mode::Plan(p) => p.planner.tree_edges(),
            Mode::Route(_) => Vec::new(),
        }
    }

    fn event(&self, kind: EventKind, input: &TickInput) -> AgentEvent {
        AgentEvent {
            header: Header {
                sim_time: input.time,
                tick: input.tick,
                ..Header::default()
            },
            agent: self.spec.id,
            kind: kind as u32,
            x: input.state.x,
            y: input.state.y,
            theta: input.state.theta,
            v: input.state.v,
            ..AgentEvent::default()
        }
    }

    fn trajectory(
        &self,
        input: &TickInput,
        points: &[TrajectoryPoint],
        extra_flags: u32,
    ) -> Trajectory {
        let scripted = matches!(self.mode, Mode::Route(_));
        let mut t = Trajectory {
            header: Header {
                sim_time: input.time,
                tick: input.tick,
                ..Header::default()
            },
            agent: self.spec.id,
            priority: self.spec.priority,
            flags: extra_flags | if scripted { Trajectory::SCRIPTED } else { 0 },
            length: self.spec.vehicle.length,
            width: self.spec.vehicle.width,
            rear_overhang: self.spec.vehicle.rear_overhang,
            ..Trajectory::default()
        };
        t.set_points(points);
        t
    }

    /// The time of the first planning tick after `tick`.
    fn next_plan_time(&self, tick: u64) -> f64 {
        let (control_hz, plan_hz) = self.rates;
        let mut k = tick + 1;
        while !is_plan_tick(k, control_hz, plan_hz) {
            k += 1;
        }
        k as f64 * self.control_dt
    }

    /// Processes one tick.
    pub fn process(&mut self, input: &TickInput) -> TickOutput {
        let mut out = TickOutput::default();
        if self.finished {
            out.finished = true;
            return out;
        }
        if !self.started {
            self.started = true;
            let mut e = self.event(EventKind::Started, input);
            let plans = self.plans();
            e.value = if plans { 1.0 } else { 0.0 };
            e.set_text(if plans {
                "planning with CL-RRT"
            } else {
                "tracking its route"
            });
            out.events.push(e);
        }
        let s = input.state;
        // A follower stays in formation until its leader is done, and then its goal is its
        // final slot (where its planner aims), not the scenario's guess of it.
        let (may_finish, goal) = match &self.mode {
            Mode::Plan(p) if p.follower.is_some() => (p.leader_done, p.planner.goal()),
            _ => (true, self.spec.goal),
        };
        let in_goal = may_finish && (s.x - goal.x).hypot(s.y - goal.y) <= goal.radius;
        if in_goal && (self.on_goal == OnGoal::Leave || s.v < AT_REST) {
            self.finished = true;
            let mut e = self.event(EventKind::GoalReached, input);
            e.value = (s.x - goal.x).hypot(s.y - goal.y);
            out.events.push(e);
            if self.on_goal == OnGoal::Leave {
                out.events.push(self.event(EventKind::Left, input));
            }
            let here = [TrajectoryPoint {
                t: input.time,
                x: s.x,
                y: s.y,
                theta: s.theta,
                v: 0.0,
            }];
            out.trajectory = Some(self.trajectory(input, &here, Trajectory::FINISHED));
            out.finished = true;
            return out;
        }
        let next_plan_time = self.next_plan_time(input.tick);
        let mut buffer = std::mem::take(&mut self.buffer);
        let mut publish: Option<u32> = None;
        let mut events = Vec::new();
        let step = match &mut self.mode {
            Mode::Route(tracker) => {
                if input.plan_due {
                    tracker.replan(&s);
                    tracker.predict(&s, input.time, &mut buffer);
                    publish = Some(0);
                }
                tracker.command(&s)
            }
            Mode::Plan(p) => {
                // Moving again on a plan, not still braking out of the stop.
                if s.v > MOVING && !p.stopping {
                    p.moved_since_stop = true;
                }
                if input.plan_due {
                    let new_obstacles = match &input.perception {
                        Some((obstacles, t)) => p.knowledge.set_obstacles(obstacles.clone(), *t),
                        None => 0,
                    };
                    let me = [s.x, s.y, s.theta];
                    let notes = p.coordinator.refresh(input.time, me, &mut p.knowledge);
                    follow_the_leader(p, input);
                    let was_stopping = p.stopping;
                    let (result, stop, warnings) = plan_cycle(p, &self.spec, input, next_plan_time);
                    events = cycle_events(&result, new_obstacles);
                    // One emergency stop (and its warnings) per stop, not one per cycle: a car
                    // standing still that alternates between holding and stopping again for the
                    // same reason makes no new stop.
                    let same = |c: &StopCall| {
                        p.last_stop == Some((c.reason, c.other)) && !p.moved_since_stop
                    };
                    let (stop, warnings) = match stop {
                        Some(c) if !was_stopping && !same(&c) => {
                            p.last_stop = Some((c.reason, c.other));
                            p.moved_since_stop = false;
                            (Some(c), warnings)
                        }
                        _ => (None, Vec::new()),
                    };
                    // What it now drives from here on: published, and what the events refer to.
                    buffer = p.executor.committed_trajectory_from(input.time);
                    events.extend(coordination_events(
                        input,
                        &buffer,
                        &notes,
                        stop,
                        &warnings,
                        result.stats.dead_end,
                    ));
                    if !p.stopping {
                        let plan = Motion::new(buffer.clone(), &self.spec.vehicle);
                        let yields = plan.map(|m| p.coordinator.yields(&m)).unwrap_or_default();
                        for (other, after) in yields {
                            events.push((
                                EventKind::Yield,
                                other,
                                0,
                                format!("gives way to agent {other}: passes {after:.1} s after it"),
                                [after, 0.0, 0.0],
                            ));
                        }
                    }
                    let replanned = new_obstacles > 0 && result.stats.pruned > 0;
                    publish = Some(
                        p.flags.trajectory_bits()
                            | if p.stopping { Trajectory::EMERGENCY } else { 0 },
                    );
                    out.stats = Some(stats_message(
                        self.spec.id,
                        input,
                        &result,
                        new_obstacles,
                        replanned,
                    ));
                }
                p.executor.command(input.time, &s)
            }
        };
        if let Some(flags) = publish {
            out.trajectory = Some(self.trajectory(input, &buffer, flags));
        }
        self.buffer = buffer;
        for (kind, other, reason, text, values) in events {
            let mut e = self.event(kind, input);
            e.other = other;
            e.reason = reason;
            e.set_text(&text);
            [e.value, e.value2, e.value3] = values;
            out.events.push(e);
        }
        match step.margin {
            Some(m) if !self.margin_warned => {
                self.margin_warned = true;
                let mut e = self.event(EventKind::StabilityMargin, input);
                e.value = m.lookahead;
                e.value2 = m.v * m.tau - m.anchor;
                e.set_text("pure pursuit: L_fw <= v tau - l_fw (eq. 12)");
                out.events.push(e);
            }
            None => self.margin_warned = false,
            Some(_) => {}
        }
        out.command = Some((step.actuation, step.v_ref));
        out
    }
}

/// One CL-RRT cycle: rooted at the measured state the first time, then where the committed plan
/// puts the car at the next planning tick. The new plan is checked against the other agents
/// over the safety steps (SPEC 6) and committed, or rejected: then the car brakes along its
/// committed path. Returns the cycle, why the car stops (if it does) and any collision warnings.
fn plan_cycle(
    p: &mut Planning,
    spec: &AgentSpec,
    input: &TickInput,
    next_plan_time: f64,
) -> (
    CycleResult,
    Option<StopCall>,
    Vec<crate::coordination::Warning>,
) {
    let s = input.state;
    let measured = PlanState {
        x: s.x,
        y: s.y,
        theta: s.theta,
        v: s.v,
        delta: s.delta,
        t: input.time,
    };
    // Each plan roots where the committed one puts the car, so a car that does not do what its
    // model predicts (a coarser prediction step, a real robot) would carry the error into every
    // later plan: once it is off by more than RESYNC_DISTANCE, this cycle roots at the
    // measured state instead, with the controllers the car holds.
    let drift = p
        .executor
        .predicted_state_at(input.time)
        .map_or(0.0, |q| (q.x - s.x).hypot(q.y - s.y));
    // Except in the final stop (the plan being driven ends at rest in the goal region, and the
    // car is in it): a plan from the measured state starts the stop over, a braking distance
    // further on, so a car slower to stop than its model crept past its goal cycle after
    // cycle. There the car brakes where it is instead (at the end of this function). A
    // follower's goal is its slot, which moves until the leader is done.
    let goal = p.planner.goal();
    let final_stop = (p.follower.is_none() || p.leader_done)
        && (s.x - goal.x).hypot(s.y - goal.y) <= goal.radius
        && p.executor
            .current_plan()
            .is_some_and(|plan| plan.reaches_goal);
    let prediction = p
        .executor
        .predicted_state_at(next_plan_time)
        .filter(|_| p.planned && (drift <= RESYNC_DISTANCE || final_stop));
    let (root, memory) = match prediction {
        Some(predicted) => (predicted, None),
        None => {
            if p.planned {
                tracing::debug!(
                    drift,
                    t = input.time,
                    "off the prediction: planning from the measured state"
                );
            }
            (measured, Some(p.executor.controller_snapshot()))
        }
    };
    let budget: Box<dyn TerminationCondition> = match p.budget {
        Budget::Extensions(n) => Box::new(ExtensionBudget(n)),
        Budget::WallClock(d) => Box::new(WallClockBudget(d)),
    };
    let result = p
        .planner
        .cycle_from(root, memory.as_ref(), &p.knowledge, budget.as_ref());
    p.planned = true;
    // Once, when the car starts braking for it: while it brakes every cycle may say the same.
    if result.stats.dead_end && !p.stopping {
        tracing::info!(
            t = input.time,
            x = root.x,
            y = root.y,
            v = root.v,
            "the best safe ends are all dead ends: braking instead"
        );
    }
    let mut warnings = Vec::new();
    let stop = match &result.plan {
        Some(plan) if !result.needs_emergency_stop() => {
            // The executor holds the current plan up to the new one's start: check the whole
            // motion from now on, as the others will see it.
            let previous = p.executor.clone();
            p.executor.commit(plan.clone());
            let own = Motion::new(
                p.executor.committed_trajectory_from(input.time),
                &spec.vehicle,
            );
            let verdict = own.map(|m| p.coordinator.assess(&m, input.time));
            let verdict = verdict.unwrap_or_default();
            p.flags = verdict.flags;
            warnings = verdict.warnings;
            if let Some(call) = &verdict.stop {
                p.coordinator.stopped_for(call);
                p.planner.discard_last_plan();
                p.executor = previous;
            }
            verdict.stop
        }
        _ => Some(StopCall {
            other: 0,
            reason: StopReason::NoSafePlan,
            conflict_in: 0.0,
        }),
    };
    // A car standing still whose plan goes nowhere is stuck (the goal behind it or inside its
    // turning circles: it cannot reverse): widen the sampling, as the angle flag does, until it
    // moves, so the tree finds the loop out.
    let standing = input.state.v < AT_REST
        && result.plan.as_ref().is_none_or(|plan| {
            !plan.reaches_goal
                && plan
                    .trajectory
                    .last()
                    .is_none_or(|e| (e.x - s.x).hypot(e.y - s.y) < STUCK_RADIUS)
        });
    p.stuck_cycles = if standing { p.stuck_cycles + 1 } else { 0 };
    let (mut sigma_theta, mut r) = p.flags.sampling_factors();
    if p.stuck_cycles >= STUCK_CYCLES {
        sigma_theta = sigma_theta.max(STUCK_WIDEN[0]);
        r = r.max(STUCK_WIDEN[1]);
    }
    p.planner.sampler_mut().widen(sigma_theta, r);
    match stop {
        Some(call) => {
            let controllers = p.executor.controller_snapshot();
            let plan = p.planner.emergency_stop_plan(measured, Some(&controllers));
            p.executor.commit(plan);
            p.stopping = true;
            if call.reason == StopReason::NoSafePlan {
                // No plan, so no assessment warned: warn for the stop itself.
                let own = Motion::new(
                    p.executor.committed_trajectory_from(input.time),
                    &spec.vehicle,
                );
                if let Some(own) = own {
                    warnings = p.coordinator.stop_warnings(&own, input.time);
                }
            }
        }
        None => {
            p.stopping = false;
            if final_stop && drift > RESYNC_DISTANCE {
                // Inside the goal region and behind or ahead of its stop: stop now, from the
                // measured state with the car's controllers. Full braking is the same in any
                // model (the deceleration limit), so what it publishes is what it drives.
                let controllers = p.executor.controller_snapshot();
                let plan = p.planner.emergency_stop_plan(measured, Some(&controllers));
                p.executor.commit(plan);
            }
        }
    }
    (result, stop, warnings)
}

/// A follower's cycle set-up (SPEC 7): its goal is where its slot will be, its speed is capped
/// by how far behind the slot it is, and it samples the slot itself when the straight way there
/// is free. Until it hears its leader it plans to its own goal.
fn follow_the_leader(p: &mut Planning, input: &TickInput) {
    let Some(follower) = &mut p.follower else {
        return;
    };
    let Some((leader, finished)) = p.coordinator.motion_of(follower.leader()) else {
        return;
    };
    follower.hear_leader(leader, input.time);
    let s = input.state;
    let target = follower.target(leader, finished, [s.x, s.y, s.theta], input.time);
    p.leader_done = finished;
    p.planner.set_goal(target.goal);
    p.planner.set_speed_limit(target.speed_limit);
    p.planner.set_guides(target.guides);
    let free =
        p.planner
            .straight_line_clear([s.x, s.y], [target.goal.x, target.goal.y], &p.knowledge);
    p.planner.sampler_mut().set_direct(free);
}

/// A replan event when new obstacles invalidated part of the tree.
fn cycle_events(result: &CycleResult, new_obstacles: usize) -> Vec<EventParts> {
    let mut events = Vec::new();
    if new_obstacles > 0 && result.stats.pruned > 0 {
        events.push((
            EventKind::Replan,
            0,
            0,
            format!(
                "{new_obstacles} new obstacle(s) pruned {} node(s)",
                result.stats.pruned
            ),
            [new_obstacles as f64, result.stats.pruned as f64, 0.0],
        ));
    }
    events
}

/// An event's kind, other agent, reason code, text and numbers.
type EventParts = (EventKind, u32, u32, String, [f64; 3]);

/// Events of the coordination rules: stale trajectories, the emergency stop (once per stop:
/// `stop` is given only when the car was not stopping already; `dead_end` when the planner's
/// only safe ends were dead ends) and collision warnings.
fn coordination_events(
    input: &TickInput,
    committed: &[TrajectoryPoint],
    notes: &[Note],
    stop: Option<StopCall>,
    warnings: &[crate::coordination::Warning],
    dead_end: bool,
) -> Vec<EventParts> {
    let mut events = Vec::new();
    for note in notes {
        let Note::Stale { other, age } = *note;
        events.push((
            EventKind::StaleTrajectory,
            other,
            0,
            format!("agent {other} silent for {age:.2} s: a standing obstacle"),
            [age, 0.0, 0.0],
        ));
    }
    if let Some(stop) = stop {
        let end = committed
            .last()
            .map(|q| [q.x, q.y])
            .unwrap_or([input.state.x, input.state.y]);
        let why = match stop.reason {
            StopReason::NoSafePlan if dead_end => {
                "no safe continuation but into a dead end".to_string()
            }
            StopReason::NoSafePlan => "no safe continuation found".to_string(),
            StopReason::InnerConflict => format!(
                "agent {} (higher priority) inside the inner safety step",
                stop.other
            ),
            StopReason::StopsToo => {
                format!("agent {} stopping is not enough: stops too", stop.other)
            }
            StopReason::BothStop => format!("both stop, agent {} too close", stop.other),
            StopReason::StaleAgent => format!("silent agent {} in the way", stop.other),
        };
        events.push((
            EventKind::EmergencyStop,
            stop.other,
            stop.reason as u32,
            why,
            [end[0], end[1], stop.conflict_in],
        ));
    }
    for w in warnings {
        events.push((
            EventKind::CollisionWarning,
            w.other,
            0,
            format!(
                "collision warning: agent {} within {:.2} m",
                w.other, w.separation
            ),
            [w.separation, w.conflict_in, 0.0],
        ));
    }
    events
}

fn stats_message(
    agent: u32,
    input: &TickInput,
    r: &CycleResult,
    new_obstacles: usize,
    replanned: bool,
) -> PlanStats {
    PlanStats {
        header: Header {
            sim_time: input.time,
            tick: input.tick,
            ..Header::default()
        },
        agent,
        status: match r.status {
            PlannerStatus::InvalidStart => 1,
            PlannerStatus::Timeout => 2,
            PlannerStatus::ApproximateSolution => 3,
            PlannerStatus::ExactSolution => 4,
        },
        extensions: r.stats.extensions,
        tree_size: r.stats.tree_size as u32,
        pruned: r.stats.pruned as u32,
        new_obstacles: new_obstacles as u32,
        steps_simulated: r.stats.steps_simulated,
        steps_checked: r.stats.steps_checked,
        cycle_time: r.stats.elapsed.as_secs_f64(),
        replanned: u32::from(replanned),
        reaches_goal: u32::from(r.plan.as_ref().is_some_and(|pl| pl.reaches_goal)),
    }
}

#[cfg(test)]
#[path = "node_tests.rs"]
mod tests;
