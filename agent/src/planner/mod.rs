//! CL-RRT: closed-loop rapidly-exploring random trees, one tree per agent (SPEC 5).
//!
//! # The idea
//!
//! The tree does not grow in the space of controls but in the space of *references*: every
//! extension hands the car's own closed loop (guidance + speed controller + speed profile, SPEC
//! 2-4) a straight reference segment from a tree node to a sample, forward-simulates that loop on
//! the agent's prediction model (a [`vehicle::Plant`]) at the control rate, and keeps the
//! collision-free part. Because the executor later drives the very same references with the very
//! same controllers, the car does what the tree predicted: bit for bit when the model steps at
//! the world's step (`timing.prediction_dt`, by default `physics_dt`), within a millimetre at a
//! 0.04 s step. This is Kuwata et al.'s CL-RRT, which the paper uses.
//!
//! # The seams (OMPL's decomposition, as Rust traits)
//!
//! | OMPL | here | implementation |
//! |---|---|---|
//! | state | [`PlanState`] `{x, y, theta, v, delta, t}` | |
//! | `ProblemDefinition` | [`Problem`] (start, goal region, car, closed loop, timing, sampler, random stream) | [`Problem::for_agent`] from a scenario, or written out |
//! | `StateValidityChecker`, `MotionValidator` | [`StateValidityChecker`], made per cycle by an [`Environment`] | [`KnowledgeChecker`] over an agent's [`Knowledge`]; [`ObstacleListChecker`] over a fixed [`ObstacleList`] |
//! | `StatePropagator` | [`ClosedLoopPropagator`] (one closed loop: the executor's) | |
//! | `ValidStateSampler` | [`GaussianSampler`] (eq. 35 about the car or, while unsolved, the tree's frontier; goal and uniform mix) | |
//! | `PlannerTerminationCondition` | [`TerminationCondition`] | [`ExtensionBudget`], [`WallClockBudget`], [`Deadline`], [`FirstSolution`], [`AnyOf`] |
//! | `Planner::solve` | [`ClRrt::cycle`], [`ClRrt::solve`] | |
//!
//! The propagator and the sampler are concrete: the tree's legs must be the executor's closed
//! loop, tick for tick, and eq. 35 is the method's sampler. The validity checker is the seam
//! that varies (what the car knows in a run; a fixed list in a test or benchmark), and the
//! planner is generic over it at no cost (monomorphised).
//!
//! A planning outcome is a [`PlannerStatus`] inside a [`CycleResult`]; `Err` is kept for real
//! failures (a car or controller that cannot be built, [`PlannerError`]).
//!
//! # Controller memory travels with the nodes
//!
//! A node stores the full memory of the closed loop at its instant: the prediction plant (state
//! and dead-time delay line), the steering law's state and the speed controller's state
//! ([`NodeMemory`]). A branch from a node starts a *new leg*: like the executor switching legs
//! (`ClosedLoop::set_reference`), it keeps the speed controller's memory and resets the steering
//! law's. Continuing a node's own leg keeps both. So a continuation from any node is
//! deterministic and equals what the executor does at that tick; storing the memory costs a few
//! hundred bytes per node, far less than re-simulating from the root.
//!
//! # One cycle ([`ClRrt::cycle`], SPEC 5)
//!
//! 1. **Root.** The caller gives the predicted state at the tick the new plan will start
//!    (normally [`crate::executor::PlanExecutor::predicted_state_at`]). If it lies on the plan
//!    this planner committed last, its full memory is re-derived by re-simulating that plan up to
//!    the root tick, and the tree is *re-rooted* there: the part of the tree the car can still
//!    take (the committed node at the root tick and its subtree, or the subtree after it) is kept,
//!    the rest dropped. A root at rest after the end of the committed plan keeps the resting
//!    node's whole subtree, shifted in time. Any other root starts a fresh tree with fresh
//!    controllers (or the memory given to [`ClRrt::cycle_from`]).
//! 2. **Re-check.** Every kept edge is checked again when the knowledge changed (static part:
//!    the full check; moving obstacles and other agents only: the time-indexed check), and
//!    subtrees that now collide are pruned.
//! 3. **Grow**: the [`Guide`]s, if any, first, each as one leg from the root; then the *direct
//!    chain*, legs from the root straight at the goal, each branching from the last node of
//!    the one before that is not braking yet, until one comes to rest in the goal region or is
//!    cut short (in the open, the straight path random samples only approximate); then until the
//!    [`TerminationCondition`]: sample ([`GaussianSampler`]), pick a node
//!    among the k nearest in a kiddo k-d tree by a cost-to-go heuristic (below), simulate the
//!    leg node -> sample with a [`control::SpeedProfile`] that brakes to rest at the sample, keep
//!    an intermediate node every [`Tuning::node_spacing_ticks`] control ticks (so later extensions
//!    branch from moving states) and a *rest node* where the car has stopped (the reference
//!    asks for rest, or it brakes and the car stands still). A leg stops at its first colliding
//!    tick and keeps what came before; the tree grows up to 200 s ahead of the root, further than
//!    one plan holds, so distant goals are found too. A sample that gives no leg (outside the
//!    bounds, already next to a node, a target the car does not fit at) is not an extension:
//!    [`ExtensionBudget`] counts legs simulated (and caps samples at
//!    [`SAMPLES_PER_EXTENSION`] per extension). A root at rest in the goal region grows
//!    nothing.
//! 4. **Connect to the goal**: goal samples (the `goal_bias` share) and, if the goal is not
//!    reached yet, one more leg from the most promising node near it that has not tried it.
//! 5. **Select** the plan end, which is always a state at rest that stays clear for a second
//!    after arriving (moving obstacles and other agents included):
//!    - if one of this cycle's guide legs came to rest clear within one plan, the first such;
//!    - if the tree holds a path to the goal region (at rest in it; with `on_goal = "leave"`,
//!      entering it), the one of least arrival time (when parking, plus three seconds per metre
//!      from the goal point); if it fits one plan ([`PLAN_CAPACITY`] points) the plan is all
//!      of it, otherwise the plan follows it as far as it can and ends with a *stop branch* (a
//!      short leg braking to rest straight ahead, simulated and checked like any other) from
//!      the latest node of the path that leaves room for one;
//!    - otherwise the rest node nearest the goal (or a stop branch from one of the few moving
//!      nodes nearer still) that is not a dead end: straight ahead or a quarter turn either way
//!      must be clear, since the car cannot reverse out of a pocket; failing that the root holds
//!      if it is at rest and clear where it stands; otherwise the committed end if that still
//!      is not a dead end, and failing that no plan (the car brakes, replanning every cycle as
//!      it does; a car at rest that cannot stay clear where it stands stays, with an emergency
//!      stop, rather than drive into a dead end).
//!
//!    The previously committed end is kept unless the new best is clearly better (0.2 s earlier
//!    or 0.5 m nearer): no dithering.
//! 6. **Commit**: the path root -> end becomes a [`Plan`] (legs for the executor, the predicted
//!    timed trajectory for everyone else).
//!
//! Every plan ends at rest (SPEC 4's invariant): a car that loses its plan stops on its
//! committed path. When nothing safe remains (the root collides or no safe end exists) the result
//! has no plan; the caller then brakes along the committed path
//! ([`ClRrt::emergency_stop_plan`]) and raises an emergency stop. A plan the agent rejects
//! instead of committing is forgotten with [`ClRrt::discard_last_plan`].
//!
//! # Node selection
//!
//! The k-d tree returns the [`Tuning::nearest_candidates`] nodes nearest the sample (Euclidean, rear
//! axle). Each is scored by the estimated time at which the car would reach the sample from it:
//! the node's time from the root plus the time to drive `d + R_min |alpha|` (`d` the distance,
//! `alpha` the bearing of the sample off the node's heading, `R_min = L / tan(delta_max)` the
//! tightest turn) accelerating from the node's speed to `v_max`. This cost-to-go favours
//! branching from early, fast nodes over the slow ends of legs that are braking. Nodes whose
//! sample lies inside one of their minimum turning circles (unreachable without reversing) are
//! skipped, and for goal samples also nodes too fast to stop before the goal. Among the scored
//! candidates the best one whose straight reference line is clear of static obstacles (the
//! footprint slid along it every metre) is extended. When none of them is clear, the nearest
//! 48 are scored and probed the same way: behind a wall the nearest nodes are the ones pressed
//! against it, and extending them only adds more nodes there, while a node a little further off
//! may see through the gap. Only when none of those is clear either is the best of the nearest
//! extended (its leg still adds its collision-free start). Together with the sampler's frontier
//! share ([`GaussianSampler`]) this is what finds a first path through a slalom in tens of
//! milliseconds rather than seconds.
//!
//! # Costs
//!
//! A control tick of the closed loop is four steps of the prediction model at the default
//! `prediction_dt` (the world's 0.01 s; one at 0.04 s; the split step of [`vehicle::Plant`],
//! which calls no `sin_cos` or `tan` while its angles move less than 0.02 rad a step), the
//! controllers (one `sin_cos` and, unless it saturates, one `atan` for the guidance) and a
//! validity check. Nothing is allocated per tick; a node (288 bytes: the loop's state, not its
//! parameters) every five ticks.
//!
//! # Example
//!
//! ```
//! use agent::planner::{ClRrt, ExtensionBudget, Knowledge, PlanState, PlannerStatus};
//!
//! let scenario = scenarios::load_str(r#"
//! name = "doc"
//! seed = 1
//! duration = 60.0
//! [world]
//! bounds = [0.0, -10.0, 40.0, 10.0]
//! [[agent]]
//! id = 1
//! start = { x = 3.0, y = 0.0, theta = 0.0 }
//! goal = { x = 30.0, y = 0.0 }
//! "#, "doc.toml").expect("valid scenario");
//! let spec = &scenario.agents[0];
//! let mut planner = ClRrt::new(spec, &scenario).expect("planner");
//! let knowledge = Knowledge::new(scenario.world.bounds);
//! let root = PlanState { x: 3.0, y: 0.0, ..PlanState::default() };
//! let mut result = planner.cycle(root, &knowledge, &ExtensionBudget(200));
//! for _ in 0..10 {
//!     if result.status == PlannerStatus::ExactSolution {
//!         break;
//!     }
//!     result = planner.cycle(root, &knowledge, &ExtensionBudget(200));
//! }
//! let plan = result.plan.expect("a plan");
//! assert!(plan.reaches_goal);
//! assert_eq!(plan.trajectory.last().map(|p| p.v), Some(0.0)); // ends at rest
//! ```

mod bench;
mod cl_rrt;
pub mod gaps;
mod grid;
mod knowledge;
mod nearest;
mod others;
mod problem;
mod propagator;
mod sampler;
mod termination;
mod tree;
mod tuning;
mod validity;

#[cfg(test)]
pub(crate) mod tests;

pub use bench::{
    bench_first_solution, bench_first_solution_reusing, bench_grown_tree, bench_naive_loop,
    cluttered_scenario, slalom_scenario, BenchSample, GrowSample, NaiveSample, NAIVE_DISCS,
    NAIVE_STEP, NAIVE_SUBSTEPS,
};
pub use cl_rrt::{ClRrt, PlannerError};
pub use knowledge::Knowledge;
pub use others::OtherTrajectory;
pub(crate) use others::{pose_at as trajectory_pose_at, speed_at};
pub use problem::{controllers, Problem};
pub(crate) use propagator::brake_override;
pub use propagator::{ClosedLoopPropagator, NodeMemory, Rollout};
pub use sampler::{GaussianSampler, PlannerRng, Sample, SampleKind};
pub use termination::{
    AnyOf, Deadline, ExtensionBudget, FirstSolution, Progress, TerminationCondition,
    WallClockBudget, SAMPLES_PER_EXTENSION,
};
pub use tuning::{Tuning, PLAN_CAPACITY};
pub use validity::{
    Environment, KnowledgeChecker, ObstacleList, ObstacleListChecker, StateValidityChecker,
};

use control::{AnyGuidance, AnySpeedController, RefPath, SpeedProfile};
use ipc_types::TrajectoryPoint;
use vehicle::CarState;

/// A state of the tree: the car's five states and the absolute time (s) at which it holds.
///
/// Time is the simulation's clock, the same as obstacles' and other agents' trajectories, so
/// moving things are checked where they are at `t`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanState {
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Steering angle, rad.
    pub delta: f64,
    /// Absolute time, s.
    pub t: f64,
}

impl PlanState {
    /// The state of a car at time `t`.
    pub fn from_car(s: &CarState, t: f64) -> Self {
        Self {
            x: s.x,
            y: s.y,
            theta: s.theta,
            v: s.v,
            delta: s.delta,
            t,
        }
    }

    /// The car's five states (without the time).
    pub fn car(&self) -> CarState {
        CarState {
            x: self.x,
            y: self.y,
            theta: self.theta,
            v: self.v,
            delta: self.delta,
        }
    }

    /// The timed point published in trajectories (without the steering angle).
    pub fn point(&self) -> TrajectoryPoint {
        TrajectoryPoint {
            t: self.t,
            x: self.x,
            y: self.y,
            theta: self.theta,
            v: self.v,
        }
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.theta, self.v, self.delta, self.t]
            .iter()
            .all(|c| c.is_finite())
    }
}

/// The controllers' memory, without the car: what the executor's closed loop carries from one
/// tick to the next (see [`crate::executor::PlanExecutor::controller_snapshot`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerMemory {
    /// The steering law and its state.
    pub guidance: AnyGuidance,
    /// The speed controller and its state.
    pub speed: AnySpeedController,
}

/// One reference the executor drives: a path, its speed profile, and how long.
#[derive(Debug, Clone, PartialEq)]
pub struct Leg {
    /// The reference path (a segment node -> sample for planned legs).
    pub path: RefPath,
    /// The reference speed along it (ends at rest at the path's end).
    pub profile: SpeedProfile,
    /// Control ticks on this leg before switching to the next; `None` for the last leg, which
    /// runs until the car is at rest.
    pub steps: Option<usize>,
    /// Full braking (emergency stop): the throttle is overridden by
    /// [`vehicle::FULL_BRAKE_THROTTLE`] while the steering law keeps following the path.
    pub full_brake: bool,
}

/// A reference the planner tries as one leg from the root every cycle, before it grows the
/// tree, and drives when it is clear to its end and comes to rest there: a formation
/// follower's slot path (SPEC 7: "the slot itself is the sample" when the way there is free,
/// the slot being a moving point). The leg is simulated and checked like any other.
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    /// The way points after the root, in driving order (the root is prepended).
    pub path: Vec<[f64; 2]>,
    /// The coasting speed of the leg's profile, m/s (capped at the car's top speed).
    pub speed: f64,
}

/// A committed plan: what the executor drives and what the agent publishes.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The legs in driving order; empty for a plan that holds the car where it stands.
    pub legs: Vec<Leg>,
    /// The predicted timed trajectory, one point per control period, starting at the root (the
    /// instant the plan takes over) and ending at rest; at most [`PLAN_CAPACITY`] points, so a
    /// publisher can prepend the few ticks before the plan starts and stay within
    /// [`ipc_types::TRAJECTORY_CAPACITY`].
    pub trajectory: Vec<TrajectoryPoint>,
    /// The predicted steering angle at each trajectory point (rad), which the published points
    /// do not carry but the next root needs.
    pub steering: Vec<f64>,
    /// Whether the plan reaches the goal region (at rest in it; with `on_goal = "leave"`,
    /// entering it suffices).
    pub reaches_goal: bool,
}

impl Plan {
    /// When the plan takes over (its first point's time), if it has points.
    pub fn start_time(&self) -> Option<f64> {
        self.trajectory.first().map(|p| p.t)
    }

    /// The predicted state at trajectory index `k` (clamped to the last point).
    pub fn state(&self, k: usize) -> Option<PlanState> {
        let k = k.min(self.trajectory.len().checked_sub(1)?);
        let p = self.trajectory.get(k)?;
        Some(PlanState {
            x: p.x,
            y: p.y,
            theta: p.theta,
            v: p.v,
            delta: self.steering.get(k).copied().unwrap_or(0.0),
            t: p.t,
        })
    }

    /// Length of the predicted trajectory, m.
    pub fn length(&self) -> f64 {
        self.trajectory
            .windows(2)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y))
            .sum()
    }

    /// Duration of the predicted trajectory, s.
    pub fn duration(&self) -> f64 {
        match (self.trajectory.first(), self.trajectory.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        }
    }
}

/// What one cycle cost and did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleStats {
    /// Extensions: legs simulated (toward samples, to the goal), whether or not they reached
    /// rest.
    pub extensions: u32,
    /// Samples drawn (and direct goal legs considered), including those that gave no leg.
    pub samples: u32,
    /// Nodes in the tree after the cycle.
    pub tree_size: usize,
    /// Nodes removed this cycle because they collide with the new knowledge (with their
    /// descendants).
    pub pruned: usize,
    /// Control ticks simulated (closed-loop steps on the prediction model).
    pub steps_simulated: u64,
    /// Closed-loop states checked for validity (new steps and re-checks of kept ones).
    pub steps_checked: u64,
    /// Footprint tests off the closed loop: straight-line probes before choosing a node to
    /// extend, a leg's target fit, escape probes.
    pub probes: u64,
    /// No goal path, and the best safe ends (the few tested, nearest the goal first) were all
    /// dead ends (rest spots the car could not drive on from without reversing), as was its
    /// committed end if it had one: no plan, so the car brakes.
    pub dead_end: bool,
    /// Wall-clock time of the cycle.
    pub elapsed: std::time::Duration,
    /// Wall-clock time of its rooting (steps 1 and 2: re-root, re-check what was kept), which
    /// no termination condition shortens.
    pub rooting: std::time::Duration,
}

/// How a cycle ended, as OMPL's planner status: the contract's [`ipc_types::PlanStatus`], the
/// number the agent's stats carry. For the planner:
/// - `InvalidStart`: the root collides (or is not a finite state): there is no plan; brake
///   along the committed path.
/// - `Timeout`: no path to the goal is known and the best plan does not end nearer to it than
///   the root; the plan, if any, is the best safe one (it may hold the car or continue the
///   committed plan). No plan at all means nothing safe remains: brake along the committed path.
/// - `ApproximateSolution`: no path to the goal is known yet, but the plan ends at least 0.5 m
///   nearer to it than the root.
/// - `ExactSolution`: the tree holds a feasible path to the goal region and the plan follows it:
///   all the way when it fits one plan ([`Plan::reaches_goal`]), otherwise as far as a plan
///   reaches, ending in a verified stop ([`CycleResult::goal_path`] describes the whole path).
pub use ipc_types::PlanStatus as PlannerStatus;

/// The path to the goal a plan follows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalPath {
    /// Its length from the root, m.
    pub length: f64,
    /// Time from the root to the arrival in the goal region, s.
    pub duration: f64,
    /// Whether the plan holds all of it (else the plan is its first part).
    pub fits_one_plan: bool,
}

/// The outcome of one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleResult {
    /// How it ended.
    pub status: PlannerStatus,
    /// The plan to commit, if any safe plan exists.
    pub plan: Option<Plan>,
    /// What the cycle cost.
    pub stats: CycleStats,
    /// With [`PlannerStatus::ExactSolution`]: the path to the goal the plan follows.
    pub goal_path: Option<GoalPath>,
}

impl CycleResult {
    /// True when there is no safe plan: the caller must brake along its committed path and
    /// raise an emergency stop.
    pub fn needs_emergency_stop(&self) -> bool {
        self.plan.is_none()
    }
}
