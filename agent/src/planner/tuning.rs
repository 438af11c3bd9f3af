//! [`Tuning`]: the numbers that shape how [`super::ClRrt`] grows, prunes and selects, with their
//! defaults and why each is what it is; and [`PLAN_CAPACITY`], the one limit the bus sets.
//!
//! The scenario's `[planner]` table sets the look-ahead (`horizon`) and the `clearance`
//! ([`Tuning::for_scenario`]); the rest are the planner's own and change only from code (a
//! test or a benchmark that plans with [`super::ClRrt::with_tuning`]).

use scenarios::PlannerSettings;

/// Most points of a plan's trajectory: the bus capacity less a few ticks, so a publisher can
/// prepend the ticks before the plan starts.
pub const PLAN_CAPACITY: usize = ipc_types::TRAJECTORY_CAPACITY - 8;

/// How the planner grows, prunes and selects. Defaults: [`Tuning::DEFAULT`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tuning {
    /// Most seconds of look-ahead one leg may simulate (`planner.horizon`, 12 s).
    pub horizon: f64,
    /// The clearance (m) every plan keeps from obstacles and walls (`planner.clearance`,
    /// 0.1 m).
    pub clearance: f64,
    /// The least clearance (m) kept whatever `clearance` says, when the prediction model steps
    /// coarser than the world's plant (`timing.prediction_dt`), 0.03 m: the car then drifts off
    /// its predictions, by a millimetre over most plans, by centimetres over many (the speed
    /// loop's integrator settles slowly after a clamp), until the agent re-roots at the
    /// measured state 2 cm off (`agent::cycle`); a plan that grazed an obstacle by less would
    /// touch it.
    pub prediction_clearance: f64,
    /// Control ticks between two stored nodes along a leg, 5: later extensions can branch from
    /// a moving car every 0.2 s (at 25 Hz) of every leg.
    pub node_spacing_ticks: usize,
    /// How many nearest nodes the k-d tree returns for the cost-to-go heuristic to choose
    /// from, 6.
    pub nearest_candidates: usize,
    /// Nodes asked when none of the nearest `nearest_candidates` has a clear line to a sample,
    /// 48.
    pub wide_candidates: usize,
    /// How many nodes nearest the goal are considered for a direct goal leg, 48.
    pub goal_candidates: usize,
    /// Spacing (m) of the footprints tested along a candidate leg's straight line, 1 m.
    pub line_step: f64,
    /// Shorter samples (m) are not worth a leg, 0.5 m.
    pub min_leg: f64,
    /// A node needs this many ticks of room below the tree's time horizon to be worth
    /// extending, 25.
    pub min_leg_ticks: u32,
    /// How far (in ticks from the root) the tree grows: ten plan capacities (200 s), so a path
    /// to a goal further than one plan can reach is still found, then driven a plan at a time.
    pub max_tree_ticks: u32,
    /// Most legs of the direct chain toward the goal each cycle, 8 (eight legs of up to the
    /// horizon's length reach far beyond one plan).
    pub direct_legs: usize,
    /// A hard cap on samples per cycle, whatever the termination condition says, 1 000 000.
    pub max_samples: u32,
    /// A tree with more poses than this (80 000) is pruned at the next re-root to its most
    /// promising `keep_poses`; the gap between the two lets it grow for a few cycles before the
    /// next pruning.
    pub crowded_poses: usize,
    /// Poses a crowded tree keeps at a re-root (50 000; beyond them only the committed chain).
    pub keep_poses: usize,
    /// No tree holds more poses than this while growing, 160 000.
    pub max_poses: usize,
    /// In real time the agent may keep fewer poses ([`super::ClRrt::limit_kept_poses`]), never
    /// fewer than this, 2 000.
    pub min_keep_poses: usize,
    /// After arriving at rest, a plan end must stay clear of moving things for this many ticks
    /// (25, 1 s): a parking spot that a crossing obstacle sweeps a moment later is no place to
    /// stop.
    pub park_ticks: usize,
    /// After the first second, how often (s) a parked car is checked against the other
    /// agents' trajectories, 0.1 s: cars move at most a few metres per second, well under the
    /// safety distance per step.
    pub late_park_step: f64,
    /// A stop branch needs at most this many ticks after its node, 100 (4 s).
    pub stop_reserve: u32,
    /// Nodes tried per cycle for a stop branch along a goal path, 8.
    pub stop_tries: usize,
    /// Moving nodes tried per cycle for a stop branch toward the goal for a partial plan, 3.
    pub partial_stop_tries: usize,
    /// Partial ends tested for being a dead end, best first, 12.
    pub escape_tries: usize,
    /// Spacing (m) of the footprints the dead-end test places, 0.75 m.
    pub escape_step: f64,
    /// Hysteresis: a new goal end must arrive this much sooner (s) than the committed one to
    /// replace it, 0.2 s.
    pub keep_margin_time: f64,
    /// Hysteresis: a new partial end must be this much nearer (m) the goal than the committed
    /// one to replace it, 0.5 m.
    pub keep_margin_dist: f64,
    /// Seconds a parking goal end's rank loses per metre from the goal point, 3: the first
    /// instant at rest anywhere in the goal region is not the best place to park (a plan that
    /// swerves to stop at the region's edge leaves the car askew, and a formation's slots with
    /// it).
    pub centre_weight: f64,
    /// A partial plan must end this much (m) nearer the goal than the root to count as
    /// progress, 0.5 m.
    pub progress: f64,
    /// An emergency stop brakes along every this many points of the committed trajectory, 3.
    pub brake_path_step: usize,
    /// ... and along the leg's reference when less than this (m) of that trajectory is left,
    /// 1 m.
    pub min_brake_path: f64,
    /// The share of samples that are narrow passages ([`super::gaps`]) when the map has any
    /// and no path to the goal is known, 0.15 (taken from the rest of the mixture).
    pub gap_share: f64,
    /// Passages up to this many car widths wide count as narrow, 3.
    pub gap_widths: f64,
    /// A gate leg's coasting speed through a passage the footprint just fits (m/s), 1.3: slow
    /// enough for the shortest lookahead, so the car tracks the passage's axis closely; half
    /// a metre per second more per metre of room to spare.
    pub gate_speed: f64,
    /// The widest radius of a gate leg's turn onto the passage's axis, in minimum turning
    /// radii, 1.5 (each try draws one from 1 to this).
    pub gate_turn: f64,
    /// How far inside the passage's axis a gate leg's quarter turn aims at most, m, 0.6 (each
    /// try draws from three quarters of this to all of it, scaled down by the square of the
    /// share of a right angle for a shallower turn): the closed loop runs wide of a sharp turn
    /// and is still turning where the arc ends.
    pub gate_inset: f64,
    /// Most tries per passage and cycle (gate legs, and extensions toward its entry when no
    /// node can take one), 24.
    pub gate_legs: u32,
}

impl Tuning {
    /// Every default, as documented on each field.
    pub const DEFAULT: Tuning = Tuning {
        horizon: 12.0,
        clearance: scenarios::DEFAULT_CLEARANCE,
        prediction_clearance: 0.03,
        node_spacing_ticks: 5,
        nearest_candidates: 6,
        wide_candidates: 48,
        goal_candidates: 48,
        line_step: 1.0,
        min_leg: 0.5,
        min_leg_ticks: 25,
        max_tree_ticks: 10 * (PLAN_CAPACITY as u32 - 1),
        direct_legs: 8,
        max_samples: 1_000_000,
        crowded_poses: 80_000,
        keep_poses: 50_000,
        max_poses: 160_000,
        min_keep_poses: 2_000,
        park_ticks: 25,
        late_park_step: 0.1,
        stop_reserve: 100,
        stop_tries: 8,
        partial_stop_tries: 3,
        escape_tries: 12,
        escape_step: 0.75,
        keep_margin_time: 0.2,
        keep_margin_dist: 0.5,
        centre_weight: 3.0,
        progress: 0.5,
        brake_path_step: 3,
        min_brake_path: 1.0,
        gap_share: 0.15,
        gap_widths: 3.0,
        gate_speed: 1.3,
        gate_turn: 1.5,
        gate_inset: 0.6,
        gate_legs: 24,
    };

    /// The defaults with what the scenario's `[planner]` table sets (`horizon`, `clearance`).
    pub fn for_scenario(planner: &PlannerSettings) -> Self {
        Self {
            horizon: planner.horizon,
            clearance: planner.clearance,
            ..Self::DEFAULT
        }
    }
}

impl Default for Tuning {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_the_scenario_defaults_where_the_scenario_sets_them() {
        let scenario = PlannerSettings::default();
        assert_eq!(Tuning::for_scenario(&scenario), Tuning::DEFAULT);
        let wide = PlannerSettings {
            horizon: 20.0,
            clearance: 0.3,
            ..scenario
        };
        let t = Tuning::for_scenario(&wide);
        assert_eq!((t.horizon, t.clearance), (20.0, 0.3));
        assert_eq!(t.node_spacing_ticks, Tuning::DEFAULT.node_spacing_ticks);
    }

    #[test]
    fn a_crowded_tree_is_pruned_to_fewer_poses_than_it_may_hold() {
        let t = Tuning::DEFAULT;
        assert!(t.min_keep_poses < t.keep_poses);
        assert!(t.keep_poses < t.crowded_poses);
        assert!(t.crowded_poses < t.max_poses);
        assert!(t.max_tree_ticks as usize > PLAN_CAPACITY);
    }
}
