//! [`ClRrt`]: the CL-RRT planner of one agent (the cycle is described in the module doc of
//! [`crate::planner`]).

use super::propagator::{at_rest, ClosedLoopPropagator, NodeMemory};
use super::sampler::{GaussianSampler, PlannerRng, PointSampler, SampleKind};
use super::termination::{Progress, TerminationCondition};
use super::tree::{Brief, Node, Reroot, Tree, Verdict, NONE};
use super::validity::{KnowledgeChecker, StateValidityChecker};
use super::{
    ControllerMemory, CycleResult, CycleStats, GoalPath, Guide, Knowledge, Leg, Plan, PlanState,
    Planner, PlannerStatus,
};
use control::{ConfigError, RefPath};
use scenarios::geometry::Footprint;
use scenarios::{AgentSpec, Goal, OnGoal, Scenario};
use std::collections::VecDeque;
use std::time::Instant;

/// Control ticks between two stored nodes along a leg: later extensions can branch from a moving
/// car every 0.2 s (at 25 Hz) of every leg.
pub const NODE_SPACING_TICKS: usize = 5;

/// How many nearest nodes the k-d tree returns for the cost-to-go heuristic to choose from.
pub const NEAREST_CANDIDATES: usize = 6;

/// The least clearance (m) the planner keeps from obstacles and walls, whatever
/// `planner.clearance` says, when its prediction model steps coarser than the world's plant
/// (`timing.prediction_dt`): the car then drifts off its predictions, by a millimetre over most
/// plans, by centimetres over many (the speed loop's integrator settles slowly after a clamp),
/// until the agent re-roots at the measured state 2 cm off (`agent::cycle`); a plan that
/// grazed an obstacle by less would touch it.
pub const PREDICTION_CLEARANCE: f64 = 0.03;

/// Nodes asked when none of the nearest [`NEAREST_CANDIDATES`] has a clear line to a sample.
const WIDE_CANDIDATES: usize = 48;

/// Most points of a plan's trajectory: the bus capacity less a few ticks, so a publisher can
/// prepend the ticks before the plan starts.
pub const PLAN_CAPACITY: usize = ipc_types::TRAJECTORY_CAPACITY - 8;

/// After arriving at rest, a plan end must stay clear of moving things for this many ticks
/// (1 s): a parking spot that a crossing obstacle sweeps a moment later is no place to stop.
const PARK_TICKS: usize = 25;

/// After the first second, how often (s) a parked car is checked against the other agents'
/// trajectories; cars move at most a few metres per second, well under the safety distance per
/// step.
const LATE_PARK_STEP: f64 = 0.1;

/// How many nodes nearest the goal are considered for a direct goal leg and for a stop branch
/// toward it.
const GOAL_CANDIDATES: usize = 48;

/// Spacing of the footprints [`ClRrt::line_clear`] tests along a candidate leg's line, m.
const LINE_STEP: f64 = 1.0;

/// Shorter samples are not worth a leg, m.
const MIN_LEG: f64 = 0.5;

/// A node needs this many ticks of room below the tree's time horizon to be worth extending.
const MIN_LEG_TICKS: u32 = 25;

/// A tree with more poses than `CROWDED_POSES` is pruned at the next re-root to its most
/// promising `KEEP_POSES` (beyond them only the committed chain is kept); the gap between the
/// two lets it grow for a few cycles before the next pruning. No tree holds more than
/// `MAX_POSES` while growing. In real time the agent may keep fewer
/// ([`ClRrt::limit_kept_poses`]), never fewer than `MIN_KEEP_POSES`.
const CROWDED_POSES: usize = 80_000;
pub(crate) const KEEP_POSES: usize = 50_000;
const MAX_POSES: usize = 160_000;
pub(crate) const MIN_KEEP_POSES: usize = 2_000;

/// How far (in ticks from the root) the tree grows: ten plan capacities (200 s), so a path to a
/// goal further than one plan can reach is still found, then driven a plan at a time.
const MAX_TREE_TICKS: u32 = 10 * (PLAN_CAPACITY as u32 - 1);

/// A stop branch needs at most this many ticks (4 s) after its node.
const STOP_RESERVE: u32 = 100;

/// Partial ends tested for being a dead end, best first, and the spacing of the footprints
/// that test uses, m.
const ESCAPE_TRIES: usize = 12;
const ESCAPE_STEP: f64 = 0.75;

/// Nodes tried per cycle for a stop branch along a goal path, and for partial plans.
const STOP_TRIES: usize = 8;
const PARTIAL_STOP_TRIES: usize = 3;

/// A hard cap on samples per cycle, whatever the termination condition says.
const MAX_SAMPLES: u32 = 1_000_000;

/// Hysteresis: a new plan must beat the committed one by this much to replace it.
const KEEP_MARGIN_TIME: f64 = 0.2;
const KEEP_MARGIN_DIST: f64 = 0.5;

/// Seconds a parking goal end's rank loses per metre from the goal point: the first instant at
/// rest anywhere in the goal region is not the best place to park (a plan that swerves to stop
/// at the region's edge leaves the car askew, and a formation's slots with it).
const CENTRE_WEIGHT: f64 = 3.0;

/// A partial plan must end this much nearer the goal than the root to count as progress.
const PROGRESS: f64 = 0.5;

/// Below this speed (m/s) a root counts as at rest, able to hold where it is.
const ROOT_REST_SPEED: f64 = 1e-9;

/// Most legs of the direct chain toward the goal each cycle (eight legs of up to the horizon's
/// length reach far beyond one plan).
const DIRECT_LEGS: usize = 8;

/// An emergency stop brakes along every this many points of the committed trajectory, and
/// along the leg's reference when less than `MIN_BRAKE_PATH` metres of it are left.
const BRAKE_PATH_STEP: usize = 3;
const MIN_BRAKE_PATH: f64 = 1.0;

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

/// A node that may extend toward a sample, with its score (estimated arrival time there).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    score: f64,
    id: u32,
    /// The node's rear-axle position.
    pos: [f64; 2],
}

/// The last committed plan, with what re-deriving states on it needs.
#[derive(Debug, Clone)]
struct Committed {
    /// The root's memory (where the plan starts).
    memory: NodeMemory,
    /// The plan as returned.
    plan: Plan,
    /// The tree nodes of the plan, root first, when the tree still holds them.
    chain: Option<Vec<u32>>,
    /// Whether the first leg is a new one at the root (else it continues the leg the car is
    /// already on, and the executor does not reset the steering law).
    first_leg_new: bool,
}

/// Where the new root lies on the committed chain.
enum Located {
    /// Exactly on chain node `node`.
    AtNode(u32),
    /// Between two chain nodes, before `next`, on `next`'s leg.
    Between { next: u32, leg: u32 },
    /// At or after the end of the plan: the car holds at the end node.
    Parked { node: u32 },
}

/// The tree's node nearest the goal, not braking (the sampler's frontier), kept up to date as
/// nodes are added during one cycle's growth.
#[derive(Debug, Clone, Copy)]
struct Frontier {
    id: u32,
    d2: f64,
}

impl Frontier {
    /// The frontier of `tree` (its root while nothing else is nearer).
    fn of(tree: &Tree, goal: &Goal) -> Self {
        // Braking nodes are not indexed, so the nearest one is not braking.
        let id = tree
            .nearest([goal.x, goal.y], 1)
            .first()
            .copied()
            .unwrap_or(0);
        let d2 = tree
            .nodes
            .get(id as usize)
            .map_or(f64::INFINITY, |n| Self::d2(n, goal));
        Self { id, d2 }
    }

    /// Squared distance of a node from the goal point.
    fn d2(n: &Node, goal: &Goal) -> f64 {
        (n.state.x - goal.x).powi(2) + (n.state.y - goal.y).powi(2)
    }

    /// Takes the nearer of itself and the nodes from `first_new` on.
    fn offer(&mut self, tree: &Tree, first_new: usize, goal: &Goal) {
        for (i, n) in tree.nodes.iter().enumerate().skip(first_new) {
            let d2 = Self::d2(n, goal);
            if !n.braking && d2 < self.d2 {
                *self = Self { id: i as u32, d2 };
            }
        }
    }
}

/// The CL-RRT planner of one agent (see [`crate::planner`]).
#[derive(Debug, Clone)]
pub struct ClRrt {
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
    /// The committed endpoint in the current tree.
    prev_endpoint: Option<u32>,
    /// The goal end whose path the committed plan follows, in the current tree.
    prev_goal_end: Option<u32>,
    committed: Option<Committed>,
    /// Earlier committed plans, newest first, for braking along whichever is being driven.
    history: VecDeque<Committed>,
    checked_static: u64,
    checked_dynamic: u64,
    /// How many poses a re-root keeps of a crowded tree, and above how many it is crowded.
    keep_poses: usize,
    crowded_poses: usize,
    /// The references tried first every cycle, in order ([`ClRrt::set_guides`]).
    guides: Vec<Guide>,
    /// This cycle's first guide leg that came to rest clear: its rest node.
    guide_end: Option<u32>,
}

impl ClRrt {
    /// The planner of agent `spec` in `scenario`: its controllers from
    /// [`crate::tracking::controllers`], settings from `scenario.planner`, `.control` and
    /// `.timing`, its random generator seeded from the scenario seed and the agent id.
    pub fn new(spec: &AgentSpec, scenario: &Scenario) -> Result<Self, PlannerError> {
        Self::with_seed(spec, scenario, scenario.seed)
    }

    /// Like [`ClRrt::new`] with another seed (benchmarks draw many).
    pub fn with_seed(
        spec: &AgentSpec,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, PlannerError> {
        spec.vehicle.validate()?;
        let (guidance, speed) = crate::tracking::controllers(spec, &scenario.control)?;
        let control_dt = scenario.control_period();
        let prediction_dt = scenario.timing.prediction_dt;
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
            spec.vehicle,
            ControllerMemory { guidance, speed },
            control_dt,
            prediction_dt,
            scenario.control.min_coast_time,
        );
        let horizon = scenario.planner.horizon;
        let horizon = if horizon.is_finite() && horizon > 0.0 {
            horizon
        } else {
            12.0
        };
        let p = &spec.vehicle;
        let root = PlanState {
            x: spec.start.x,
            y: spec.start.y,
            theta: spec.start.theta,
            ..PlanState::default()
        };
        let tree = Tree::with_root(root_node(root, propagator.fresh_memory(&root), NONE));
        // The scenario's clearance: what the robot's tracking and perception need. The exact
        // prediction adds nothing to it; a coarser one needs its own floor.
        let clearance = if prediction_dt == scenario.timing.physics_dt {
            scenario.planner.clearance
        } else {
            scenario.planner.clearance.max(PREDICTION_CLEARANCE)
        };
        Ok(Self {
            max_leg: propagator.max_leg_length(horizon),
            propagator,
            footprint: Footprint::new(p).grown(clearance),
            clearance,
            sampler: GaussianSampler::new(&scenario.planner, spec.goal, scenario.world.bounds),
            rng: PlannerRng::new(seed, spec.id),
            goal: spec.goal,
            leave_on_goal: scenario.on_goal == OnGoal::Leave,
            control_dt,
            horizon_ticks: (horizon / control_dt).ceil() as usize,
            min_turn_radius: p.wheelbase / p.max_steer.tan(),
            v_max: p.max_speed,
            tree,
            spare: Tree::empty(),
            solved: false,
            prev_endpoint: None,
            prev_goal_end: None,
            committed: None,
            history: VecDeque::new(),
            checked_static: 0,
            checked_dynamic: 0,
            keep_poses: KEEP_POSES,
            crowded_poses: CROWDED_POSES,
            guides: Vec::new(),
            guide_end: None,
        })
    }

    /// Takes over the tree memory of `old`, a planner done with: a run started again, or the
    /// benchmark's next seed, then writes to memory already in use instead of memory the kernel
    /// must first hand out page by page (see [`Tree::reset`]). What this planner plans is
    /// unchanged.
    pub fn reuse_arenas(&mut self, old: ClRrt) {
        self.spare = old.tree;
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
        self.prev_goal_end = None;
        self.prev_endpoint = None;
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
        self.committed.as_ref().map(|c| &c.plan)
    }

    /// Forgets the plan returned last, as when the agent rejected it instead of committing it
    /// (SPEC 6): the plan committed before it is the committed one again, so the next root,
    /// predicted on that older plan, is recognised and continues exactly.
    pub fn discard_last_plan(&mut self) {
        self.committed = self.history.pop_front();
        self.prev_endpoint = None;
        self.prev_goal_end = None;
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

    /// Keeps at most `poses` (within [`MIN_KEEP_POSES`] and [`KEEP_POSES`]) of the tree at each
    /// re-root from now on, pruning to them once it holds 60 % more. Re-checking what was kept
    /// is the part of a cycle no deadline stops, and its cost grows with the tree: a real-time
    /// agent that gets little CPU keeps a smaller tree rather than miss its planning tick.
    pub fn limit_kept_poses(&mut self, poses: usize) {
        self.keep_poses = poses.clamp(MIN_KEEP_POSES, KEEP_POSES);
        self.crowded_poses = self.keep_poses * CROWDED_POSES / KEEP_POSES;
    }

    /// Poses in the tree (the closed-loop steps of all its legs).
    pub fn tree_poses(&self) -> usize {
        self.tree.poses.len()
    }

    /// One cycle from `root` (see [`crate::planner`]).
    pub fn cycle(
        &mut self,
        root: PlanState,
        knowledge: &Knowledge,
        budget: &dyn TerminationCondition,
    ) -> CycleResult {
        self.cycle_from(root, None, knowledge, budget)
    }

    /// One cycle from `root`; when the root does not lie on the committed plan (the first
    /// cycle, or after the car left its plan), its controllers start from `memory` (for example
    /// [`crate::executor::PlanExecutor::controller_snapshot`]) instead of fresh ones.
    pub fn cycle_from(
        &mut self,
        root: PlanState,
        memory: Option<&ControllerMemory>,
        knowledge: &Knowledge,
        budget: &dyn TerminationCondition,
    ) -> CycleResult {
        let started = Instant::now();
        let mut stats = CycleStats::default();
        let checker = KnowledgeChecker::new(knowledge, self.footprint);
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
        let use_frontier = checker.knowledge().other_ids().next().is_none();
        loop {
            let progress = Progress {
                extensions,
                samples,
                started,
                solved: self.solved,
            };
            if arrived || samples >= MAX_SAMPLES || budget.should_terminate(&progress) {
                break;
            }
            samples += 1;
            let centre = if self.solved || !use_frontier {
                None
            } else {
                let f = frontier.get_or_insert_with(|| Frontier::of(&self.tree, &self.goal));
                self.tree.nodes.get(f.id as usize).map(|n| n.state)
            };
            let sample = self.sampler.sample(&mut self.rng, &root, centre.as_ref());
            let first_new = self.tree.nodes.len();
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

    /// The direct chain (step 3): legs from the root straight at the goal, each as long as a
    /// leg may be and each from the last node of the one before that is not braking yet, so
    /// the car would drive the straight line without slowing down, until one comes to rest in
    /// the goal region or is cut short. In the open this is the straight path random samples
    /// only approximate; among obstacles it ends at the first one, cheaply. Returns the legs
    /// simulated.
    fn direct_chain(&mut self, checker: &KnowledgeChecker<'_>, stats: &mut CycleStats) -> u32 {
        let goal = [self.goal.x, self.goal.y];
        let mut from = 0u32;
        let mut legs = 0;
        for _ in 0..DIRECT_LEGS {
            let Some(n) = self.tree.nodes.get(from as usize) else {
                break;
            };
            if n.ticks + MIN_LEG_TICKS > MAX_TREE_TICKS {
                break;
            }
            let first_new = self.tree.nodes.len();
            if !self.extend(from, goal, checker, stats) {
                break;
            }
            legs += 1;
            let new = first_new as u32..self.tree.nodes.len() as u32;
            let nodes = &self.tree.nodes;
            // Cut short (by a collision or the horizon): no rest node at its end.
            let Some(end) = new.clone().last().filter(|&e| nodes[e as usize].rest) else {
                break;
            };
            if self.is_exact_end(&nodes[end as usize]) {
                break;
            }
            match new
                .rev()
                .find(|&i| !nodes[i as usize].braking && !nodes[i as usize].rest)
            {
                Some(next) => from = next,
                None => break,
            }
        }
        legs
    }

    /// Guide `k`'s leg from the root (step 3); its rest node if it comes to rest clear.
    fn guide_leg(
        &mut self,
        k: usize,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let guide = self.guides.get(k)?;
        let root = self.tree.nodes[0].state;
        let mut points = Vec::with_capacity(guide.path.len() + 1);
        points.push([root.x, root.y]);
        points.extend_from_slice(&guide.path);
        let path = RefPath::new(points).ok()?;
        let profile = self
            .propagator
            .profile_capped(path.length(), root.v, guide.speed);
        let leg = Leg {
            path,
            profile,
            steps: None,
            full_brake: false,
        };
        self.run_leg(0, leg, false, checker, stats)
    }

    /// The plan that brakes fully along the committed path from `from` (SPEC 6 emergency stop),
    /// recorded as the committed plan so the next cycle roots on it.
    ///
    /// `controllers` is what the car's controllers hold now (the executor's): the prediction
    /// starts from them when `from` is not exactly a tick of the committed plan (a measured state
    /// off the prediction). Fresh controllers there would predict a different speed from the one
    /// the car then drives, and every plan rooted on this one would inherit the difference.
    pub fn emergency_stop_plan(
        &mut self,
        from: PlanState,
        controllers: Option<&ControllerMemory>,
    ) -> Plan {
        let memory = self.memory_at(&from).unwrap_or_else(|| match controllers {
            Some(c) => self.propagator.memory_with(&from, c),
            None => self.propagator.fresh_memory(&from),
        });
        let plan = self.emergency_plan(&from, &memory);
        self.commit(Committed {
            memory,
            plan: plan.clone(),
            chain: None,
            first_leg_new: true,
        });
        plan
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

    // ---- step 1 and 2: root, re-root, re-check ----

    /// Roots the tree at `root`: re-rooted on the committed plan when the root lies on it,
    /// fresh otherwise; then re-checks what was kept.
    fn prepare_root(
        &mut self,
        root: PlanState,
        memory: Option<&ControllerMemory>,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) {
        let located = self.locate(&root);
        let static_changed = checker.knowledge().static_revision() != self.checked_static;
        let dynamic_changed = checker.knowledge().dynamic_revision() != self.checked_dynamic;
        self.checked_static = checker.knowledge().static_revision();
        self.checked_dynamic = checker.knowledge().dynamic_revision();
        let (derived, located) = match located {
            Some((derived, Some(located))) => (derived, located),
            Some((derived, None)) => {
                // On the committed plan, but the tree no longer holds it (after an emergency
                // plan or a cycle without a plan): a fresh tree from the exact memory.
                self.reset_tree(root_node(root, derived, NONE));
                return;
            }
            None => {
                let memory = match memory {
                    Some(m) => self.propagator.memory_with(&root, m),
                    None => self.propagator.fresh_memory(&root),
                };
                self.reset_tree(root_node(root, memory, NONE));
                return;
            }
        };
        let time_shift = match located {
            Located::Parked { node } => self
                .tree
                .nodes
                .get(node as usize)
                .is_some_and(|n| n.state.t != root.t),
            _ => false,
        };
        let full = static_changed;
        let dynamic = full || dynamic_changed || (time_shift && checker.has_time_dependence());
        let same_root = match located {
            Located::AtNode(0) => true,
            Located::Parked { node: 0 } => !time_shift,
            _ => false,
        };
        let crowded = self.tree.poses.len() > self.crowded_poses;
        if same_root && !dynamic && !crowded {
            // The same root and nothing new to check against: the tree stands as it is.
            self.prev_endpoint = self.chain_end();
            self.recompute_solved();
            return;
        }
        let spare = std::mem::replace(&mut self.spare, Tree::empty());
        let old = &self.tree;
        let parked = matches!(located, Located::Parked { .. });
        let (root_node_, seeds, shift) = match located {
            Located::AtNode(n) => {
                let src = &old.nodes[n as usize];
                (
                    Node {
                        parent: NONE,
                        poses: (0, 0),
                        ticks: 0,
                        ..src.clone()
                    },
                    old.children_of(n),
                    0.0,
                )
            }
            Located::Between { next, leg } => (root_node(root, derived, leg), vec![next], 0.0),
            Located::Parked { node } => {
                let src = &old.nodes[node as usize];
                let shift = root.t - src.state.t;
                let mut n = Node {
                    parent: NONE,
                    poses: (0, 0),
                    ticks: 0,
                    ..src.clone()
                };
                n.state.t = root.t;
                (n, old.children_of(node), shift)
            }
        };
        let endpoint = self.chain_end();
        let goal_end = self.prev_goal_end;
        let mut protect = vec![false; old.nodes.len()];
        if let Some(chain) = self.committed.as_ref().and_then(|c| c.chain.as_ref()) {
            for &n in chain {
                if let Some(p) = protect.get_mut(n as usize) {
                    *p = true;
                }
            }
        }
        let goal = self.goal;
        let in_goal = move |p: &PlanState| goal.contains(p.x, p.y);
        let dt = self.control_dt;
        let mut checked = 0u64;
        // A tree too big to keep whole keeps its most promising subtrees.
        let priority = crowded.then(|| self.subtree_promise());
        let how = Reroot {
            root: root_node_,
            seeds: &seeds,
            shift,
            max_poses: self.keep_poses,
            protect: &protect,
            priority: priority.as_deref(),
        };
        let (tree, remap, pruned) = old.rebuilt(spare, how, in_goal, |node, poses| {
            if !dynamic {
                return Verdict {
                    valid: true,
                    park_ok: node.park_ok,
                };
            }
            checked += poses.len() as u64;
            let fp = checker.footprint();
            let valid = poses.iter().all(|p| {
                let placed = fp.at(p.x, p.y, p.theta);
                (!full || checker.static_valid(&placed)) && checker.dynamic_valid(&placed, p.t)
            });
            let park_ok = node.rest && valid && {
                checked += PARK_TICKS as u64;
                park_clear(checker, &node.state, dt)
            };
            Verdict { valid, park_ok }
        });
        stats.steps_checked += checked;
        stats.pruned = pruned;
        // The committed chain in the new ids, as far as it survived.
        let map = |n: u32| remap.get(n as usize).copied().unwrap_or(NONE);
        // Parked, the committed end is the new root itself.
        self.prev_endpoint = if parked {
            Some(0)
        } else {
            endpoint.map(map).filter(|&n| n != NONE)
        };
        self.prev_goal_end = goal_end.map(map).filter(|&n| n != NONE);
        self.spare = std::mem::replace(&mut self.tree, tree);
        // The chain's ids were the old tree's; the cycle commits a new one (or none).
        if let Some(c) = self.committed.as_mut() {
            c.chain = None;
        }
        self.recompute_solved();
    }

    /// Per node, the best estimated arrival time at the goal over its subtree (its own: its
    /// time plus the travel time of the straight distance to the goal from its speed). Parents
    /// have smaller ids than their children, so one pass from the last id back suffices.
    fn subtree_promise(&self) -> Vec<f64> {
        let g = [self.goal.x, self.goal.y];
        let nodes = &self.tree.nodes;
        let mut best: Vec<f64> = nodes
            .iter()
            .map(|n| {
                let d = (n.state.x - g[0]).hypot(n.state.y - g[1]);
                n.state.t + self.travel_time(d, n.state.v)
            })
            .collect();
        for i in (1..nodes.len()).rev() {
            let p = nodes[i].parent as usize;
            if p < i {
                best[p] = best[p].min(best[i]);
            }
        }
        best
    }

    /// The last node of the committed chain.
    fn chain_end(&self) -> Option<u32> {
        self.committed.as_ref()?.chain.as_ref()?.last().copied()
    }

    fn reset_tree(&mut self, root: Node) {
        std::mem::swap(&mut self.tree, &mut self.spare);
        self.tree.reset(root);
        self.prev_endpoint = None;
        self.prev_goal_end = None;
        self.solved = false;
        if let Some(c) = self.committed.as_mut() {
            c.chain = None;
        }
    }

    fn recompute_solved(&mut self) {
        self.solved = self.tree.ends().any(|(_, n)| self.is_exact_end(n));
    }

    /// Whether `root` is a tick of the committed plan (within the tolerances); then its full
    /// memory (re-derived by re-simulating the plan) and where it lies on the chain.
    fn locate(&self, root: &PlanState) -> Option<(NodeMemory, Option<Located>)> {
        let c = self.committed.as_ref()?;
        let start = c.plan.start_time()?;
        let kf = (root.t - start) / self.control_dt;
        let k = kf.round();
        if k.is_nan()
            || k < 0.0
            || (root.t - (start + k * self.control_dt)).abs() > ROOT_TIME_TOLERANCE
        {
            return None;
        }
        let k = k as usize;
        let derived = self.derive(c, k);
        let s = derived.state();
        let close = |a: f64, b: f64| (a - b).abs() <= ROOT_STATE_TOLERANCE;
        let dtheta = vehicle::wrap_angle(s.theta - root.theta).abs();
        let same = close(s.x, root.x)
            && close(s.y, root.y)
            && dtheta <= ROOT_STATE_TOLERANCE
            && close(s.v, root.v)
            && close(s.delta, root.delta);
        if !same {
            return None;
        }
        let located = c.chain.as_ref().and_then(|chain| self.on_chain(chain, k));
        Some((derived, located))
    }

    /// Where tick `k` of the committed plan lies on its chain of tree nodes.
    fn on_chain(&self, chain: &[u32], k: usize) -> Option<Located> {
        let nodes = &self.tree.nodes;
        let last = *chain.last()?;
        let end_ticks = nodes.get(last as usize)?.ticks as usize;
        if k >= end_ticks {
            return Some(Located::Parked { node: last });
        }
        let i = chain
            .iter()
            .rposition(|&n| nodes.get(n as usize).is_some_and(|x| x.ticks as usize <= k))?;
        let here = chain[i];
        if nodes[here as usize].ticks as usize == k {
            return Some(Located::AtNode(here));
        }
        let next = *chain.get(i + 1)?;
        Some(Located::Between {
            next,
            leg: nodes[next as usize].leg,
        })
    }

    /// The memory at tick `k` of a committed plan: re-simulated from its root along its legs,
    /// as the executor drives them; past the end the car holds.
    fn derive(&self, c: &Committed, k: usize) -> NodeMemory {
        let total = c.plan.trajectory.len().saturating_sub(1);
        let mut left = k.min(total);
        let mut memory = c.memory.clone();
        for (i, leg) in c.plan.legs.iter().enumerate() {
            if left == 0 {
                break;
            }
            let run = leg.steps.unwrap_or(usize::MAX).min(left);
            let new_leg = i > 0 || c.first_leg_new;
            let mut r = self.propagator.rollout(&memory, leg, new_leg);
            let ran = r.run(run, |_, _| true);
            memory = r.memory();
            left -= ran;
            if ran < run {
                break;
            }
        }
        memory
    }

    /// The memory at `s` if it is a tick of the committed plan.
    fn memory_at(&self, s: &PlanState) -> Option<NodeMemory> {
        self.locate(s).map(|(m, _)| m)
    }

    // ---- step 3 and 4: grow ----

    /// One extension toward `target`: the best of the nearest nodes by the heuristic of the
    /// module doc, then a leg from it.
    fn grow_toward(
        &mut self,
        target: [f64; 2],
        kind: SampleKind,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> bool {
        if !checker.knowledge().bounds().contains(target[0], target[1])
            || self.tree.poses.len() >= MAX_POSES
        {
            return false;
        }
        if kind == SampleKind::Goal {
            // A follower free to its slot samples the goal disc thousands of times a cycle.
            let (centre, radius) = self.sampler.goal_disc();
            self.tree.focus_on(centre, radius, MIN_LEG);
            // Most of them land where the tree is thickest: with that many nodes nearer than
            // the shortest leg, every node of both rings is too near to leave from, and the
            // sample gives no leg (what `candidates` below would find, at a fraction of the cost).
            if self.tree.crowded(target, MIN_LEG, WIDE_CANDIDATES) {
                return false;
            }
        }
        // One query for both rings: the nearest [`NEAREST_CANDIDATES`] are the first of the
        // [`WIDE_CANDIDATES`] nearest (ties by id either way), and most samples in a grown tree
        // need the wide ring, so asking twice cost a second query for most of them.
        let ring = self.tree.nearest_briefs(target, WIDE_CANDIDATES);
        let (near, far) = ring.split_at(ring.len().min(NEAREST_CANDIDATES));
        let scored = self.candidates(target, kind, near);
        // The best candidate whose straight reference is clear of static obstacles (a leg that
        // follows a clear line usually survives). When none of the nearest has one (a target
        // behind a wall, say), the wider ring is probed next: the nearest nodes then are the
        // ones pressed against the obstacle, and extending them only adds more nodes there.
        let clear = self
            .first_clear(&scored, target, checker, stats)
            .or_else(|| {
                self.first_clear(&self.candidates(target, kind, far), target, checker, stats)
            });
        // Failing that the best one, whose leg still adds its collision-free start to the tree.
        let Some(from) = clear.or(scored.first().map(|c| c.id)) else {
            return false;
        };
        if kind == SampleKind::Goal {
            self.tree.nodes[from as usize].goal_tried = true;
        }
        self.extend(from, target, checker, stats)
    }

    /// Those of the nodes `near` that may extend toward `target`, with their scores (estimated
    /// arrival time at the target: the node's time plus a turn toward it and the straight
    /// after it, speeding up from the node's speed), best first. Indexed nodes are never
    /// braking ones.
    fn candidates(&self, target: [f64; 2], kind: SampleKind, near: &[&Brief]) -> Vec<Candidate> {
        let root_t = self.tree.nodes[0].state.t;
        let r_min = self.min_turn_radius;
        let mut scored: Vec<Candidate> = Vec::with_capacity(near.len());
        for n in near {
            if n.ticks + MIN_LEG_TICKS > MAX_TREE_TICKS {
                continue;
            }
            let (dx, dy) = (target[0] - n.x, target[1] - n.y);
            // sqrt, not hypot: this runs for every candidate of every sample.
            let d = (dx * dx + dy * dy).sqrt();
            if d < MIN_LEG {
                continue;
            }
            let (s, c) = (n.sin, n.cos);
            // Inside a minimum turning circle: not reachable without reversing.
            let inside = |side: f64| {
                let (cx, cy) = (n.x - side * r_min * s, n.y + side * r_min * c);
                let (ex, ey) = (target[0] - cx, target[1] - cy);
                ex * ex + ey * ey < r_min * r_min
            };
            if inside(1.0) || inside(-1.0) {
                continue;
            }
            // A goal leg shorter than the braking distance overshoots the goal.
            if kind == SampleKind::Goal && d < self.propagator.braking_length(n.v) {
                continue;
            }
            let alpha = vehicle::wrap_angle(dy.atan2(dx) - n.theta).abs();
            let score = (n.t - root_t) + self.travel_time(d + r_min * alpha, n.v);
            scored.push(Candidate {
                score,
                id: n.id,
                pos: [n.x, n.y],
            });
        }
        scored.sort_by(|a, b| a.score.total_cmp(&b.score));
        scored
    }

    /// The first of `scored` whose straight reference to `target` is clear of static
    /// obstacles.
    fn first_clear(
        &self,
        scored: &[Candidate],
        target: [f64; 2],
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        // The position from the candidate, not the node: a node is several hundred bytes, and
        // reading it here was a cache miss per candidate.
        scored
            .iter()
            .find(|c| self.line_clear(c.pos, self.pulled_in(c.pos, target), checker, stats))
            .map(|c| c.id)
    }

    /// `target`, pulled in toward `origin` to at most the longest leg.
    fn pulled_in(&self, origin: [f64; 2], target: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (target[0] - origin[0], target[1] - origin[1]);
        // Plainly within the longest leg (by a margin far beyond `hypot`'s rounding), the
        // target stays, without the `hypot`; the answer is the one below.
        if dx * dx + dy * dy < self.max_leg * self.max_leg * (1.0 - 1e-9) {
            return [origin[0] + dx, origin[1] + dy];
        }
        let d = dx.hypot(dy);
        let scale = if d > self.max_leg {
            self.max_leg / d
        } else {
            1.0
        };
        [origin[0] + dx * scale, origin[1] + dy * scale]
    }

    /// Whether the car's footprint, slid along the straight line `from -> to` (every
    /// [`LINE_STEP`] metres, facing along it), stays clear of the walls and static obstacles.
    fn line_clear(
        &self,
        from: [f64; 2],
        to: [f64; 2],
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> bool {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let d = dx.hypot(dy);
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let heading = dy.atan2(dx);
        let n = (d / LINE_STEP).ceil() as usize;
        (1..=n).all(|k| {
            stats.probes += 1;
            let f = k as f64 / n as f64;
            checker.static_valid(
                &self
                    .footprint
                    .at(from[0] + f * dx, from[1] + f * dy, heading),
            )
        })
    }

    /// A lower estimate of the time to drive `d` metres from speed `v`: accelerating at the
    /// profile's rate up to `v_max`, then at `v_max`.
    fn travel_time(&self, d: f64, v: f64) -> f64 {
        let (v_max, a) = (self.v_max.max(0.1), self.propagator.accel().max(0.1));
        let v = v.clamp(0.0, v_max);
        let ramp = (v_max * v_max - v * v) / (2.0 * a);
        if d <= ramp {
            ((v * v + 2.0 * a * d).sqrt() - v) / a
        } else {
            (v_max - v) / a + (d - ramp) / v_max
        }
    }

    /// Among the nodes nearest the goal, the one that would reach it soonest by a direct leg
    /// (estimated) and has not tried yet.
    fn goal_connection_candidate(&self) -> Option<u32> {
        let g = [self.goal.x, self.goal.y];
        let root_t = self.tree.nodes[0].state.t;
        self.tree
            .nearest(g, GOAL_CANDIDATES)
            .into_iter()
            .filter_map(|i| self.tree.nodes.get(i as usize).map(|n| (i, n)))
            .filter(|(_, n)| {
                !n.goal_tried && !n.braking && n.ticks + MIN_LEG_TICKS <= MAX_TREE_TICKS
            })
            .filter_map(|(i, n)| {
                let (dx, dy) = (g[0] - n.state.x, g[1] - n.state.y);
                let d = dx.hypot(dy);
                let alpha = vehicle::wrap_angle(dy.atan2(dx) - n.state.theta).abs();
                let usable = d >= MIN_LEG.max(self.propagator.braking_length(n.state.v));
                usable.then(|| {
                    let time = self.travel_time(d + self.min_turn_radius * alpha, n.state.v);
                    (n.state.t - root_t + time, i)
                })
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i)
    }

    /// Simulates a leg from node `from` toward `target` (pulled in to the longest leg), keeping
    /// a node every [`NODE_SPACING_TICKS`] ticks and a rest node where the car stops; stops at
    /// the first colliding tick (keeping what came before it) or at the horizon.
    fn extend(
        &mut self,
        from: u32,
        target: [f64; 2],
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> bool {
        let Some(start) = self.tree.nodes.get(from as usize) else {
            return false;
        };
        let origin = start.pos();
        let (dx, dy) = (target[0] - origin[0], target[1] - origin[1]);
        let d = dx.hypot(dy);
        if d.is_nan() || d < MIN_LEG {
            return false;
        }
        let target = self.pulled_in(origin, target);
        // A car cannot come to rest at a target its footprint does not fit at.
        stats.probes += 1;
        if !checker.static_valid(&self.footprint.at(target[0], target[1], dy.atan2(dx))) {
            return false;
        }
        let Some(leg) = self.propagator.leg_to(origin, target, start.state.v) else {
            return false;
        };
        self.run_leg(from, leg, false, checker, stats);
        true
    }

    /// Simulates `leg` from node `from` as a new leg (module doc, step 3); returns the rest node
    /// it ends in when it ends at rest, clear for parking.
    fn run_leg(
        &mut self,
        from: u32,
        leg: Leg,
        is_stop: bool,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let start = self.tree.nodes.get(from as usize)?;
        let mut rollout = self.propagator.rollout(&start.memory, &leg, true);
        let profile = leg.profile;
        let leg_id = self.tree.legs.len() as u32;
        self.tree.legs.push(leg);

        let dt = self.control_dt;
        let horizon = self.horizon_ticks;
        let goal = self.goal;
        let mut parent = from;
        let mut parent_ticks = start.ticks;
        let mut parent_entry = start.goal_entry;
        let t0 = start.state.t;
        let mut ticks = 0usize;
        let mut created = 0usize;
        loop {
            let chunk_start = self.tree.poses.len();
            let (mut hit, mut rest, mut braking) = (false, false, false);
            let poses = &mut self.tree.poses;
            let ran = rollout.run(NODE_SPACING_TICKS, |s, step| {
                ticks += 1;
                braking = step.progress.s >= profile.brake_start();
                let p = PlanState::from_car(s, t0 + ticks as f64 * dt);
                poses.push(p);
                if !checker.pose_valid(p.x, p.y, p.theta, p.t) {
                    hit = true;
                    return false;
                }
                if at_rest(s, step, &profile) {
                    rest = true;
                    return false;
                }
                ticks < horizon
            });
            stats.steps_simulated += ran as u64;
            stats.steps_checked += ran as u64;
            if hit {
                self.tree.poses.truncate(chunk_start);
                break;
            }
            let end = self.tree.poses.len();
            if end == chunk_start {
                break;
            }
            let state = self.tree.poses[end - 1];
            let entry = parent_entry.or_else(|| {
                self.tree.poses[chunk_start..end]
                    .iter()
                    .find(|p| goal.contains(p.x, p.y))
                    .map(|p| p.t)
            });
            let park_ok = rest && {
                stats.steps_checked += PARK_TICKS as u64;
                park_clear(checker, &state, dt)
            };
            let node = Node {
                parent,
                leg: leg_id,
                poses: (chunk_start as u32, end as u32),
                state,
                memory: rollout.memory(),
                ticks: parent_ticks + (end - chunk_start) as u32,
                rest,
                park_ok,
                goal_entry: entry,
                goal_tried: false,
                stop_tried: false,
                is_stop,
                braking: braking && !rest,
            };
            let node_ticks = node.ticks;
            let exact = self.is_exact_end(&node);
            parent = self.tree.push(node);
            created += 1;
            self.solved |= exact;
            parent_ticks = node_ticks;
            parent_entry = entry;
            if rest {
                return park_ok.then_some(parent);
            }
            if ticks >= horizon || node_ticks > MAX_TREE_TICKS {
                break;
            }
        }
        if created == 0 {
            // Nothing uses the leg: give its slot back.
            self.tree.legs.pop();
        }
        None
    }

    /// A stop branch from node `from`: straight ahead along its heading, braking to rest over
    /// the comfortable braking distance (SPEC 4's fit) after `t_min` of coasting; returns the
    /// rest node if it is clear. A node is tried once.
    fn stop_branch(
        &mut self,
        from: u32,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let n = self.tree.nodes.get_mut(from as usize)?;
        if n.stop_tried {
            return None;
        }
        n.stop_tried = true;
        let s = n.state;
        let d = self.propagator.stop_distance(s.v);
        let (sin, cos) = s.theta.sin_cos();
        let leg = self
            .propagator
            .leg_to([s.x, s.y], [s.x + d * cos, s.y + d * sin], s.v)?;
        self.run_leg(from, leg, true, checker, stats)
    }

    // ---- step 5 and 6: select, commit ----

    /// Whether a node is a plan end that reaches the goal.
    fn is_exact_end(&self, n: &Node) -> bool {
        if !(n.rest && n.park_ok) {
            return false;
        }
        if self.leave_on_goal {
            n.goal_entry.is_some()
        } else {
            self.in_goal(n.state.x, n.state.y)
        }
    }

    /// Picks the plan end (module doc, step 5), builds the plan and commits it; also says which
    /// path to the goal the plan follows, if any.
    fn select_and_commit(
        &mut self,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> (PlannerStatus, Option<Plan>, Option<GoalPath>) {
        let cap = (PLAN_CAPACITY - 1) as u32;
        let root = self.tree.nodes[0].state;
        let g = [self.goal.x, self.goal.y];
        let dist_goal = |s: &PlanState| (s.x - g[0]).hypot(s.y - g[1]);
        // The root can be a plan end when it is at rest and stays clear where it stands.
        let root_rest = root.v <= ROOT_REST_SPEED && {
            stats.steps_checked += PARK_TICKS as u64;
            park_clear(checker, &root, self.control_dt)
        };
        {
            let r = &mut self.tree.nodes[0];
            r.rest = root_rest;
            r.park_ok = root_rest;
            if r.goal_entry.is_none() && self.goal.contains(root.x, root.y) {
                r.goal_entry = Some(root.t);
            }
        }
        // The stop branch of each node, if any, in one pass.
        let mut stop_of = vec![NONE; self.tree.nodes.len()];
        for (i, n) in self.tree.ends() {
            if n.is_stop && n.park_ok && n.ticks <= cap {
                if let Some(slot) = stop_of.get_mut(n.parent as usize) {
                    *slot = i;
                }
            }
        }

        let mut end = None;
        let mut goal_path = None;
        let guide_end = self.guide_end.take().filter(|&g| {
            let n = &self.tree.nodes[g as usize];
            n.rest && n.park_ok && n.ticks <= cap
        });
        if let Some(g) = guide_end {
            end = Some(g);
            self.prev_goal_end = None;
            if self.is_exact_end(&self.tree.nodes[g as usize]) {
                goal_path = Some(self.goal_path(g));
                self.prev_goal_end = Some(g);
            }
        } else if let Some(goal_end) = self.best_goal_end() {
            end = if self.tree.nodes[goal_end as usize].ticks <= cap {
                Some(goal_end)
            } else {
                self.stop_along(goal_end, cap, &stop_of, checker, stats)
            };
            if end.is_some() {
                goal_path = Some(self.goal_path(goal_end));
                self.prev_goal_end = Some(goal_end);
            }
        }
        if end.is_none() {
            self.prev_goal_end = None;
            end = self.best_partial_end(cap, checker, stats);
        }
        let Some(end) = end else {
            self.prev_endpoint = None;
            return (PlannerStatus::Timeout, None, None);
        };
        let end_node = &self.tree.nodes[end as usize];
        let reaches_goal = self.is_exact_end(end_node);
        let status = if goal_path.is_some() {
            PlannerStatus::ExactSolution
        } else if dist_goal(&end_node.state) < dist_goal(&root) - PROGRESS {
            PlannerStatus::ApproximateSolution
        } else {
            PlannerStatus::Timeout
        };
        let chain = self.tree.path_to(end);
        let plan = self.plan_along(&chain, reaches_goal);
        let first_leg_new = chain
            .get(1)
            .is_none_or(|&c| self.tree.nodes[c as usize].leg != self.tree.nodes[0].leg);
        let memory = self.tree.nodes[0].memory.clone();
        self.prev_endpoint = Some(end);
        self.commit(Committed {
            memory,
            plan: plan.clone(),
            chain: Some(chain),
            first_leg_new,
        });
        (status, Some(plan), goal_path)
    }

    /// When the path to `n` arrives in the goal region.
    fn arrival(&self, n: &Node) -> f64 {
        if self.leave_on_goal {
            n.goal_entry.unwrap_or(n.state.t)
        } else {
            n.state.t
        }
    }

    /// How a goal end ranks, lower first: its arrival time and, for a car that parks there,
    /// [`CENTRE_WEIGHT`] seconds per metre from the goal point.
    fn goal_rank(&self, n: &Node) -> f64 {
        if self.leave_on_goal {
            self.arrival(n)
        } else {
            let off = (n.state.x - self.goal.x).hypot(n.state.y - self.goal.y);
            self.arrival(n) + CENTRE_WEIGHT * off
        }
    }

    /// The goal end of least rank ([`ClRrt::goal_rank`]) anywhere in the tree; the committed
    /// one unless the new best ranks clearly better (no dithering).
    fn best_goal_end(&self) -> Option<u32> {
        let best = self
            .tree
            .ends()
            .filter(|(_, n)| self.is_exact_end(n))
            .map(|(i, n)| (self.goal_rank(n), i))
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let keep = self.prev_goal_end.and_then(|p| {
            let n = self.tree.nodes.get(p as usize)?;
            (self.is_exact_end(n) && self.goal_rank(n) <= best.0 + KEEP_MARGIN_TIME).then_some(p)
        });
        Some(keep.unwrap_or(best.1))
    }

    /// A plan end on the way to `goal_end` when the whole path does not fit in one plan: the
    /// latest node with room for a stop branch that has a clear one (tried from the latest
    /// backwards, [`STOP_TRIES`] new tries at most), or a rest node on the path.
    fn stop_along(
        &mut self,
        goal_end: u32,
        cap: u32,
        stop_of: &[u32],
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let chain = self.tree.path_to(goal_end);
        let mut tries = 0;
        // The root is not a stop on the way: holding there would stall on a known path.
        for &n in chain.iter().skip(1).rev() {
            let node = &self.tree.nodes[n as usize];
            if node.ticks + STOP_RESERVE > cap && !(node.rest && node.ticks <= cap) {
                continue;
            }
            if node.rest && node.park_ok {
                return Some(n);
            }
            if let Some(&c) = stop_of.get(n as usize).filter(|&&c| c != NONE) {
                return Some(c);
            }
            if node.stop_tried {
                continue;
            }
            if tries >= STOP_TRIES {
                break;
            }
            tries += 1;
            if let Some(c) = self.stop_branch(n, checker, stats) {
                if self.tree.nodes[c as usize].ticks <= cap {
                    return Some(c);
                }
            }
        }
        None
    }

    /// The best safe end toward the goal when no goal path is known: among the rest nodes (and
    /// stop branches from the few moving nodes nearest the goal), the one nearest the goal that
    /// is not a dead end ([`ClRrt::escapable`]); the committed end unless the new one is clearly
    /// nearer (no dithering). With no escapable end among the best the root holds if it can,
    /// else the committed end if it is escapable, else no plan (so the car brakes), since
    /// driving into a dead end is worse than waiting.
    fn best_partial_end(
        &mut self,
        cap: u32,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let root_t = self.tree.nodes[0].state.t;
        let g = [self.goal.x, self.goal.y];
        let v_max = self.v_max;
        let h = |n: &Node| {
            (n.state.x - g[0]).hypot(n.state.y - g[1]) + 0.01 * v_max * (n.state.t - root_t)
        };
        let mut ends: Vec<(f64, u32)> = self
            .tree
            .ends()
            .filter(|(_, n)| n.park_ok && n.ticks <= cap)
            .map(|(i, n)| (h(n), i))
            .collect();
        let best_rest = ends.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        // The few moving nodes nearest the goal that could still stop within the plan, best
        // first; squared distances keep this pass over every node cheap.
        let mut moving: Vec<(f64, u32)> = Vec::with_capacity(PARTIAL_STOP_TRIES + 1);
        for (i, n) in self.tree.nodes.iter().enumerate() {
            if n.rest || n.braking || n.stop_tried || n.ticks + STOP_RESERVE > cap {
                continue;
            }
            let (dx, dy) = (n.state.x - g[0], n.state.y - g[1]);
            let d2 = dx * dx + dy * dy;
            if moving.len() == PARTIAL_STOP_TRIES && moving.last().is_some_and(|w| d2 >= w.0) {
                continue;
            }
            let at = moving.partition_point(|m| m.0 <= d2);
            moving.insert(at, (d2, i as u32));
            moving.truncate(PARTIAL_STOP_TRIES);
        }
        for (_, n) in moving {
            if h(&self.tree.nodes[n as usize]) >= best_rest - KEEP_MARGIN_DIST {
                continue;
            }
            if let Some(c) = self.stop_branch(n, checker, stats) {
                let node = &self.tree.nodes[c as usize];
                if node.ticks <= cap {
                    ends.push((h(node), c));
                }
            }
        }
        ends.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best = None;
        for &(hn, i) in ends.iter().take(ESCAPE_TRIES) {
            let s = self.tree.nodes[i as usize].state;
            if i == 0 || self.escapable(&s, checker, stats) {
                best = Some((hn, i));
                break;
            }
        }
        // No escapable end among the best: a car at rest that stays clear where it stands
        // holds; otherwise it drives on to its committed end if that still is one (the best
        // ends can all lie in a pocket ahead of it), and failing that commits nothing, so it
        // brakes (the node's no-safe-plan stop; a car already at rest stays), replanning every
        // cycle, rather than drive on to a dead end it could never leave.
        let (hb, b) = match best {
            Some(b) => b,
            None if ends.iter().any(|e| e.1 == 0) => return Some(0),
            None => {
                if let Some(p) = self.committed_rest_end(cap) {
                    let s = self.tree.nodes[p as usize].state;
                    if self.escapable(&s, checker, stats) {
                        return Some(p);
                    }
                }
                stats.dead_end = !ends.is_empty();
                return None;
            }
        };
        let keep = self
            .committed_rest_end(cap)
            .filter(|&p| p != b)
            .and_then(|p| {
                let n = &self.tree.nodes[p as usize];
                let close = h(n) <= hb + KEEP_MARGIN_DIST;
                (close && (p == 0 || self.escapable(&n.state, checker, stats))).then_some(p)
            });
        Some(keep.unwrap_or(b))
    }

    /// The committed end, while it still is a rest node clear to stand at within a plan's
    /// `cap` ticks: the end a plan may keep.
    fn committed_rest_end(&self, cap: u32) -> Option<u32> {
        let p = self.prev_endpoint?;
        let n = self.tree.nodes.get(p as usize)?;
        (n.rest && n.park_ok && n.ticks <= cap).then_some(p)
    }

    /// Whether a car at rest at `s` can drive on without reversing: straight ahead, or a
    /// quarter turn left or right on a circle a little wider than its tightest, is clear of the
    /// walls and static obstacles. A rest spot that fails all three is a dead end for a car
    /// that cannot reverse.
    fn escapable(
        &self,
        s: &PlanState,
        checker: &KnowledgeChecker<'_>,
        stats: &mut CycleStats,
    ) -> bool {
        let r = 1.2 * self.min_turn_radius;
        let (sin, cos) = s.theta.sin_cos();
        let clear = |x: f64, y: f64, theta: f64, stats: &mut CycleStats| {
            stats.probes += 1;
            checker.static_valid(&self.footprint.at(x, y, theta))
        };
        let steps = ((2.0 * r) / ESCAPE_STEP).ceil() as usize;
        let straight = (1..=steps).all(|k| {
            let d = k as f64 * ESCAPE_STEP;
            clear(s.x + d * cos, s.y + d * sin, s.theta, stats)
        });
        if straight {
            return true;
        }
        let arc_steps = ((std::f64::consts::FRAC_PI_2 * r) / ESCAPE_STEP).ceil() as usize;
        [1.0f64, -1.0].iter().any(|&side| {
            // Centre of the turn: r to the left (side 1) or right (side -1) of the rear axle.
            let (cx, cy) = (s.x - side * r * sin, s.y + side * r * cos);
            (1..=arc_steps).all(|k| {
                let phi = side * std::f64::consts::FRAC_PI_2 * k as f64 / arc_steps as f64;
                let heading = s.theta + phi;
                let (hs, hc) = heading.sin_cos();
                clear(cx + side * r * hs, cy - side * r * hc, heading, stats)
            })
        })
    }

    /// Length and duration of the path root -> `end`.
    fn goal_path(&self, end: u32) -> GoalPath {
        let root = self.tree.nodes[0].state;
        let mut length = 0.0;
        let mut last = [root.x, root.y];
        for id in self.tree.path_to(end).into_iter().skip(1) {
            for p in self.tree.poses_of(&self.tree.nodes[id as usize]) {
                length += (p.x - last[0]).hypot(p.y - last[1]);
                last = [p.x, p.y];
            }
        }
        let n = &self.tree.nodes[end as usize];
        GoalPath {
            length,
            duration: self.arrival(n) - root.t,
            fits_one_plan: n.ticks <= (PLAN_CAPACITY - 1) as u32,
        }
    }

    fn commit(&mut self, c: Committed) {
        if let Some(old) = self.committed.replace(c) {
            self.history.push_front(Committed { chain: None, ..old });
            self.history.truncate(4);
        }
    }

    /// The plan along `chain` (root first).
    fn plan_along(&self, chain: &[u32], reaches_goal: bool) -> Plan {
        let nodes = &self.tree.nodes;
        let root = nodes[0].state;
        let mut trajectory = vec![root.point()];
        let mut steering = vec![root.delta];
        let mut legs: Vec<Leg> = Vec::new();
        let mut current = NONE;
        let mut steps = 0usize;
        for &id in chain.iter().skip(1) {
            let n = &nodes[id as usize];
            if n.leg != current {
                if let Some(leg) = self.tree.legs.get(current as usize) {
                    legs.push(Leg {
                        steps: Some(steps),
                        ..leg.clone()
                    });
                }
                current = n.leg;
                steps = 0;
            }
            steps += n.pose_count();
            for p in self.tree.poses_of(n) {
                trajectory.push(p.point());
                steering.push(p.delta);
            }
        }
        if let Some(leg) = self.tree.legs.get(current as usize) {
            legs.push(Leg {
                steps: None,
                ..leg.clone()
            });
        }
        Plan {
            legs,
            trajectory,
            steering,
            reaches_goal,
        }
    }

    /// Full braking from `from` along the leg being driven at `from.t` (or straight ahead when
    /// no committed plan covers that time).
    fn emergency_plan(&self, from: &PlanState, from_memory: &NodeMemory) -> Plan {
        let dt = self.control_dt;
        let path = self
            .committed
            .iter()
            .chain(self.history.iter())
            .find_map(|c| {
                let start = c.plan.start_time()?;
                if from.t + ROOT_TIME_TOLERANCE < start {
                    return None;
                }
                let k = ((from.t - start) / dt).round().max(0.0) as usize;
                // Along the committed trajectory itself, the swept path that was checked: a car
                // braking on the leg's reference line instead tracks that line more tightly
                // than the faster plan did and can cut into what the plan went round.
                let ahead: Vec<[f64; 2]> = std::iter::once([from.x, from.y])
                    .chain(
                        c.plan
                            .trajectory
                            .iter()
                            .skip(k + 1)
                            .step_by(BRAKE_PATH_STEP)
                            .map(|p| [p.x, p.y]),
                    )
                    .collect();
                RefPath::new(ahead)
                    .ok()
                    .filter(|p| p.length() >= MIN_BRAKE_PATH)
                    .or_else(|| leg_at(&c.plan.legs, k).map(|l| l.path.clone()))
            })
            .or_else(|| {
                let (s, c) = from.theta.sin_cos();
                RefPath::new(vec![[from.x, from.y], [from.x + c, from.y + s]]).ok()
            });
        let mut trajectory = vec![from.point()];
        let mut steering = vec![from.delta];
        let mut legs = Vec::new();
        if let Some(path) = path {
            let leg = self.propagator.brake_leg(path);
            let mut out = Vec::new();
            self.propagator.propagate_into(
                from_memory,
                &leg,
                true,
                from.t,
                PLAN_CAPACITY - 1,
                &mut out,
            );
            for p in &out {
                trajectory.push(p.point());
                steering.push(p.delta);
            }
            legs.push(leg);
        }
        if let Some(last) = trajectory.last_mut() {
            // At rest even if the capacity ran out first (it cannot at full braking).
            last.v = 0.0;
        }
        let reaches_goal = trajectory.last().is_some_and(|p| self.in_goal(p.x, p.y));
        Plan {
            legs,
            trajectory,
            steering,
            reaches_goal: reaches_goal && !self.leave_on_goal,
        }
    }
}

impl Planner for ClRrt {
    fn cycle(
        &mut self,
        root: PlanState,
        knowledge: &Knowledge,
        budget: &dyn TerminationCondition,
    ) -> CycleResult {
        ClRrt::cycle(self, root, knowledge, budget)
    }
}

/// The leg on which tick `k` of a plan is driven (the last leg past the end).
fn leg_at(legs: &[Leg], k: usize) -> Option<&Leg> {
    let mut left = k;
    for leg in legs {
        match leg.steps {
            Some(n) if left >= n => left -= n,
            _ => return Some(leg),
        }
    }
    legs.last()
}

/// A root node at `s` with `memory`, on leg `leg`.
fn root_node(s: PlanState, memory: NodeMemory, leg: u32) -> Node {
    Node {
        parent: NONE,
        leg,
        poses: (0, 0),
        state: s,
        memory,
        ticks: 0,
        rest: false,
        park_ok: false,
        goal_entry: None,
        goal_tried: false,
        stop_tried: false,
        is_stop: false,
        braking: false,
    }
}

/// Whether a car at rest at `s` stays clear of moving things for [`PARK_TICKS`] ticks, and of
/// the other agents for as long as their trajectories are known (checked every
/// [`LATE_PARK_STEP`] s after the first second): a car waiting where a higher-priority car will
/// pass later would only be found in the way when it is too late to move.
fn park_clear(checker: &KnowledgeChecker<'_>, s: &PlanState, dt: f64) -> bool {
    if !checker.has_time_dependence() {
        return true;
    }
    let fp = checker.footprint().at(s.x, s.y, s.theta);
    if !(1..=PARK_TICKS).all(|j| checker.dynamic_valid(&fp, s.t + j as f64 * dt)) {
        return false;
    }
    let Some(end) = checker.others_horizon() else {
        return true;
    };
    let mut t = s.t + PARK_TICKS as f64 * dt;
    while t < end {
        t = (t + LATE_PARK_STEP).min(end);
        if !checker.others_valid(&fp, t) {
            return false;
        }
    }
    true
}
