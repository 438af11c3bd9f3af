//! [`Problem`]: what one planner plans, built outside it: the car, where it starts and where it
//! goes, the closed loop it predicts with, the prediction's timing, its sampler and
//! its random stream. [`Problem::for_agent`] builds an agent's from a scenario;
//! a test or a benchmark can write one out field by field, with no agent, scenario or bus
//! around the planner ([`super::ClRrt::for_problem`]).

use super::sampler::{GaussianSampler, PlannerRng};
use super::{ControllerMemory, PlanState};
use control::{
    AnyGuidance, AnySpeedController, ConfigError, Fuzzy, FuzzyConfig, FuzzyRules, Los, LosConfig,
    Pi, PiGains, PurePursuit,
};
use scenarios::{AgentSpec, ControlSettings, ControllerKind, Goal, GuidanceKind};
use scenarios::{OnGoal, Scenario};
use vehicle::VehicleParams;

/// One planning problem (SPEC 5): plan the car from `start` into `goal`. The walls and
/// obstacles are the [`super::Environment`] each cycle is checked against.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The car.
    pub vehicle: VehicleParams,
    /// Where the first tree is rooted (later cycles are given their roots).
    pub start: PlanState,
    /// Where it goes.
    pub goal: Goal,
    /// Whether a plan ends on entering the goal region (`Leave`) or at rest in it (`Park`).
    pub on_goal: OnGoal,
    /// The steering law and speed controller the tree's legs are simulated with, as the
    /// executor will drive them (fresh: no memory yet).
    pub controllers: ControllerMemory,
    /// The control period, s: one tick of every leg.
    pub control_dt: f64,
    /// The prediction model's step, s (at most `control_dt`).
    pub prediction_dt: f64,
    /// Whether the prediction steps as the world's plant does, so the car drives what was
    /// predicted exactly; otherwise the planner keeps a floor of clearance
    /// ([`super::Tuning::prediction_clearance`]).
    pub prediction_exact: bool,
    /// The speed profile's least coasting time before braking, s (`control.min_coast_time`).
    pub min_coast_time: f64,
    /// Where the tree samples (eq. 35).
    pub sampler: GaussianSampler,
    /// The planner's random stream.
    pub rng: PlannerRng,
}

impl Problem {
    /// Agent `spec`'s problem in `scenario`, its random stream from `seed` and the agent's id.
    pub fn for_agent(
        spec: &AgentSpec,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        let (guidance, speed) = controllers(spec, &scenario.control)?;
        Ok(Self {
            vehicle: spec.vehicle,
            start: PlanState {
                x: spec.start.x,
                y: spec.start.y,
                theta: spec.start.theta,
                ..PlanState::default()
            },
            goal: spec.goal,
            on_goal: scenario.on_goal,
            controllers: ControllerMemory { guidance, speed },
            control_dt: scenario.control_period(),
            prediction_dt: scenario.timing.prediction_dt,
            prediction_exact: scenario.timing.prediction_dt == scenario.timing.physics_dt,
            min_coast_time: scenario.control.min_coast_time,
            sampler: GaussianSampler::new(&scenario.planner, spec.goal, scenario.world.bounds),
            rng: PlannerRng::new(seed, spec.id),
        })
    }
}

/// The steering law and speed controller an agent's spec asks for, fresh.
pub fn controllers(
    spec: &AgentSpec,
    settings: &ControlSettings,
) -> Result<(AnyGuidance, AnySpeedController), ConfigError> {
    let p = &spec.vehicle;
    let guidance: AnyGuidance = match spec.guidance {
        GuidanceKind::PurePursuit => PurePursuit::new(p, settings.anchor)?.into(),
        GuidanceKind::Los => Los::new(
            p,
            LosConfig {
                n: settings.los_factor,
                acceptance_radius: settings.los_switch_radius,
            },
        )?
        .into(),
    };
    let speed: AnySpeedController = match spec.controller {
        ControllerKind::Pi => Pi::new(
            p,
            PiGains {
                kp: settings.kp,
                ki: settings.ki,
                ..PiGains::default()
            },
        )?
        .into(),
        ControllerKind::Fuzzy => Fuzzy::new(
            p,
            FuzzyConfig {
                rules: FuzzyRules(settings.fuzzy_rules),
                ..FuzzyConfig::default()
            },
        )?
        .into(),
    };
    Ok((guidance, speed))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::tests::{circle, rect};
    use crate::planner::{
        ClRrt, CycleResult, Environment, ExtensionBudget, Knowledge, ObstacleList, PlannerStatus,
        Tuning,
    };
    use scenarios::{Bounds, Obstacle, PlannerSettings};

    /// A car from (0, 0) heading east to (40, 0), written out with no scenario.
    fn problem(seed: u64) -> Problem {
        let vehicle = VehicleParams::default();
        let goal = Goal {
            x: 40.0,
            y: 0.0,
            radius: 1.5,
        };
        let bounds = walls();
        Problem {
            vehicle,
            start: PlanState::default(),
            goal,
            on_goal: OnGoal::Park,
            controllers: ControllerMemory {
                guidance: PurePursuit::new(&vehicle, 1.0).unwrap().into(),
                speed: Pi::new(&vehicle, PiGains::default()).unwrap().into(),
            },
            control_dt: 0.04,
            prediction_dt: 0.04,
            prediction_exact: true,
            min_coast_time: 0.5,
            sampler: GaussianSampler::new(&PlannerSettings::default(), goal, bounds),
            rng: PlannerRng::new(seed, 1),
        }
    }

    fn walls() -> Bounds {
        Bounds {
            xmin: -10.0,
            ymin: -20.0,
            xmax: 50.0,
            ymax: 20.0,
        }
    }

    /// A wall across the straight line from the southern edge, with a gap to its north, and a
    /// post south of the line.
    fn obstacles() -> Vec<Obstacle> {
        vec![
            rect(0, [20.0, -6.0], [2.0, 28.0]),
            circle(1, [30.0, -6.0], 2.0, [0.0, 0.0]),
        ]
    }

    /// Cycles from the start until a plan reaches the goal (at most `cycles`).
    fn plan(
        planner: &mut ClRrt,
        environment: &impl Environment,
        cycles: usize,
    ) -> Vec<CycleResult> {
        let mut results = Vec::new();
        for _ in 0..cycles {
            let r = planner.cycle(PlanState::default(), environment, &ExtensionBudget(200));
            let done = r.status == PlannerStatus::ExactSolution;
            results.push(r);
            if done {
                break;
            }
        }
        results
    }

    #[test]
    fn a_problem_written_out_by_hand_is_planned_around_a_fixed_obstacle_list() {
        let list = ObstacleList::new(walls(), &obstacles());
        let mut planner = ClRrt::for_problem(problem(7), Tuning::DEFAULT).unwrap();
        let last = planner
            .solve(PlanState::default(), &list, &ExtensionBudget(200), 20)
            .unwrap();
        assert_eq!(last.status, PlannerStatus::ExactSolution);
        let plan = last.plan.as_ref().unwrap();
        let end = plan.trajectory.last().unwrap();
        assert!(
            (end.x - 40.0).hypot(end.y) <= 1.5,
            "ends at ({}, {})",
            end.x,
            end.y
        );
        assert_eq!(end.v, 0.0);
        // Through the gap: north of the wall's end (y = 8) where it passes x = 20.
        let at_wall = plan
            .trajectory
            .iter()
            .min_by(|a, b| (a.x - 20.0).abs().total_cmp(&(b.x - 20.0).abs()))
            .unwrap();
        assert!(at_wall.y > 8.0, "passes the wall at y = {}", at_wall.y);
    }

    #[test]
    fn the_fixed_list_and_an_agents_knowledge_grow_the_same_tree() {
        let list = ObstacleList::new(walls(), &obstacles());
        let mut knowledge = Knowledge::new(walls());
        knowledge.set_obstacles(obstacles(), 0.0);
        for seed in [1, 2, 3] {
            let mut by_list = ClRrt::for_problem(problem(seed), Tuning::DEFAULT).unwrap();
            let mut by_knowledge = ClRrt::for_problem(problem(seed), Tuning::DEFAULT).unwrap();
            let a = plan(&mut by_list, &list, 5);
            let b = plan(&mut by_knowledge, &knowledge, 5);
            assert_eq!(a.len(), b.len(), "seed {seed}");
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.status, y.status, "seed {seed}");
                assert_eq!(x.plan, y.plan, "seed {seed}");
                assert_eq!(x.stats.steps_checked, y.stats.steps_checked, "seed {seed}");
                assert_eq!(x.stats.tree_size, y.stats.tree_size, "seed {seed}");
            }
            assert_eq!(
                by_list.tree_edges(),
                by_knowledge.tree_edges(),
                "seed {seed}"
            );
        }
    }
}
