//! One planning cycle of an agent, apart from its controller.
//!
//! At a planning tick the controller ([`crate::node::Agent`]) hands the planning side a
//! [`PlanRequest`]: the tick's measured state and perception, the trajectories heard since the
//! last cycle, and a copy of its [`PlanExecutor`] (the committed plans as it drives them).
//! [`Planning::cycle`] updates the knowledge and the coordination, grows the CL-RRT tree from
//! where the committed plan puts the car at the next planning tick, checks the new plan against
//! the other agents (SPEC 6), and returns a [`PlanOutcome`]: the plans to commit, in order, and
//! what to publish. The controller applies it to its own executor.
//!
//! In lockstep the controller runs the cycle inline and applies the outcome at the same tick,
//! which is the same, step for step, as planning on its own executor. In real time the cycle
//! runs on the planner's own thread ([`crate::planner_thread`]) while the controller keeps
//! driving; the outcome arrives a tick or two later and is applied before the new plan's start,
//! or dropped if it comes after it (the car then keeps its committed plan, which ends at rest).

use crate::budget::{Budget, BudgetGovernor, PrioritisedDeadline, TreeGovernor};
use crate::coordination::{Coordinator, Flags, Motion, Note, StopCall};
use crate::executor::PlanExecutor;
use crate::formation::Follower;
use crate::node::{TickInput, AT_REST};
use crate::planner::{
    ClRrt, ControllerMemory, CycleResult, Deadline, ExtensionBudget, Knowledge, Plan, PlanState,
    TerminationCondition,
};
use ipc_types::{EventKind, Header, PlanStats, StopReason, Trajectory, TrajectoryPoint};
use runtime::sched::PlannerPriority;
use scenarios::{AgentSpec, Goal};
use std::time::{Duration, Instant};

mod plan;
mod publish;

use plan::{plan_cycle, CycleDecision};

pub(crate) use publish::coordination_events;
use publish::{cycle_events, stats_message};

/// What the controller hands the planning side at a planning tick.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    /// The planning tick: measured state, time and what was sensed.
    pub input: TickInput,
    /// The time of the next planning tick, s: the cycle's deadline, and where an emergency stop
    /// starts.
    pub next_plan_time: f64,
    /// When a new plan starts, s: the next planning tick, or a later one when the others hear
    /// this agent late ([`crate::delay_check`]).
    pub plan_start: f64,
    /// The controller's executor at this tick, before its command.
    pub executor: PlanExecutor,
    /// The other agents' trajectories heard since the last request, in arrival order.
    pub heard: Vec<Trajectory>,
    /// The car has driven on a plan since its last emergency stop.
    pub moved_since_stop: bool,
    /// The previous outcome was not committed, and why.
    pub dropped_last: Option<Dropped>,
    /// Planning ticks passed over since the previous request because a cycle was running.
    pub skipped: u32,
    /// Real time: the instant by which the outcome must be back for the new plan to start on
    /// time. `None` in lockstep.
    pub deadline: Option<Instant>,
}

/// What a planning cycle decided.
#[derive(Debug, Clone)]
pub struct PlanOutcome {
    /// The planning tick it was planned from (its events and messages carry it).
    pub input: TickInput,
    /// When the new plan starts, s.
    pub plan_start: f64,
    /// Plans to commit to the executor, in order.
    pub commits: Vec<Plan>,
    /// An emergency stop (or a final stop in the goal region) starts now: commit it however
    /// late the outcome arrives, since it starts from the planning tick's measured state.
    pub urgent: bool,
    /// Coordination and trajectory flags of the published trajectory.
    pub trajectory_flags: u32,
    /// Events: kind, other agent, reason, text, values.
    pub events: Vec<EventParts>,
    /// The cycle's figures.
    pub stats: PlanStats,
    /// The car is braking on an emergency stop.
    pub stopping: bool,
    /// This cycle made a new emergency stop.
    pub new_stop: bool,
    /// The planner's goal after the cycle (a follower's moves with its slot).
    pub goal: Goal,
    /// A follower's leader has finished.
    pub leader_done: bool,
}

/// Why the controller did not commit a cycle's plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dropped {
    /// It came after its start.
    Late,
    /// It conflicts with a trajectory that arrived while it was planned
    /// ([`crate::delay_check`]).
    LateConflict,
}

/// An event the agent publishes once its tick is known ([`ipc_types::AgentEvent`]'s parts).
#[derive(Debug, Clone, PartialEq)]
pub struct EventParts {
    /// What happened.
    pub kind: EventKind,
    /// The other agent concerned (0: none).
    pub other: u32,
    /// Why, as the kind's reason code (an emergency stop's `StopReason`; else 0).
    pub reason: u32,
    /// In words.
    pub text: String,
    /// The kind's numbers (`AgentEvent::value`, `value2`, `value3`).
    pub values: [f64; 3],
}

/// The planning side of a planning agent.
#[derive(Debug)]
pub struct Planning {
    pub(crate) spec: AgentSpec,
    pub(crate) planner: ClRrt,
    knowledge: Knowledge,
    coordinator: Coordinator,
    budget: Budget,
    /// Real time: cycles run on their own thread and are applied a tick or two later.
    realtime: bool,
    governor: BudgetGovernor,
    trees: TreeGovernor,
    /// On the planner thread: its growing and finishing priorities.
    priority: Option<PlannerPriority>,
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
    /// Consecutive cycles standing still with a plan that goes nowhere.
    stuck_cycles: u32,
}

/// How far (m) the car may be from where its committed plan predicted before the next plan is
/// rooted at the measured state (see `plan::plan_cycle`). Below the clearance the planner keeps from
/// obstacles when its model is not exact (`Tuning::prediction_clearance`, 3 cm), so that what the car
/// drifts within one planning period on top of it still fits. Not smaller: a fresh tree every
/// cycle (a car far unlike its model drifts a centimetre a period) left a test car circling
/// past its goal.
pub(crate) const RESYNC_DISTANCE: f64 = 0.02;

impl Planning {
    /// The planning side of agent `spec`.
    pub(crate) fn new(
        spec: AgentSpec,
        planner: ClRrt,
        knowledge: Knowledge,
        coordinator: Coordinator,
        follower: Option<Follower>,
        budget: Budget,
    ) -> Self {
        let cap = match budget {
            Budget::WallClock(d) => d,
            Budget::Extensions(_) => Duration::ZERO,
        };
        Self {
            spec,
            planner,
            knowledge,
            coordinator,
            budget,
            realtime: matches!(budget, Budget::WallClock(_)),
            governor: BudgetGovernor::new(cap),
            trees: TreeGovernor::default(),
            priority: None,
            planned: false,
            stopping: false,
            flags: Flags::Down,
            follower,
            leader_done: false,
            last_stop: None,
            stuck_cycles: 0,
        }
    }

    /// Its planner (for drawing the tree).
    pub fn planner(&self) -> &ClRrt {
        &self.planner
    }

    /// The planner thread's priorities, for the cycles it runs; `None` for inline cycles.
    pub(crate) fn set_priority(&mut self, priority: Option<PlannerPriority>) {
        self.priority = priority;
    }

    /// One planning cycle (module doc).
    pub fn cycle(&mut self, request: PlanRequest) -> PlanOutcome {
        let started = Instant::now();
        // Everything before growth stops (hearing, re-rooting and re-checking the kept tree)
        // yields to other agents' cycles that are finishing: rooting can wait for the next
        // extension, a plan due at the tick cannot.
        if let Some(priority) = &self.priority {
            priority.growing();
        }
        let PlanRequest {
            input,
            next_plan_time,
            plan_start,
            mut executor,
            heard,
            moved_since_stop,
            dropped_last,
            skipped,
            deadline,
        } = request;
        if let Some(why) = dropped_last {
            // The executor never drove it: the plan before it is the committed one again.
            self.planner.discard_last_plan();
            if why == Dropped::Late {
                self.governor.came_late();
            }
        }
        for t in &heard {
            self.coordinator.hear(t);
        }
        let s = input.state;
        let new_obstacles = match &input.perception {
            Some((obstacles, t)) => self.knowledge.set_obstacles(obstacles.clone(), *t),
            None => 0,
        };
        let me = [s.x, s.y, s.theta];
        let notes = self
            .coordinator
            .refresh(input.time, me, &mut self.knowledge);
        follow_the_leader(self, &input);
        let was_stopping = self.stopping;
        let mut growth_end = None;
        let decision = match self.budget {
            Budget::Extensions(n) => plan_cycle(
                self,
                &mut executor,
                &input,
                [next_plan_time, plan_start],
                &ExtensionBudget(n),
            ),
            Budget::WallClock(cap) => {
                let stop = match deadline {
                    Some(deadline) => self.governor.stop_growing(started, deadline),
                    None => started + cap,
                };
                growth_end = Some(stop);
                self.planner.limit_kept_poses(self.trees.keep());
                let poses = self.planner.tree_poses();
                let decision = match self.priority.take() {
                    Some(priority) => {
                        let until = PrioritisedDeadline {
                            deadline: Deadline(stop),
                            priority: &priority,
                        };
                        let decision = plan_cycle(
                            self,
                            &mut executor,
                            &input,
                            [next_plan_time, plan_start],
                            &until,
                        );
                        priority.finishing();
                        self.priority = Some(priority);
                        decision
                    }
                    None => plan_cycle(
                        self,
                        &mut executor,
                        &input,
                        [next_plan_time, plan_start],
                        &Deadline(stop),
                    ),
                };
                if let Some(deadline) = deadline {
                    let available = deadline.saturating_duration_since(started);
                    self.trees
                        .observe(poses, decision.result.stats.rooting, available);
                }
                decision
            }
        };
        let CycleDecision {
            result,
            stop,
            warnings,
            commits,
            urgent,
        } = decision;
        let mut events = cycle_events(&result, new_obstacles);
        // One emergency stop (and its warnings) per stop, not one per cycle: a car standing
        // still that alternates between holding and stopping again for the same reason makes no
        // new stop.
        let same = |c: &StopCall, last: Option<(StopReason, u32)>| {
            last == Some((c.reason, c.other)) && !moved_since_stop
        };
        let (stop, warnings) = match stop {
            Some(c) if !was_stopping && !same(&c, self.last_stop) => {
                self.last_stop = Some((c.reason, c.other));
                (Some(c), warnings)
            }
            _ => (None, Vec::new()),
        };
        let new_stop = stop.is_some();
        // What it now drives from here on: what the events refer to.
        let committed = executor.committed_trajectory_from(input.time);
        events.extend(coordination_events(
            &input,
            &committed,
            &notes,
            stop,
            &warnings,
            result.stats.dead_end,
        ));
        if !self.stopping {
            let plan = Motion::new(committed, &self.spec.vehicle);
            let yields = plan
                .map(|m| self.coordinator.yields(&m))
                .unwrap_or_default();
            for (other, after) in yields {
                events.push(EventParts {
                    kind: EventKind::Yield,
                    other,
                    reason: 0,
                    text: format!("gives way to agent {other}: passes {after:.1} s after it"),
                    values: [after, 0.0, 0.0],
                });
            }
        }
        let replanned = new_obstacles > 0 && result.stats.pruned > 0;
        let trajectory_flags = self.flags.trajectory_bits()
            | if self.stopping {
                Trajectory::EMERGENCY
            } else {
                0
            };
        let mut stats = stats_message(self.spec.id, &input, &result, new_obstacles, replanned);
        stats.skipped = skipped;
        if let Some(stop) = growth_end {
            stats.budget = stop.saturating_duration_since(started).as_secs_f64();
            let done = Instant::now();
            let tail = self.governor.tail();
            self.governor.observe(stop, done);
            if let Some(late) = deadline.and_then(|d| done.checked_duration_since(d)) {
                tracing::debug!(
                    "a cycle came {late:?} after its deadline: rooting {:?}, {} extensions, \
                     {:?} after it stopped growing (expected {:?}; {} poses kept)",
                    result.stats.rooting,
                    result.stats.extensions,
                    done.saturating_duration_since(stop),
                    tail,
                    self.trees.keep()
                );
            }
        }
        PlanOutcome {
            input: input.stamp(),
            plan_start,
            commits,
            urgent,
            trajectory_flags,
            events,
            stats,
            stopping: self.stopping,
            new_stop,
            goal: self.planner.goal(),
            leader_done: self.leader_done,
        }
    }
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
