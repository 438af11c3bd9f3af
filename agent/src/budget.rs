//! How much a planning cycle may grow its tree: a fixed number of extensions in lockstep, and
//! in real time until a wall-clock instant that leaves the rest of the cycle time to finish
//! before its plan is due ([`BudgetGovernor`]).

use crate::planner::{Deadline, Progress, TerminationCondition};
use runtime::sched::PlannerPriority;
use std::time::{Duration, Instant};

/// How much planning a cycle may do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Budget {
    /// A fixed number of extensions (lockstep: reproducible).
    Extensions(u32),
    /// At most this much wall-clock time, and never past the request's deadline (real time).
    WallClock(Duration),
}

/// The shortest growth a real-time cycle is given, however little time is left: the root,
/// re-check and selection still run, and a cycle that then comes late is dropped.
const MIN_GROWTH: Duration = Duration::from_millis(2);

/// How many of the latest cycles the governor's estimate of the work after growing spans.
const TAIL_WINDOW: usize = 32;

/// The first cycles, before the governor has seen enough of them to know the work after
/// growing, stop growing halfway to their deadline at the latest: at start every agent roots
/// its first tree at once and then hears all the others for the first time, so the work after
/// growing jumps from nothing to its largest in the cycles the governor has the least
/// history of.
const WARM_UP: usize = 10;

/// The share of a warming-up cycle's time left for the work after growing.
const WARM_UP_TAIL_SHARE: f64 = 0.5;

/// Real time: when the tree must stop growing so that the whole cycle is back by its deadline.
///
/// Growing stops on the wall clock, but the work after it (selecting the plan, checking it
/// against the other agents, building the outcome) does not, and takes longer when the agent
/// gets less of a core, and most when every agent's tail falls in the same few milliseconds
/// before the common planning tick. The governor stops growth at the deadline less the largest
/// such tail of the last 32 cycles (half as much again, and 2 ms), doubled for the next
/// cycle when one came late anyway, and never later than the scenario's `budget_ms` after the
/// cycle's start. Its first cycles keep at least half their time for that work
/// ([`WARM_UP`]). On a loaded machine planners so do fewer extensions per cycle instead of
/// missing their ticks.
#[derive(Debug, Clone)]
pub struct BudgetGovernor {
    cap: Duration,
    tails: std::collections::VecDeque<Duration>,
    /// Cycles observed, up to [`WARM_UP`].
    seen: usize,
}

impl BudgetGovernor {
    /// A governor that lets a cycle grow for at most `cap`.
    pub fn new(cap: Duration) -> Self {
        Self {
            cap,
            tails: std::collections::VecDeque::with_capacity(TAIL_WINDOW),
            seen: 0,
        }
    }

    /// The expected work after growing.
    pub fn tail(&self) -> Duration {
        let worst = self.tails.iter().max().copied().unwrap_or_default();
        worst + worst / 2 + Duration::from_millis(2)
    }

    /// When a cycle started at `started` and due at `deadline` stops growing.
    pub fn stop_growing(&self, started: Instant, deadline: Instant) -> Instant {
        let latest = started + self.cap;
        let earliest = started + MIN_GROWTH.min(self.cap);
        let mut tail = self.tail();
        if self.seen < WARM_UP {
            let available = deadline.saturating_duration_since(started);
            tail = tail.max(available.mul_f64(WARM_UP_TAIL_SHARE));
        }
        deadline
            .checked_sub(tail)
            .unwrap_or(earliest)
            .clamp(earliest, latest)
    }

    /// A cycle told to stop growing at `stopped` had its outcome ready at `done`.
    pub fn observe(&mut self, stopped: Instant, done: Instant) {
        self.seen = (self.seen + 1).min(WARM_UP);
        self.push(done.saturating_duration_since(stopped));
    }

    /// The last outcome came after its deadline.
    pub fn came_late(&mut self) {
        let doubled = (self.tail() * 2).min(self.cap);
        self.push(doubled);
    }

    fn push(&mut self, tail: Duration) {
        if self.tails.len() == TAIL_WINDOW {
            self.tails.pop_front();
        }
        self.tails.push_back(tail);
    }
}

/// A [`Deadline`] that moves the planner thread between its two priorities: growing (from the
/// cycle's start, see `Planning::cycle`) until growth stops, finishing after.
pub(crate) struct PrioritisedDeadline<'a> {
    pub deadline: Deadline,
    pub priority: &'a PlannerPriority,
}

impl TerminationCondition for PrioritisedDeadline<'_> {
    fn should_terminate(&self, progress: &Progress) -> bool {
        let stop = self.deadline.should_terminate(progress);
        if stop {
            self.priority.finishing();
        } else {
            self.priority.growing();
        }
        stop
    }
}

/// The share of a cycle's time its rooting (re-root and re-check of the kept tree) may take
/// before the tree is kept smaller.
const ROOTING_SHARE: f64 = 0.25;

/// Real time: how much of its tree a planner keeps from cycle to cycle.
///
/// Growth stops at its deadline, but rooting does not: each cycle re-checks every pose it kept
/// against what changed (the other agents' new trajectories change every cycle), before it
/// grows at all, and with many planners on few cores that can take a whole planning period.
/// So when rooting took more than a quarter of the cycle's
/// time, the next cycles keep as many poses as would have fitted in it (a fifth fewer, for the
/// noise); when it took less than an eighth, a quarter more, up to the planner's own limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TreeGovernor {
    keep: usize,
}

impl Default for TreeGovernor {
    fn default() -> Self {
        Self {
            keep: crate::planner::Tuning::DEFAULT.keep_poses,
        }
    }
}

impl TreeGovernor {
    /// How many poses the planner should keep.
    pub fn keep(&self) -> usize {
        self.keep
    }

    /// A cycle that had `available` from its start to its deadline started with a tree of
    /// `poses` poses and took `rooting` to re-root and re-check it.
    pub fn observe(&mut self, poses: usize, rooting: Duration, available: Duration) {
        let (min_keep, keep) = {
            let t = crate::planner::Tuning::DEFAULT;
            (t.min_keep_poses, t.keep_poses)
        };
        let target = available.mul_f64(ROOTING_SHARE);
        if rooting > target && !rooting.is_zero() {
            let fits = poses as f64 * target.as_secs_f64() / rooting.as_secs_f64() * 0.8;
            self.keep = self.keep.min(fits as usize);
        } else if rooting < target / 2 {
            self.keep += self.keep / 4;
        }
        self.keep = self.keep.clamp(min_keep, keep);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_governor_stops_growth_before_the_deadline_by_the_worst_recent_tail() {
        let ms = Duration::from_millis;
        let t0 = Instant::now();
        let mut g = BudgetGovernor::new(ms(70));
        // Nothing seen yet: halfway to the deadline.
        assert_eq!(g.stop_growing(t0, t0 + ms(74)), t0 + ms(37));
        assert_eq!(g.stop_growing(t0, t0 + ms(50)), t0 + ms(25));
        for _ in 0..WARM_UP - 1 {
            g.observe(t0, t0);
        }
        assert_eq!(g.stop_growing(t0, t0 + ms(50)), t0 + ms(25));
        // Warmed up on tails of nothing: 2 ms before the deadline, and never past the cap.
        g.observe(t0, t0);
        assert_eq!(g.stop_growing(t0, t0 + ms(74)), t0 + ms(70));
        assert_eq!(g.stop_growing(t0, t0 + ms(50)), t0 + ms(48));
        // A tail of 8 ms is expected as 8 + 4 + 2 ms.
        g.observe(t0, t0 + ms(8));
        assert_eq!(g.stop_growing(t0, t0 + ms(74)), t0 + ms(60));
        // The worst of the window counts, not the latest.
        g.observe(t0, t0 + ms(2));
        assert_eq!(g.tail(), ms(14));
        // A late cycle doubles it; however little is left, growth gets its minimum.
        g.came_late();
        assert_eq!(g.tail(), ms(28) + ms(14) + ms(2));
        assert_eq!(g.stop_growing(t0, t0 + ms(5)), t0 + MIN_GROWTH);
        // The window forgets.
        for _ in 0..TAIL_WINDOW {
            g.observe(t0, t0 + ms(4));
        }
        assert_eq!(g.tail(), ms(8));
    }

    #[test]
    fn the_tree_is_kept_as_large_as_its_re_check_fits_a_quarter_of_the_cycle() {
        const KEEP_POSES: usize = crate::planner::Tuning::DEFAULT.keep_poses;
        const MIN_KEEP_POSES: usize = crate::planner::Tuning::DEFAULT.min_keep_poses;
        let ms = Duration::from_millis;
        let mut g = TreeGovernor::default();
        assert_eq!(g.keep(), KEEP_POSES);
        // 40 000 poses re-checked in 50 ms of a 100 ms cycle: twice the quarter, so half as
        // many, less a fifth.
        g.observe(40_000, ms(50), ms(100));
        assert_eq!(g.keep(), 16_000);
        // Between an eighth and a quarter: left as it is.
        g.observe(16_000, ms(20), ms(100));
        assert_eq!(g.keep(), 16_000);
        // Cheap again: a quarter more per cycle, never past the planner's own limit.
        g.observe(16_000, ms(5), ms(100));
        assert_eq!(g.keep(), 20_000);
        for _ in 0..20 {
            g.observe(20_000, ms(1), ms(100));
        }
        assert_eq!(g.keep(), KEEP_POSES);
        // However slow, a tree of some use stays.
        g.observe(50_000, ms(1000), ms(100));
        assert_eq!(g.keep(), MIN_KEEP_POSES);
    }
}
