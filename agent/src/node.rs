//! The agent's lifecycle without the bus: start, process one tick, stop.
//!
//! The bus loop ([`crate::run`]) feeds [`Agent::process`] one [`TickInput`] per state message and
//! sends what the [`TickOutput`] holds. Time is whatever the input says, so lockstep, real time
//! and replay drive the same code.

use crate::tracking::{RouteTracker, TrackerError};
use ipc_types::{AgentEvent, EventKind, Header, Trajectory, TrajectoryPoint};
use scenarios::{AgentSpec, OnGoal, Scenario};
use vehicle::{Actuation, CarState};

/// Below this speed a car in its goal region counts as stopped there.
pub const AT_REST: f64 = 0.05;

/// What one tick brings.
#[derive(Debug, Clone, Copy)]
pub struct TickInput {
    /// The control tick.
    pub tick: u64,
    /// Its simulated time, s.
    pub time: f64,
    /// The car's measured state.
    pub state: CarState,
    /// Whether this is a planning tick.
    pub plan_due: bool,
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
    /// The agent is done: it has reached its goal and will command no more.
    pub finished: bool,
}

/// How the agent drives.
#[derive(Debug, Clone)]
enum Mode {
    /// Follows its route (the scenario's `route`, or the straight segment to the goal).
    Route(RouteTracker),
}

/// One robot.
#[derive(Debug, Clone)]
pub struct Agent {
    spec: AgentSpec,
    on_goal: OnGoal,
    mode: Mode,
    scripted: bool,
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
}

impl Agent {
    /// Starts agent `id` of `scenario`.
    pub fn start(scenario: &Scenario, id: u32) -> Result<Self, AgentStartError> {
        let spec = scenario.agent(id).cloned().ok_or_else(|| {
            AgentStartError::UnknownId(id, scenario.agents.iter().map(|a| a.id).collect())
        })?;
        let mut points = vec![[spec.start.x, spec.start.y]];
        match &spec.route {
            Some(route) => points.extend(route.iter().copied()),
            None => points.push([spec.goal.x, spec.goal.y]),
        }
        let tracker = RouteTracker::new(
            &spec,
            &scenario.control,
            points,
            scenario.control_period(),
            scenario.timing.physics_dt,
        )
        .map_err(|source| AgentStartError::Tracker { id, source })?;
        Ok(Self {
            scripted: spec.route.is_some(),
            spec,
            on_goal: scenario.on_goal,
            mode: Mode::Route(tracker),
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
        let mut t = Trajectory {
            header: Header {
                sim_time: input.time,
                tick: input.tick,
                ..Header::default()
            },
            agent: self.spec.id,
            priority: self.spec.priority,
            flags: extra_flags
                | if self.scripted {
                    Trajectory::SCRIPTED
                } else {
                    0
                },
            length: self.spec.vehicle.length,
            width: self.spec.vehicle.width,
            rear_overhang: self.spec.vehicle.rear_overhang,
            ..Trajectory::default()
        };
        t.set_points(points);
        t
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
            e.value = if self.scripted { 0.0 } else { 1.0 };
            e.set_text(if self.scripted {
                "tracking its route"
            } else {
                "tracking the segment to its goal"
            });
            out.events.push(e);
        }
        let s = input.state;
        let goal = &self.spec.goal;
        let in_goal = (s.x - goal.x).hypot(s.y - goal.y) <= goal.radius;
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
        let Mode::Route(tracker) = &mut self.mode;
        if input.plan_due {
            tracker.replan(&s);
            let mut buffer = std::mem::take(&mut self.buffer);
            tracker.predict(&s, input.time, &mut buffer);
            out.trajectory = Some(self.trajectory(input, &buffer, 0));
            self.buffer = buffer;
        }
        let Mode::Route(tracker) = &mut self.mode;
        let step = tracker.command(&s);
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
