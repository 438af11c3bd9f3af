//! [`ClRrt`]: the CL-RRT planner of one agent (the cycle is described in the module doc of
//! [`crate::planner`]). This file holds the planner's state and one cycle's order; each step
//! lives in its own file below `cl_rrt/`:
//!
//! | step (module doc of [`crate::planner`]) | file |
//! |---|---|
//! | 1, 2: root, re-root on the committed plan, re-check | `root.rs` |
//! | 3, 4: guides, direct chain, sampled extensions, goal connection | `grow.rs` |
//! | a leg simulated and checked, the nodes it leaves, stop branches | `extend.rs` |
//! | 4: legs through narrow passages | `gate.rs` |
//! | 5, 6: the plan end, the plan along the tree | `select.rs` |
//! | the committed plan and the ones before it | `commitment.rs` |
//! | the emergency stop (SPEC 6) | `emergency.rs` |
//!
//! The numbers that shape all of them are one [`Tuning`].

use super::nearest::Brief;
use super::problem::Problem;
use super::propagator::{at_rest, ClosedLoopPropagator, NodeMemory};
use super::sampler::{GaussianSampler, PlannerRng, SampleKind};
use super::termination::{Progress, TerminationCondition};
use super::tree::{Node, Reroot, Tree, Verdict, NONE};
use super::tuning::{Tuning, PLAN_CAPACITY};
use super::validity::{Environment, KnowledgeChecker, StateValidityChecker};
use super::{
    ControllerMemory, CycleResult, CycleStats, GoalPath, Guide, Knowledge, Leg, Plan, PlanState,
    PlannerStatus,
};
use commitment::{Commitment, Committed};
use control::{ConfigError, RefPath};
use extend::park_clear;
use grow::Frontier;
use root::root_node;
use scenarios::geometry::Footprint;
use scenarios::{AgentSpec, Goal, OnGoal, Scenario};
use std::time::Instant;

mod commitment;
mod emergency;
mod extend;
mod gate;
mod grow;
mod root;
mod select;

/// Below this speed (m/s) a root counts as at rest, able to hold where it is.
const ROOT_REST_SPEED: f64 = 1e-9;

/// Tolerances for recognising a root on the committed plan.
const ROOT_TIME_TOLERANCE: f64 = 1e-6;
const ROOT_STATE_TOLERANCE: f64 = 1e-6;

/// Why a planner could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    /// The agent's vehicle parameters do not describe a car.
    #[error("vehicle: {0}")]
    Vehicle(#[from] vehicle::VehicleParamsError),
    /// A controller setting is invalid.
    #[error("controllers: {0}")]
    Controllers(#[from] ConfigError),
    /// A rate or step of the scenario is not a positive finite number.
    #[error("timing: {0}")]
    Timing(String),
}

/// The CL-RRT planner of one agent (see [`crate::planner`]).
#[derive(Debug, Clone)]
pub struct ClRrt {
    tuning: Tuning,
    propagator: ClosedLoopPropagator,
    footprint: Footprint,
    /// How much `footprint` is grown over the car's (m).
    clearance: f64,
    sampler: GaussianSampler,
    rng: PlannerRng,
    goal: Goal,
    leave_on_goal: bool,
    control_dt: f64,
    horizon_ticks: usize,
    max_leg: f64,
    min_turn_radius: f64,
    v_max: f64,
    tree: Tree,
    /// The arenas the next re-root copies the tree into, or the next fresh tree starts in (see
    /// [`Tree::reset`]): the tree before, cleared when reused.
    spare: Tree,
    /// The tree holds a plan to the goal.
    solved: bool,
    /// Some tree of this planner has held a plan to the goal: the wider ring of a goal sample
    /// is for the first plan only.
    found_goal_path: bool,
    /// The committed plan, the ones before it, and its ends in the tree.
    commitment: Commitment,
    checked_static: u64,
    checked_dynamic: u64,
    /// How many poses a re-root keeps of a crowded tree, and above how many it is crowded.
    keep_poses: usize,
    crowded_poses: usize,
    /// The references tried first every cycle, in order ([`ClRrt::set_guides`]).
    guides: Vec<Guide>,
    /// This cycle's first guide leg that came to rest clear: its rest node.
    guide_end: Option<u32>,
    /// The narrow passages of the static map ([`super::gaps`]) and the map they are of (its
    /// revision and obstacle count).
    gaps: Vec<super::gaps::Gap>,
    gaps_of: Option<(u64, usize)>,
    /// The (node, passage) pairs a gate leg was tried for this cycle (node ids change when
    /// the tree is re-rooted): a leg that failed once fails again.
    gates_tried: std::collections::HashSet<(u32, usize)>,
    /// Gate legs simulated this cycle, per passage.
    gate_legs: Vec<u32>,
}

impl ClRrt {
    /// The planner of agent `spec` in `scenario` ([`Problem::for_agent`]), tuned by
    /// `scenario.planner` ([`Tuning::for_scenario`]), its random generator seeded from the
    /// scenario seed and the agent id.
    pub fn new(spec: &AgentSpec, scenario: &Scenario) -> Result<Self, PlannerError> {
        Self::with_seed(spec, scenario, scenario.seed)
    }

    /// Like [`ClRrt::new`] with another seed (benchmarks draw many).
    pub fn with_seed(
        spec: &AgentSpec,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, PlannerError> {
        Self::for_problem(
            Problem::for_agent(spec, scenario, seed)?,
            Tuning::for_scenario(&scenario.planner),
        )
    }

    /// The planner of `problem`, tuned by `tuning`.
    pub fn for_problem(problem: Problem, tuning: Tuning) -> Result<Self, PlannerError> {
        let Problem {
            vehicle,
            start,
            goal,
            on_goal,
            controllers,
            control_dt,
            prediction_dt,
            prediction_exact,
            min_coast_time,
            sampler,
            rng,
        } = problem;
        vehicle.validate()?;
        for (name, v) in [
            ("control period", control_dt),
            ("prediction_dt", prediction_dt),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(PlannerError::Timing(format!(
                    "{name} must be a positive number, got {v}"
                )));
            }
        }
        let propagator = ClosedLoopPropagator::new(
            vehicle,
            controllers,
            control_dt,
            prediction_dt,
            min_coast_time,
        );
        let horizon = tuning.horizon;
        let horizon = if horizon.is_finite() && horizon > 0.0 {
            horizon
        } else {
            Tuning::DEFAULT.horizon
        };
        let p = &vehicle;
        let tree = Tree::with_root(root_node(start, propagator.fresh_memory(&start), NONE));
        // The scenario's clearance: what the robot's tracking and perception need. The exact
        // prediction adds nothing to it; a coarser one needs its own floor.
        let clearance = if prediction_exact {
            tuning.clearance
        } else {
            tuning.clearance.max(tuning.prediction_clearance)
        };
        Ok(Self {
            tuning,
            max_leg: propagator.max_leg_length(horizon),
            propagator,
            footprint: Footprint::new(p).grown(clearance),
            clearance,
            sampler,
            rng,
            goal,
            leave_on_goal: on_goal == OnGoal::Leave,
            control_dt,
            horizon_ticks: (horizon / control_dt).ceil() as usize,
            min_turn_radius: p.wheelbase / p.max_steer.tan(),
            v_max: p.max_speed,
            tree,
            spare: Tree::empty(),
            solved: false,
            found_goal_path: false,
            commitment: Commitment::default(),
            checked_static: 0,
            checked_dynamic: 0,
            keep_poses: tuning.keep_poses,
            crowded_poses: tuning.crowded_poses,
            guides: Vec::new(),
            guide_end: None,
            gaps: Vec::new(),
            gaps_of: None,
            gates_tried: std::collections::HashSet::new(),
            gate_legs: Vec::new(),
        })
    }

    /// Takes over the tree memory of `old`, a planner done with: a run started again, or the
    /// benchmark's next seed, then writes to memory already in use instead of memory the kernel
    /// must first hand out page by page (see [`Tree::reset`]). What this planner plans is
    /// unchanged.
    pub fn reuse_arenas(&mut self, old: ClRrt) {
        self.spare = old.tree;
    }

    /// Its tuning.
    pub fn tuning(&self) -> &Tuning {
        &self.tuning
    }

    /// The clearance it keeps from obstacles and walls, m.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    /// The goal it plans to.
    pub fn goal(&self) -> Goal {
        self.goal
    }

    /// Moves the goal (a formation follower's slot moves with its leader): the sampler aims at
    /// it and the plan end chosen before is no longer preferred. Arrival in the goal region is
    /// judged against the new goal from the next cycle on: re-rooting rebuilds every kept
    /// node's arrival time.
    pub fn set_goal(&mut self, goal: Goal) {
        if goal == self.goal {
            return;
        }
        self.goal = goal;
        self.sampler.set_goal(goal);
        self.commitment.forget_ends();
    }

    /// Caps the speed of the legs it simulates from now on (a follower's speed rule, SPEC 7);
    /// `None` restores the car's top speed.
    pub fn set_speed_limit(&mut self, limit: Option<f64>) {
        self.propagator.set_speed_limit(limit);
    }

    /// Sets the references tried first every cycle, each as one leg from the root, in order
    /// until one is clear to its end and comes to rest there; that one is the plan (a formation
    /// follower's slot path, then the same path shifted aside). Empty: the tree alone plans.
    pub fn set_guides(&mut self, guides: Vec<Guide>) {
        self.guides = guides;
    }

    /// Whether the car, slid along the straight line `from -> to` facing along it, stays clear
    /// of the walls and the static obstacles in `knowledge`.
    pub fn straight_line_clear(&self, from: [f64; 2], to: [f64; 2], knowledge: &Knowledge) -> bool {
        let checker = KnowledgeChecker::new(knowledge, self.footprint);
        self.line_clear(from, to, &checker, &mut CycleStats::default())
    }

    /// The sampler, for the coordination flags ([`GaussianSampler::widen`]).
    pub fn sampler_mut(&mut self) -> &mut GaussianSampler {
        &mut self.sampler
    }

    /// Every edge of the tree as (parent, child) rear-axle positions, for drawing: each drawn
    /// line once. Legs toward different targets from one node share their first nodes exactly
    /// (the steering and the brake saturate alike), and a rest node sits where its parent
    /// stopped, so a grown tree held each line many times over (10 001 edges, 675 distinct, in
    /// `clutter`'s final tree).
    pub fn tree_edges(&self) -> Vec<([f64; 2], [f64; 2])> {
        let nodes = &self.tree.nodes;
        let mut edges: Vec<([f64; 2], [f64; 2])> = nodes
            .iter()
            .filter_map(|n| nodes.get(n.parent as usize).map(|p| (p.pos(), n.pos())))
            .filter(|(a, b)| a != b)
            .collect();
        // By bit pattern: only equal edges need to end up side by side.
        let key = |(a, b): &([f64; 2], [f64; 2])| [a[0], a[1], b[0], b[1]].map(f64::to_bits);
        edges.sort_unstable_by_key(key);
        edges.dedup_by_key(|e| key(e));
        edges
    }

    /// The tree, for the tests' structural checks.
    #[cfg(test)]
    pub(crate) fn tree(&self) -> &Tree {
        &self.tree
    }

    /// The footprint states are checked with.
    #[cfg(test)]
    pub(crate) fn checked_footprint(&self) -> &Footprint {
        &self.footprint
    }

    /// Nodes in the tree.
    pub fn tree_size(&self) -> usize {
        self.tree.nodes.len()
    }

    /// The plan committed last, if any.
    pub fn committed_plan(&self) -> Option<&Plan> {
        self.commitment.plan()
    }

    /// Forgets the plan returned last, as when the agent rejected it instead of committing it
    /// (SPEC 6): the plan committed before it is the committed one again, so the next root,
    /// predicted on that older plan, is recognised and continues exactly.
    pub fn discard_last_plan(&mut self) {
        self.commitment.discard_last();
    }

    /// The prediction model at `s`, and how many of its steps make a control tick.
    pub fn prediction_plant(&self, s: &vehicle::CarState) -> (vehicle::Plant, usize) {
        self.propagator.plant_at(s)
    }

    /// The control period, s.
    pub fn control_dt(&self) -> f64 {
        self.control_dt
    }

    /// The longest leg a sample may ask for, m (from the scenario's `horizon`).
    pub fn max_leg_length(&self) -> f64 {
        self.max_leg
    }

    /// Keeps at most `poses` (within the tuning's `min_keep_poses` and `keep_poses`) of the tree at each
    /// re-root from now on, pruning to them once it holds 60 % more. Re-checking what was kept
    /// is the part of a cycle no deadline stops, and its cost grows with the tree: a real-time
    /// agent that gets little CPU keeps a smaller tree rather than miss its planning tick.
    pub fn limit_kept_poses(&mut self, poses: usize) {
        let t = &self.tuning;
        self.keep_poses = poses.clamp(t.min_keep_poses, t.keep_poses);
        self.crowded_poses = self.keep_poses * t.crowded_poses / t.keep_poses;
    }

    /// Poses in the tree (the closed-loop steps of all its legs).
    pub fn tree_poses(&self) -> usize {
        self.tree.poses.len()
    }

    /// One cycle from `root` (see [`crate::planner`]), checked against `environment` (an
    /// agent's [`Knowledge`], or an [`super::ObstacleList`]).
    pub fn cycle(
        &mut self,
        root: PlanState,
        environment: &impl Environment,
        budget: &dyn TerminationCondition,
    ) -> CycleResult {
        self.cycle_from(root, None, environment, budget)
    }

    /// Repeats cycles from the same root (the car standing still while it thinks) until a plan
    /// reaches the goal, the start is invalid, or `max_cycles` cycles ran; the last result.
    pub fn solve(
        &mut self,
        root: PlanState,
        environment: &impl Environment,
        budget: &dyn TerminationCondition,
        max_cycles: u32,
    ) -> Option<CycleResult> {
        let mut last = None;
        for _ in 0..max_cycles {
            let result = self.cycle(root, environment, budget);
            let done = matches!(
                result.status,
                PlannerStatus::ExactSolution | PlannerStatus::InvalidStart
            );
            last = Some(result);
            if done {
                break;
            }
        }
        last
    }

    /// One cycle from `root`; when the root does not lie on the committed plan (the first
    /// cycle, or after the car left its plan), its controllers start from `memory` (for example
    /// [`crate::executor::PlanExecutor::controller_snapshot`]) instead of fresh ones.
    pub fn cycle_from(
        &mut self,
        root: PlanState,
        memory: Option<&ControllerMemory>,
        environment: &impl Environment,
        budget: &dyn TerminationCondition,
    ) -> CycleResult {
        let started = Instant::now();
        let mut stats = CycleStats::default();
        let checker = environment.checker(self.footprint);
        if !root.is_finite() {
            return self.finish(PlannerStatus::InvalidStart, None, stats, started);
        }
        self.prepare_root(root, memory, &checker, &mut stats);
        stats.rooting = started.elapsed();
        stats.steps_checked += 1;
        if !checker.is_valid(&root) {
            return self.finish(PlannerStatus::InvalidStart, None, stats, started);
        }
        let root = self.tree.nodes[0].state;
        self.refresh_gaps(&checker);
        self.gates_tried.clear();
        self.gate_legs.clear();
        self.gate_legs.resize(self.gaps.len(), 0);
        // Arrived (at rest in the goal region): nothing to grow, the plan is to stay.
        let arrived = root.v <= ROOT_REST_SPEED && self.goal.contains(root.x, root.y);

        // Samples that give no leg (outside the bounds, already covered by a node, a target
        // the car does not fit at) do not count as extensions.
        let (mut extensions, mut samples) = (0u32, 0u32);
        self.guide_end = None;
        if !arrived {
            for k in 0..self.guides.len() {
                samples += 1;
                extensions += 1;
                self.guide_end = self.guide_leg(k, &checker, &mut stats);
                if self.guide_end.is_some() {
                    break;
                }
            }
            let legs = self.direct_chain(&checker, &mut stats);
            samples += legs;
            extensions += legs;
        }
        let mut frontier: Option<Frontier> = None;
        // Frontier sampling only while no other agent constrains this one: among others the
        // tree's node nearest the goal is often one a crossing car will block, and eq. 35's
        // Gaussian about the car finds the ways round and the waits (16-agent runs left cars
        // short of their goals with it).
        let use_frontier = !checker.has_others();
        loop {
            let progress = Progress {
                extensions,
                samples,
                started,
                solved: self.solved,
            };
            if arrived || samples >= self.tuning.max_samples || budget.should_terminate(&progress) {
                break;
            }
            samples += 1;
            let first_new = self.tree.nodes.len();
            // Passages while no path to the goal is known: they are where a first path is hard
            // to find, and a gate leg is slow; once a path is known the rest of the mixture
            // refines it.
            if let Some(gap) = (!self.solved).then(|| self.draw_gap()).flatten() {
                if self.grow_through_gap(gap, &checker, &mut stats) {
                    extensions += 1;
                }
                if let Some(f) = frontier.as_mut() {
                    f.offer(&self.tree, first_new, &self.goal);
                }
                continue;
            }
            let centre = if self.solved || !use_frontier {
                None
            } else {
                let f = frontier.get_or_insert_with(|| Frontier::of(&self.tree, &self.goal));
                self.tree.nodes.get(f.id as usize).map(|n| n.state)
            };
            let sample = self.sampler.sample(&mut self.rng, &root, centre.as_ref());
            if self.grow_toward(sample.point, sample.kind, &checker, &mut stats) {
                extensions += 1;
            }
            if let Some(f) = frontier.as_mut() {
                f.offer(&self.tree, first_new, &self.goal);
            }
        }
        if !self.solved && !arrived {
            // One direct try at the goal from the most promising node that has not tried yet.
            if let Some(n) = self.goal_connection_candidate() {
                samples += 1;
                self.tree.nodes[n as usize].goal_tried = true;
                if self.extend(n, [self.goal.x, self.goal.y], &checker, &mut stats) {
                    extensions += 1;
                }
            }
        }
        stats.extensions = extensions;
        stats.samples = samples;

        let (status, plan, goal_path) = self.select_and_commit(&checker, &mut stats);
        let mut result = self.finish(status, plan, stats, started);
        result.goal_path = goal_path;
        result
    }

    fn finish(
        &mut self,
        status: PlannerStatus,
        plan: Option<Plan>,
        mut stats: CycleStats,
        started: Instant,
    ) -> CycleResult {
        stats.tree_size = self.tree.nodes.len();
        stats.elapsed = started.elapsed();
        CycleResult {
            status,
            plan,
            stats,
            goal_path: None,
        }
    }

    fn in_goal(&self, x: f64, y: f64) -> bool {
        self.goal.contains(x, y)
    }
}
