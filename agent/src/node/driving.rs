//! A planning agent's controller side ([`Driving`]): the executor it drives, where its planning
//! side runs (inline in lockstep, on its own thread in real time), and how a finished cycle is
//! applied at a tick.

use super::*;

/// Where the planning side runs.
#[derive(Debug)]
pub(super) enum PlanningSide {
    /// On the controller's thread, each cycle inside its planning tick (lockstep).
    Inline {
        planning: Box<Planning>,
        outcome: Option<Box<PlanOutcome>>,
    },
    /// On its own thread (real time).
    Thread(PlannerThread),
}

impl PlanningSide {
    pub(super) fn busy(&self) -> bool {
        match self {
            PlanningSide::Inline { .. } => false,
            PlanningSide::Thread(t) => t.busy(),
        }
    }

    pub(super) fn submit(&mut self, request: PlanRequest) {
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

    pub(super) fn poll(&mut self) -> Option<PlanOutcome> {
        match self {
            PlanningSide::Inline { outcome, .. } => outcome.take().map(|o| *o),
            PlanningSide::Thread(t) => t.poll(),
        }
    }
}

/// A planning agent's controller side: it drives the committed plan every tick and hands the
/// planning side a request at every planning tick ([`crate::cycle`]).
#[derive(Debug)]
pub(super) struct Driving {
    pub(super) executor: PlanExecutor,
    pub(super) planning: Option<PlanningSide>,
    /// The car is braking on an emergency stop (as the last applied cycle said).
    pub(super) stopping: bool,
    /// The car has driven on a plan (faster than [`MOVING`]) since the last emergency stop.
    pub(super) moved_since_stop: bool,
    /// It follows a formation's leader.
    pub(super) follower: bool,
    /// A follower's leader has finished (a follower does not finish before it).
    pub(super) leader_done: bool,
    /// The planner's goal as of the last applied cycle.
    pub(super) goal: Goal,
    /// Trajectories heard since the last request.
    pub(super) heard: Vec<Trajectory>,
    /// How many of `heard` the hearing delay has noted.
    pub(super) aged: usize,
    /// Real time: how late the others' trajectories arrive, so how far ahead a new plan starts.
    pub(super) hearing: Option<HearingDelay>,
    /// The lead of the last planning tick, s (to log when it starts and ends).
    pub(super) lead: f64,
    /// The last outcome was not committed, and why.
    pub(super) dropped_last: Option<Dropped>,
    /// Real time: the check of a finished plan against what arrived while it was planned.
    pub(super) delay_check: Option<DelayCheck>,
    /// Planning ticks passed over since the last request.
    pub(super) skipped: u32,
    /// Real time: wall-clock time from a state's arrival to the outcome's deadline is the time
    /// to the new plan's start less this.
    pub(super) handover_margin: Option<Duration>,
}

/// What a tick publishes of the cycles applied at it.
#[derive(Debug, Default)]
pub(super) struct Handed {
    /// The trajectory's flags and the tick it was planned at (its header's).
    pub(super) trajectory: Option<(u32, TickInput)>,
    /// Events, with the tick they were decided at.
    pub(super) events: Vec<(TickInput, EventParts)>,
    pub(super) stats: Option<PlanStats>,
}

/// A car faster than this (m/s) is moving again after an emergency stop.
pub(super) const MOVING: f64 = 0.3;

/// Real time: how long before its plan's start a cycle's outcome must be back, so that the
/// state of the start tick finds it (the world's tick jitter and the controller's wake-up).
pub(super) const HANDOVER_MARGIN: Duration = Duration::from_millis(6);

impl Driving {
    /// Notes the ages of the trajectories heard since the last tick, at the tick at `now`, and
    /// on a planning tick (`plan_due`) says how much later than the next planning tick a new
    /// plan starts ([`HearingDelay::lead`]; 0 in lockstep, and between planning ticks, where
    /// no plan is asked for and the control step need not scan the window).
    pub(super) fn note_ages(&mut self, now: f64, plan_due: bool) -> f64 {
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
    pub(super) fn request(&mut self, input: &TickInput, next_plan_time: f64, plan_start: f64) {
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
    pub(super) fn apply_finished(
        &mut self,
        now: f64,
        buffer: &mut Vec<TrajectoryPoint>,
        handed: &mut Handed,
    ) {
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
