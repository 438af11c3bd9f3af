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

/// Where the planning side runs.
#[derive(Debug)]
enum PlanningSide {
    /// On the controller's thread, each cycle inside its planning tick (lockstep).
    Inline {
        planning: Box<Planning>,
        outcome: Option<Box<PlanOutcome>>,
    },
    /// On its own thread (real time).
    Thread(PlannerThread),
}

impl PlanningSide {
    fn busy(&self) -> bool {
        match self {
            PlanningSide::Inline { .. } => false,
            PlanningSide::Thread(t) => t.busy(),
        }
    }

    fn submit(&mut self, request: PlanRequest) {
        match self {
            PlanningSide::Inline { planning, outcome } => {
                *outcome = Some(Box::new(planning.cycle(request)));
            }
            PlanningSide::Thread(t) => {
                if !t.submit(request) {
                    tracing::error!(
                        "the planner thread is gone: the car drives its committed plan"
                    );
                }
            }
        }
    }

    fn poll(&mut self) -> Option<PlanOutcome> {
        match self {
            PlanningSide::Inline { outcome, .. } => outcome.take().map(|o| *o),
            PlanningSide::Thread(t) => t.poll(),
        }
    }
}

/// A planning agent's controller side: it drives the committed plan every tick and hands the
/// planning side a request at every planning tick ([`crate::cycle`]).
#[derive(Debug)]
struct Driving {
    executor: PlanExecutor,
    planning: Option<PlanningSide>,
    /// The car is braking on an emergency stop (as the last applied cycle said).
    stopping: bool,
    /// The car has driven on a plan (faster than [`MOVING`]) since the last emergency stop.
    moved_since_stop: bool,
    /// It follows a formation's leader.
    follower: bool,
    /// A follower's leader has finished (a follower does not finish before it).
    leader_done: bool,
    /// The planner's goal as of the last applied cycle.
    goal: Goal,
    /// Trajectories heard since the last request.
    heard: Vec<Trajectory>,
    /// How many of `heard` the hearing delay has noted.
    aged: usize,
    /// Real time: how late the others' trajectories arrive, so how far ahead a new plan starts.
    hearing: Option<HearingDelay>,
    /// The lead of the last planning tick, s (to log when it starts and ends).
    lead: f64,
    /// The last outcome was not committed, and why.
    dropped_last: Option<Dropped>,
    /// Real time: the check of a finished plan against what arrived while it was planned.
    delay_check: Option<DelayCheck>,
    /// Planning ticks passed over since the last request.
    skipped: u32,
    /// Real time: wall-clock time from a state's arrival to the outcome's deadline is the time
    /// to the new plan's start less this.
    handover_margin: Option<Duration>,
}

/// What a tick publishes of the cycles applied at it.
#[derive(Debug, Default)]
struct Handed {
    /// The trajectory's flags and the tick it was planned at (its header's).
    trajectory: Option<(u32, TickInput)>,
    /// Events, with the tick they were decided at.
    events: Vec<(TickInput, EventParts)>,
    stats: Option<PlanStats>,
}

/// A car faster than this (m/s) is moving again after an emergency stop.
const MOVING: f64 = 0.3;

/// Real time: how long before its plan's start a cycle's outcome must be back, so that the
/// state of the start tick finds it (the world's tick jitter and the controller's wake-up).
const HANDOVER_MARGIN: Duration = Duration::from_millis(6);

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

impl Driving {
    /// Notes the ages of the trajectories heard since the last tick, at the tick at `now`, and
    /// on a planning tick (`plan_due`) says how much later than the next planning tick a new
    /// plan starts ([`HearingDelay::lead`]; 0 in lockstep, and between planning ticks, where
    /// no plan is asked for and the control step need not scan the window).
    fn note_ages(&mut self, now: f64, plan_due: bool) -> f64 {
        let Some(hearing) = self.hearing.as_mut() else {
            return 0.0;
        };
        for t in &self.heard[self.aged.min(self.heard.len())..] {
            hearing.heard(now, t);
        }
        self.aged = self.heard.len();
        if !plan_due {
            return 0.0;
        }
        let before = std::mem::replace(&mut self.lead, hearing.lead());
        let lead = self.lead;
        if before == 0.0 && lead > 0.0 {
            tracing::info!(
                t = now,
                "trajectories arrive up to {:.2} s late: new plans start {lead:.2} s after the \
                 next planning tick, so that the others hear them first",
                hearing.longest()
            );
        } else if before > 0.0 && lead == 0.0 {
            tracing::info!(
                t = now,
                "trajectories arrive within a tick again: new plans start at the next planning \
                 tick"
            );
        } else if lead != before {
            tracing::debug!(t = now, lead, "new plans start later by");
        }
        lead
    }

    /// Hands the planning side this planning tick, or passes the tick over while a cycle is
    /// still running.
    fn request(&mut self, input: &TickInput, next_plan_time: f64, plan_start: f64) {
        let Some(side) = self.planning.as_mut() else {
            return;
        };
        if side.busy() {
            self.skipped += 1;
            return;
        }
        let to_start = Duration::from_secs_f64((next_plan_time - input.time).max(0.0));
        let request = PlanRequest {
            input: input.clone(),
            next_plan_time,
            plan_start,
            executor: self.executor.clone(),
            heard: {
                self.aged = 0;
                std::mem::take(&mut self.heard)
            },
            moved_since_stop: self.moved_since_stop,
            dropped_last: std::mem::take(&mut self.dropped_last),
            skipped: std::mem::take(&mut self.skipped),
            deadline: self
                .handover_margin
                .map(|margin| Instant::now() + to_start.saturating_sub(margin)),
        };
        side.submit(request);
    }

    /// Applies a finished cycle's outcome, if there is one, at the tick at `now`: commits its
    /// plans and says what to publish. A plan whose start has passed is dropped (the car keeps its committed plan,
    /// which ends at rest); an emergency stop is committed however late.
    fn apply_finished(&mut self, now: f64, buffer: &mut Vec<TrajectoryPoint>, handed: &mut Handed) {
        let Some(o) = self.planning.as_mut().and_then(PlanningSide::poll) else {
            return;
        };
        self.goal = o.goal;
        self.leader_done = o.leader_done;
        let mut stats = o.stats;
        let late = !o.urgent && !self.executor.can_start(o.plan_start, now);
        let conflict = match &self.delay_check {
            Some(check) if !o.urgent && !late && !self.heard.is_empty() => {
                let mut trial = self.executor.clone();
                for plan in &o.commits {
                    trial.commit(plan.clone());
                }
                let plan = trial.committed_trajectory_from(o.plan_start);
                check.conflict(&plan, o.plan_start, &self.heard)
            }
            _ => None,
        };
        if late || conflict.is_some() {
            if late {
                self.dropped_last = Some(Dropped::Late);
                stats.late = 1;
                tracing::debug!(
                    planned_at = o.input.time,
                    start = o.plan_start,
                    now,
                    "a plan came after its start: dropped"
                );
            } else if let Some(c) = conflict {
                self.dropped_last = Some(Dropped::LateConflict);
                tracing::info!(
                    planned_at = o.input.time,
                    other = c.other,
                    within = c.within,
                    "a plan conflicts with agent {}'s trajectory that arrived while it was \
                     planned: dropped, the committed plan goes on",
                    c.other
                );
            }
            // What it saw stays true; what it decided about its plan does not.
            handed.events.extend(
                o.events
                    .into_iter()
                    .filter(|e| matches!(e.kind, EventKind::Replan | EventKind::StaleTrajectory))
                    .map(|e| (o.input.clone(), e)),
            );
            handed.stats = Some(stats);
            // The committed plan goes on, and is published again: an agent whose cycles are
            // dropped one after another (under communication delay) would otherwise fall
            // silent and become a standing obstacle to the others after the stale timeout.
            let committed = self.executor.committed_trajectory_from(now);
            if !committed.is_empty() {
                *buffer = committed;
                let flags = (o.trajectory_flags & !Trajectory::EMERGENCY)
                    | if self.stopping {
                        Trajectory::EMERGENCY
                    } else {
                        0
                    };
                handed.trajectory = Some((flags, o.input));
            }
            return;
        }
        self.stopping = o.stopping;
        if o.new_stop {
            self.moved_since_stop = false;
        }
        for plan in o.commits {
            self.executor.commit(plan);
        }
        *buffer = self.executor.committed_trajectory_from(now);
        handed
            .events
            .extend(o.events.into_iter().map(|e| (o.input.clone(), e)));
        handed.trajectory = Some((o.trajectory_flags, o.input));
        handed.stats = Some(stats);
    }
}

#[cfg(test)]
mod tests;
