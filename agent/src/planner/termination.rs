//! When a cycle stops growing: OMPL's `PlannerTerminationCondition` as a composable predicate.
//!
//! Lockstep runs use [`ExtensionBudget`] (a fixed number of extensions: with the agent's seeded
//! generator the cycle is reproducible whatever the machine), real-time runs
//! [`WallClockBudget`] or a [`Deadline`]; [`AnyOf`] combines them, [`FirstSolution`] stops at the first plan to
//! the goal (for measuring time to a first solution).

use std::time::{Duration, Instant};

/// How far the current cycle got, as the termination condition sees it.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    /// Extensions so far this cycle: legs simulated.
    pub extensions: u32,
    /// Samples drawn so far this cycle (some give no leg: already covered, out of bounds).
    pub samples: u32,
    /// When the cycle started.
    pub started: Instant,
    /// Whether the tree holds a plan to the goal.
    pub solved: bool,
}

/// Decides, before each extension, whether the cycle should stop growing.
pub trait TerminationCondition {
    /// True to stop.
    fn should_terminate(&self, progress: &Progress) -> bool;
}

/// Stops after this many extensions (lockstep), or after [`SAMPLES_PER_EXTENSION`] times as
/// many samples, so a map where nearly every sample is useless still ends the cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtensionBudget(pub u32);

/// How many samples an [`ExtensionBudget`] allows per extension.
pub const SAMPLES_PER_EXTENSION: u32 = 20;

impl TerminationCondition for ExtensionBudget {
    fn should_terminate(&self, p: &Progress) -> bool {
        p.extensions >= self.0 || p.samples >= self.0.saturating_mul(SAMPLES_PER_EXTENSION)
    }
}

/// Stops once this much wall-clock time has passed since the cycle started (real time; the
/// default is the scenario's `budget_ms`, 70 ms).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WallClockBudget(pub Duration);

impl TerminationCondition for WallClockBudget {
    fn should_terminate(&self, p: &Progress) -> bool {
        p.started.elapsed() >= self.0
    }
}

/// Stops at a wall-clock instant (real time: the time a cycle's outcome is due, less what the
/// cycle still does after growing).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Deadline(pub Instant);

impl TerminationCondition for Deadline {
    fn should_terminate(&self, _: &Progress) -> bool {
        Instant::now() >= self.0
    }
}

/// Stops as soon as the tree holds a plan to the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FirstSolution;

impl TerminationCondition for FirstSolution {
    fn should_terminate(&self, p: &Progress) -> bool {
        p.solved
    }
}

/// Stops when either condition does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AnyOf<A, B>(pub A, pub B);

impl<A: TerminationCondition, B: TerminationCondition> TerminationCondition for AnyOf<A, B> {
    fn should_terminate(&self, p: &Progress) -> bool {
        self.0.should_terminate(p) || self.1.should_terminate(p)
    }
}

impl<T: TerminationCondition + ?Sized> TerminationCondition for &T {
    fn should_terminate(&self, p: &Progress) -> bool {
        (**self).should_terminate(p)
    }
}
