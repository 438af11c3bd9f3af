//! Benchmark helpers: time to a first feasible plan with the whole map known, the cost of
//! growing a whole run's tree, two maps to measure them on (a cluttered field and a slalom),
//! and the naive closed loop the rates are compared with (`naive.rs`).
//!
//! `fleet bench planner` runs the measurement and prints the table (build with `--release`;
//! nothing asserts on time).

use super::{
    AnyOf, ClRrt, ExtensionBudget, FirstSolution, Knowledge, PlanState, PlannerRng, PlannerStatus,
};
use scenarios::{Scenario, ScenarioError};

mod naive;
pub use naive::{bench_naive_loop, NaiveSample, NAIVE_DISCS, NAIVE_STEP, NAIVE_SUBSTEPS};
use std::fmt::Write as _;
use std::time::{Duration, Instant};

/// One run of [`bench_first_solution`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BenchSample {
    /// A plan to the goal was found within the cycles allowed.
    pub success: bool,
    /// Wall-clock time from the first cycle's start to the end of the cycle that found it (the
    /// whole time when it failed).
    pub time_to_first_solution: Duration,
    /// Length of the first path to the goal, m (0 on failure); on a large map longer than one
    /// plan (see [`super::GoalPath`]).
    pub length: f64,
    /// Its duration to the arrival in the goal region, s (0 on failure).
    pub duration: f64,
    /// Closed-loop ticks simulated, all cycles together.
    pub steps_simulated: u64,
    /// Closed-loop states checked for validity, all cycles together.
    pub steps_checked: u64,
    /// Footprint tests off the closed loop ([`super::CycleStats::probes`]), all cycles together.
    pub probes: u64,
    /// Extensions attempted, all cycles together.
    pub extensions: u64,
    /// Cycles run.
    pub cycles: u32,
    /// Wall-clock time of all cycles.
    pub elapsed: Duration,
}

/// The planner of agent `agent_id` of `scenario` seeded by `seed`, what it knows (every
/// obstacle, no other agents) and its root (its start, standing still); `None` for an unknown
/// agent or an unbuildable planner.
fn standing_start(
    scenario: &Scenario,
    agent_id: u32,
    seed: u64,
) -> Option<(ClRrt, Knowledge, PlanState)> {
    let spec = scenario.agent(agent_id)?;
    let planner = ClRrt::with_seed(spec, scenario, seed).ok()?;
    let mut knowledge = Knowledge::new(scenario.world.bounds);
    knowledge.set_obstacles(scenario.obstacles.clone(), 0.0);
    let root = PlanState {
        x: spec.start.x,
        y: spec.start.y,
        theta: spec.start.theta,
        v: spec.start.speed,
        delta: 0.0,
        t: 0.0,
    };
    Some((planner, knowledge, root))
}

/// Plans for agent `agent_id` of `scenario` from its start with every obstacle known (no other
/// agents, one thread), with the random generator seeded by `seed`, repeating cycles of the
/// scenario's extension budget (each stopping early at a first plan to the goal) until a plan
/// reaches the goal or `max_cycles` cycles ran. The car stands at its start meanwhile, so the
/// tree is kept whole from cycle to cycle. An unknown agent or an unbuildable planner gives an
/// unsuccessful, empty sample.
pub fn bench_first_solution(
    scenario: &Scenario,
    agent_id: u32,
    seed: u64,
    max_cycles: u32,
) -> BenchSample {
    bench_first_solution_reusing(scenario, agent_id, seed, max_cycles, &mut None)
}

/// [`bench_first_solution`] with the tree memory of the planner in `arenas` (the one the run
/// before left there, if any), leaving its own there for the next: an agent plans cycle after
/// cycle in the same memory, and a benchmark that handed each seed fresh memory measured the
/// kernel's page faults too (a twentieth of the time on `clutter`). What is planned is the same.
pub fn bench_first_solution_reusing(
    scenario: &Scenario,
    agent_id: u32,
    seed: u64,
    max_cycles: u32,
    arenas: &mut Option<ClRrt>,
) -> BenchSample {
    let mut sample = BenchSample::default();
    let Some((mut planner, knowledge, root)) = standing_start(scenario, agent_id, seed) else {
        return sample;
    };
    if let Some(old) = arenas.take() {
        planner.reuse_arenas(old);
    }
    let budget = AnyOf(ExtensionBudget(scenario.planner.extensions), FirstSolution);
    let started = Instant::now();
    for _ in 0..max_cycles {
        let result = planner.cycle(root, &knowledge, &budget);
        sample.cycles += 1;
        sample.steps_simulated += result.stats.steps_simulated;
        sample.steps_checked += result.stats.steps_checked;
        sample.probes += result.stats.probes;
        sample.extensions += u64::from(result.stats.extensions);
        match (result.status, &result.plan) {
            (PlannerStatus::ExactSolution, Some(_)) => {
                sample.success = true;
                if let Some(path) = result.goal_path {
                    sample.length = path.length;
                    sample.duration = path.duration;
                }
                break;
            }
            (PlannerStatus::InvalidStart, _) => break,
            _ => {}
        }
    }
    sample.elapsed = started.elapsed();
    sample.time_to_first_solution = sample.elapsed;
    *arenas = Some(planner);
    sample
}

/// One run of [`bench_grown_tree`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GrowSample {
    /// Cycles run.
    pub cycles: u32,
    /// Extensions (legs simulated), all cycles together.
    pub extensions: u64,
    /// Samples drawn, those that gave no leg included, all cycles together.
    pub samples: u64,
    /// Closed-loop states checked for validity, all cycles together.
    pub steps_checked: u64,
    /// Nodes in the tree after the last cycle.
    pub tree_size: usize,
    /// Wall-clock time of all cycles.
    pub elapsed: Duration,
}

/// Grows agent `agent_id`'s tree (as [`bench_first_solution`]: its start, the car standing,
/// every obstacle known) for `cycles` whole cycles of the scenario's extension budget, not
/// stopping at a first path: the trees of whole runs, 10 000 nodes and more, where most samples
/// give no leg, which the first-path benchmark never reaches. `None` for an unknown agent or an
/// unbuildable planner.
pub fn bench_grown_tree(
    scenario: &Scenario,
    agent_id: u32,
    seed: u64,
    cycles: u32,
) -> Option<GrowSample> {
    let (mut planner, knowledge, root) = standing_start(scenario, agent_id, seed)?;
    let budget = ExtensionBudget(scenario.planner.extensions);
    let mut sample = GrowSample::default();
    let started = Instant::now();
    for _ in 0..cycles {
        let result = planner.cycle(root, &knowledge, &budget);
        sample.cycles += 1;
        sample.extensions += u64::from(result.stats.extensions);
        sample.samples += u64::from(result.stats.samples);
        sample.steps_checked += result.stats.steps_checked;
        sample.tree_size = result.stats.tree_size;
        if result.status == PlannerStatus::InvalidStart {
            break;
        }
    }
    sample.elapsed = started.elapsed();
    Some(sample)
}

/// A 100 m square with `discs` random discs (radius 1 to 3 m, none within 8 m of the start or
/// the goal), one car from (5, 50) heading east to (95, 50); `Err` only if the generated text
/// failed validation (a bug).
pub fn cluttered_scenario(seed: u64, discs: usize) -> Result<Scenario, ScenarioError> {
    let mut rng = PlannerRng::new(seed, 0);
    let mut text = String::from(
        "name = \"cluttered\"\nseed = 1\nduration = 120.0\n[world]\nbounds = [0.0, 0.0, 100.0, 100.0]\n\
         [[agent]]\nid = 1\nstart = { x = 5.0, y = 50.0, theta = 0.0 }\ngoal = { x = 95.0, y = 50.0 }\n",
    );
    let mut placed = 0;
    while placed < discs {
        let (x, y, r) = (
            4.0 + 92.0 * rng.uniform(),
            4.0 + 92.0 * rng.uniform(),
            1.0 + 2.0 * rng.uniform(),
        );
        let clear = |cx: f64, cy: f64| (x - cx).hypot(y - cy) > r + 8.0;
        if clear(5.0, 50.0) && clear(95.0, 50.0) {
            let _ = write!(
                text,
                "[[obstacle]]\nshape = \"circle\"\ncenter = [{x}, {y}]\nradius = {r}\n"
            );
            placed += 1;
        }
    }
    scenarios::load_str(&text, "cluttered")
}

/// Four 1 m walls across a field 30 m high, `wall_spacing` apart, each with a 4 m gap whose
/// centre lies `gap_offset` above, then below, the centre line (alternately); one car from the
/// centre line at x = 4 to the centre line 5 m short of the far edge. `slalom_scenario(20.0,
/// 4.0)` is a moderate slalom, `slalom_scenario(16.0, 8.0)` one whose gaps sit near the side
/// walls. `Err` only if the generated text failed validation (a bug, or a spacing too small for
/// the start and goal to clear the walls).
pub fn slalom_scenario(wall_spacing: f64, gap_offset: f64) -> Result<Scenario, ScenarioError> {
    let length = 5.0 * wall_spacing + 5.0;
    let mut text = format!(
        "name = \"slalom\"\nseed = 1\nduration = 120.0\n[world]\nbounds = [0.0, 0.0, {length}, 30.0]\n\
         [[agent]]\nid = 1\nstart = {{ x = 4.0, y = 15.0, theta = 0.0 }}\ngoal = {{ x = {}, y = 15.0 }}\n",
        length - 5.0
    );
    for i in 1..=4 {
        let x = wall_spacing * i as f64;
        let centre = if i % 2 == 1 {
            15.0 + gap_offset
        } else {
            15.0 - gap_offset
        };
        let (g0, g1) = (
            (centre - 2.0).clamp(0.0, 30.0),
            (centre + 2.0).clamp(0.0, 30.0),
        );
        for (y0, y1) in [(0.0, g0), (g1, 30.0)] {
            if y1 - y0 <= 0.0 {
                continue;
            }
            let _ = write!(
                text,
                "[[obstacle]]\nshape = \"rect\"\ncenter = [{x}, {}]\nsize = [1.0, {}]\n",
                0.5 * (y0 + y1),
                y1 - y0
            );
        }
    }
    scenarios::load_str(&text, "slalom")
}
