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

pub use crate::budget::Budget;
use crate::coordination::Coordinator;
use crate::cycle::{Dropped, EventParts, PlanOutcome, PlanRequest, Planning};
use crate::delay_check::{DelayCheck, HearingDelay};
use crate::executor::PlanExecutor;
use crate::formation::Follower;
use crate::planner::controllers;
use crate::planner::{ClRrt, Knowledge, PlannerError};
use crate::planner_thread::{PlannerThread, PlannerThreadError};
use crate::tracking::{RouteTracker, TrackerError};
use ipc_types::{
    is_plan_tick, AgentEvent, EventKind, Header, PlanStats, Trajectory, TrajectoryPoint,
};
use scenarios::{AgentSpec, Goal, Obstacle, OnGoal, Scenario};
use std::time::{Duration, Instant};
use vehicle::{Actuation, CarState};

mod driving;

use driving::{Driving, Handed, PlanningSide, HANDOVER_MARGIN, MOVING};

/// Below this speed a car in its goal region counts as stopped there.
pub const AT_REST: f64 = 0.05;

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

impl TickInput {
    /// The tick without what was sensed at it: what the messages it decided are stamped with.
    pub fn stamp(&self) -> TickInput {
        TickInput {
            perception: None,
            ..*self
        }
    }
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

/// How the agent drives.
#[derive(Debug)]
enum Mode {
    /// Follows its route (the scenario's `route`).
    Route(Box<RouteTracker>),
    /// Plans with CL-RRT.
    Plan(Box<Driving>),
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
    /// Its planner thread could not be started.
    #[error("agent {id}: {source}")]
    Thread {
        /// The agent.
        id: u32,
        /// Why.
        source: PlannerThreadError,
    },
}

impl Agent {
    /// Starts agent `id` of `scenario`, planning with `budget` if it has no route: inline with
    /// an extension budget (lockstep), on its own thread with a wall-clock one (real time).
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
                let realtime = matches!(budget, Budget::WallClock(_));
                let planner = ClRrt::new(&spec, scenario)
                    .map_err(|source| AgentStartError::Planner { id, source })?;
                let (guidance, speed) = controllers(&spec, &scenario.control).map_err(|e| {
                    AgentStartError::Tracker {
                        id,
                        source: TrackerError::Config(e),
                    }
                })?;
                let coordinator = Coordinator::new(scenario, id).ok_or_else(|| {
                    AgentStartError::UnknownId(id, scenario.agents.iter().map(|a| a.id).collect())
                })?;
                let follower = Follower::from_scenario(scenario, id);
                let goal = planner.goal();
                let is_follower = follower.is_some();
                let planning = Box::new(Planning::new(
                    spec.clone(),
                    planner,
                    Knowledge::new(scenario.world.bounds),
                    coordinator,
                    follower,
                    budget,
                ));
                let side = if realtime {
                    PlanningSide::Thread(
                        PlannerThread::spawn(planning, id)
                            .map_err(|source| AgentStartError::Thread { id, source })?,
                    )
                } else {
                    PlanningSide::Inline {
                        planning,
                        outcome: None,
                    }
                };
                Mode::Plan(Box::new(Driving {
                    executor: PlanExecutor::new(guidance, speed, scenario.control_period()),
                    planning: Some(side),
                    stopping: false,
                    moved_since_stop: false,
                    follower: is_follower,
                    leader_done: false,
                    goal,
                    heard: Vec::new(),
                    aged: 0,
                    lead: 0.0,
                    hearing: realtime.then(|| {
                        HearingDelay::new(
                            scenario.control_period(),
                            scenario.coordination.stale_timeout,
                        )
                    }),
                    dropped_last: None,
                    skipped: 0,
                    handover_margin: realtime.then_some(HANDOVER_MARGIN),
                    delay_check: realtime.then(|| DelayCheck::new(&spec, scenario.coordination)),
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

    /// Takes another agent's published trajectory (validated by the caller); the planning side
    /// hears it at the next planning tick. A route tracker ignores it: scripted traffic neither
    /// yields nor stops.
    pub fn hear(&mut self, trajectory: &Trajectory) {
        if let Mode::Plan(d) = &mut self.mode {
            d.heard.push(*trajectory);
        }
    }

    /// The planning side, for inspection when the agent is done (`None` for a route tracker).
    /// A planner thread is stopped first (after the cycle it may be running), and later
    /// planning ticks plan inline.
    pub fn planning(&mut self) -> Option<&Planning> {
        let Mode::Plan(d) = &mut self.mode else {
            return None;
        };
        d.planning = match d.planning.take() {
            Some(PlanningSide::Thread(t)) => match t.join() {
                Ok(planning) => Some(PlanningSide::Inline {
                    planning,
                    outcome: None,
                }),
                Err(e) => {
                    tracing::error!("{e}");
                    None
                }
            },
            side => side,
        };
        match &d.planning {
            Some(PlanningSide::Inline { planning, .. }) => Some(planning),
            _ => None,
        }
    }

    /// The planner's current tree as line segments (empty for a route tracker), for drawing.
    /// Stops a planner thread (see [`Agent::planning`]): call it when the agent is done.
    pub fn tree_edges(&mut self) -> Vec<([f64; 2], [f64; 2])> {
        self.planning()
            .map(|p| p.planner().tree_edges())
            .unwrap_or_default()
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
        self.plan_time_from(tick, 0.0)
    }

    /// The time of the first planning tick that is at least `lead` seconds after the first one
    /// after `tick`.
    fn plan_time_from(&self, tick: u64, lead: f64) -> f64 {
        let (control_hz, plan_hz) = self.rates;
        let first_from = |mut k: u64| {
            while !is_plan_tick(k, control_hz, plan_hz) {
                k += 1;
            }
            k
        };
        let next = first_from(tick + 1);
        // A lead within a thousandth of a tick of a whole number of ticks is that number.
        let ticks = (lead / self.control_dt - 1e-3).ceil().max(0.0) as u64;
        first_from(next + ticks) as f64 * self.control_dt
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
            Mode::Plan(d) if d.follower => (d.leader_done, d.goal),
            _ => (true, self.spec.goal),
        };
        let in_goal = may_finish && goal.contains(s.x, s.y);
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
        let lead = match &mut self.mode {
            Mode::Plan(d) => d.note_ages(input.time, input.plan_due),
            Mode::Route(_) => 0.0,
        };
        let plan_start = self.plan_time_from(input.tick, lead);
        let mut buffer = std::mem::take(&mut self.buffer);
        let mut handed = Handed::default();
        let step = match &mut self.mode {
            Mode::Route(tracker) => {
                if input.plan_due {
                    tracker.replan(&s);
                    tracker.predict(&s, input.time, &mut buffer);
                    handed.trajectory = Some((0, input.stamp()));
                }
                tracker.command(&s)
            }
            Mode::Plan(d) => {
                // Moving again on a plan, not still braking out of the stop.
                if s.v > MOVING && !d.stopping {
                    d.moved_since_stop = true;
                }
                // Real time: a cycle that finished since the last tick, applied before the next
                // request so that request starts from what the car now drives.
                d.apply_finished(input.time, &mut buffer, &mut handed);
                if input.plan_due {
                    d.request(input, next_plan_time, plan_start);
                    // Inline, the cycle is done already.
                    d.apply_finished(input.time, &mut buffer, &mut handed);
                }
                d.executor.command(input.time, &s)
            }
        };
        if let Some((flags, planned_at)) = handed.trajectory {
            out.trajectory = Some(self.trajectory(&planned_at, &buffer, flags));
        }
        self.buffer = buffer;
        out.stats = handed.stats;
        for (at, parts) in handed.events {
            let mut e = self.event(parts.kind, &at);
            e.other = parts.other;
            e.reason = parts.reason;
            e.set_text(&parts.text);
            [e.value, e.value2, e.value3] = parts.values;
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

#[cfg(test)]
mod tests;
