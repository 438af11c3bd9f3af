//! The validated scenario: what the world, the agents and the monitor run from.
//!
//! Every value here has passed the checks of [`crate::load_str`]; the field docs give each key's
//! name in the file, its default and its constraint. Units: metres, seconds, radians, m/s.

use serde::{Deserialize, Serialize};
use vehicle::VehicleParams;

/// Largest number of agents a scenario may hold; agent ids run from 1 to this.
pub const MAX_AGENTS: u32 = 64;

/// Most obstacles (static and moving together) a scenario may hold: what one perception
/// message and one truth message carry (`ipc_types::MAX_OBSTACLES`). More would reach neither
/// the planners nor the monitor.
pub const MAX_OBSTACLES: usize = 256;

/// The most `planner.extensions` a scenario may ask per cycle: a tree holds at most 160 000
/// simulated states (the planner stops growing it there), reached long before.
pub const MAX_EXTENSIONS: u32 = 100_000;

/// Most corners a polygon obstacle may have: what one perception message carries per obstacle
/// (`ipc_types::MAX_POLYGON_VERTICES`); a larger outline is several polygons.
pub const MAX_POLYGON_POINTS: usize = 16;

/// A loaded and validated scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    /// `name` (required): a label for reports.
    pub name: String,
    /// Where the text came from (a path, or `builtin:<name>`); errors are reported against it.
    pub origin: String,
    /// The source text, so a run can save a copy next to its report.
    pub text: String,
    /// `seed` (required): seeds every random choice of the run (each agent derives its own).
    pub seed: u64,
    /// `duration` (required, > 0): simulated seconds before the run is cut off.
    pub duration: f64,
    /// `on_goal` (`"park"` by default): what a car does on reaching its goal.
    pub on_goal: OnGoal,
    /// `[timing]`: the three rates.
    pub timing: Timing,
    /// `[world]`: bounds and sensing.
    pub world: World,
    /// `[vehicle]`: the default car, `VehicleParams::default()` overridden by the table's keys.
    pub vehicle: VehicleParams,
    /// `[[obstacle]]`, in file order; `obstacles[i].id == i`.
    pub obstacles: Vec<Obstacle>,
    /// `[[agent]]`, in file order (at least one, at most [`MAX_AGENTS`]).
    pub agents: Vec<AgentSpec>,
    /// `[control]`: guidance and speed-control settings shared by every agent.
    pub control: ControlSettings,
    /// `[planner]`: CL-RRT settings shared by every agent.
    pub planner: PlannerSettings,
    /// `[coordination]`: priorities, safety steps and staleness, shared by every agent.
    pub coordination: CoordinationSettings,
    /// `[formation]` (optional): a leader and followers holding a shape (SPEC 7).
    pub formation: Option<crate::formation::Formation>,
}

impl Scenario {
    /// The same scenario with another seed: the text of its `seed` value is replaced (so the
    /// copy a run saves, and every process reading it, has the new seed), however the key is
    /// written (`seed = 1`, `"seed" = 1`, `seed=0x1`), and the text re-loaded.
    pub fn with_seed(&self, seed: u64) -> Result<Scenario, crate::ScenarioError> {
        let src = crate::error::Source {
            origin: &self.origin,
            text: &self.text,
        };
        let raw: crate::raw::ScenarioFile =
            toml::from_str(&self.text).map_err(|e| crate::error::from_toml(src, &e))?;
        let span = raw.seed.span();
        let mut text = self.text.clone();
        text.replace_range(span, &seed.to_string());
        crate::load_str(&text, &self.origin)
    }

    /// The agent with this id.
    pub fn agent(&self, id: u32) -> Option<&AgentSpec> {
        self.agents.iter().find(|a| a.id == id)
    }

    /// Seconds between two controller ticks, `1 / control_hz`.
    pub fn control_period(&self) -> f64 {
        1.0 / self.timing.control_hz
    }

    /// Seconds between two planning cycles, `1 / plan_hz`.
    pub fn plan_period(&self) -> f64 {
        1.0 / self.timing.plan_hz
    }

    /// Physics steps per controller tick, `(1 / control_hz) / physics_dt`, which validation
    /// guarantees is a whole number (at least 1).
    pub fn physics_steps_per_control(&self) -> u32 {
        let steps = (self.control_period() / self.timing.physics_dt).round();
        if steps >= 1.0 && steps <= f64::from(u32::MAX) {
            steps as u32
        } else {
            1
        }
    }
}

/// `on_goal`: what a car does on arriving (SPEC 6, section 8.1 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnGoal {
    /// `"park"`: it stays where it stopped and remains an obstacle to the others.
    #[default]
    Park,
    /// `"leave"`: it is removed from the environment on arrival.
    Leave,
}

/// `[timing]` (optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Timing {
    /// `plan_hz` (10.0, > 0, at most `control_hz`): planning cycles per second.
    pub plan_hz: f64,
    /// `control_hz` (25.0, > 0): controller ticks per second; also the rate of robot states.
    pub control_hz: f64,
    /// `physics_dt` (0.01, > 0): the world's integration step; at most `1 / control_hz` and
    /// dividing it into a whole number of steps (to 1e-9 relative).
    pub physics_dt: f64,
    /// `prediction_dt` (default: `physics_dt`; > 0, at most the control period and dividing
    /// it into whole steps): the step at which agents integrate their prediction model (SPEC
    /// 1: the same equations at the agent's own step). At the default, prediction and world
    /// agree bit for bit. A coarser step plans faster (at 0.04 s the car model stays within 5 mm
    /// of the world's 0.01 s over 5 s of weaving, at a quarter of its cost per planned tick); the
    /// planner then keeps at least 3 cm from obstacles, and an agent whose car drifts 2 cm off
    /// its prediction roots its next plan at the measured state. A dead time is rounded to
    /// whole prediction steps.
    pub prediction_dt: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            plan_hz: 10.0,
            control_hz: 25.0,
            physics_dt: 0.01,
            prediction_dt: 0.01,
        }
    }
}

/// `[world]` (required).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct World {
    /// `bounds = [xmin, ymin, xmax, ymax]` (required, exactly 4 numbers, min < max): the area
    /// every start footprint, goal centre and route point must lie in.
    pub bounds: Bounds,
    /// `sensing_range` (optional, > 0): how far a robot sees obstacles. Omitted: every obstacle
    /// is known from the start.
    pub sensing_range: Option<f64>,
}

/// An axis-aligned rectangle, `xmin < xmax`, `ymin < ymax`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bounds {
    /// Smallest x.
    pub xmin: f64,
    /// Smallest y.
    pub ymin: f64,
    /// Largest x.
    pub xmax: f64,
    /// Largest y.
    pub ymax: f64,
}

impl Bounds {
    /// Whether the point lies inside or on the edge.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.xmin && x <= self.xmax && y >= self.ymin && y <= self.ymax
    }

    /// `xmax - xmin`.
    pub fn width(&self) -> f64 {
        self.xmax - self.xmin
    }

    /// `ymax - ymin`.
    pub fn height(&self) -> f64 {
        self.ymax - self.ymin
    }
}

/// One `[[obstacle]]`. Obstacles move in straight lines at constant velocity (SPEC 5); a static
/// one has zero velocity.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Obstacle {
    /// Its index in file order, from 0 (not a key of the file).
    pub id: u32,
    /// `shape` and its keys (serialized flat, as in the file).
    #[serde(flatten)]
    pub shape: ObstacleShape,
    /// `velocity = [vx, vy]` ([0, 0], finite): m/s, applied to the whole shape.
    pub velocity: [f64; 2],
}

impl Obstacle {
    /// The same obstacle moved by `d` (its shape translated; id and velocity kept).
    pub fn translated(&self, d: [f64; 2]) -> Obstacle {
        let mv = |p: [f64; 2]| [p[0] + d[0], p[1] + d[1]];
        let shape = match &self.shape {
            ObstacleShape::Circle { center, radius } => ObstacleShape::Circle {
                center: mv(*center),
                radius: *radius,
            },
            ObstacleShape::Rect {
                center,
                size,
                angle,
            } => ObstacleShape::Rect {
                center: mv(*center),
                size: *size,
                angle: *angle,
            },
            ObstacleShape::Polygon { points } => ObstacleShape::Polygon {
                points: points.iter().map(|p| mv(*p)).collect(),
            },
        };
        Obstacle {
            id: self.id,
            shape,
            velocity: self.velocity,
        }
    }

    /// Whether it moves.
    pub fn is_moving(&self) -> bool {
        self.velocity != [0.0, 0.0]
    }

    /// The shape's centre at time `t` (seconds from the start of the run): for a circle and a
    /// rectangle their `center`, for a polygon its area centroid, moved by `velocity * t`.
    pub fn center_at(&self, t: f64) -> [f64; 2] {
        let c = self.shape.center();
        [c[0] + self.velocity[0] * t, c[1] + self.velocity[1] * t]
    }

    /// Radius of the smallest disc about [`Obstacle::center_at`] that covers the shape.
    pub fn bounding_radius(&self) -> f64 {
        match &self.shape {
            ObstacleShape::Circle { radius, .. } => *radius,
            ObstacleShape::Rect { size, .. } => 0.5 * size[0].hypot(size[1]),
            ObstacleShape::Polygon { points } => {
                let c = self.shape.center();
                points
                    .iter()
                    .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
                    .fold(0.0, f64::max)
            }
        }
    }
}

/// The `shape` of an obstacle and the keys that go with it.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum ObstacleShape {
    /// `shape = "circle"`, with `center = [x, y]` and `radius` (> 0).
    Circle {
        /// Centre.
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// `shape = "rect"`, with `center = [x, y]`, `size = [length, width]` (both > 0) and
    /// `angle` (0.0): the rotation of the `length` side from +x, counter-clockwise.
    Rect {
        /// Centre.
        center: [f64; 2],
        /// Side lengths, along the rectangle's own x and y.
        size: [f64; 2],
        /// Rotation, radians, counter-clockwise.
        angle: f64,
    },
    /// `shape = "polygon"`, with `points = [[x, y], ...]`: 3 to [`MAX_POLYGON_POINTS`] distinct
    /// points in either winding, forming a simple polygon (no edge crosses or touches another, non-zero area);
    /// concave polygons are allowed.
    Polygon {
        /// Corners, as written in the file.
        points: Vec<[f64; 2]>,
    },
}

impl ObstacleShape {
    /// The shape's centre at t = 0: `center`, or a polygon's area centroid.
    pub fn center(&self) -> [f64; 2] {
        match self {
            ObstacleShape::Circle { center, .. } | ObstacleShape::Rect { center, .. } => *center,
            ObstacleShape::Polygon { points } => crate::geometry::polygon::centroid(points),
        }
    }
}

/// `start = { x, y, theta, speed }` of an agent: the rear-axle centre, the heading and the speed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StartState {
    /// `x` (required).
    pub x: f64,
    /// `y` (required).
    pub y: f64,
    /// `theta` (required): heading from +x, counter-clockwise, normalised into (-pi, pi].
    pub theta: f64,
    /// `speed` (0.0, >= 0, at most the agent's `max_speed`).
    pub speed: f64,
}

/// `goal = { x, y, radius }` of an agent: the goal region, a disc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Goal {
    /// `x` (required, inside the bounds).
    pub x: f64,
    /// `y` (required, inside the bounds).
    pub y: f64,
    /// `radius` (1.5, > 0): the car has arrived when its rear-axle centre is this close.
    pub radius: f64,
}

impl Goal {
    /// Whether `(x, y)` (a rear-axle centre) is in the goal region, its edge included: the one
    /// test of arrival that the planner, the agent and the monitor share.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.x, y - self.y);
        dx * dx + dy * dy <= self.radius * self.radius
    }

    /// How far `(x, y)` is from the goal region, m (0 inside it).
    pub fn distance_outside(&self, x: f64, y: f64) -> f64 {
        ((x - self.x).hypot(y - self.y) - self.radius).max(0.0)
    }
}

/// `controller`: the speed controller of SPEC 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// `"pi"` (default): proportional-integral with anti-windup.
    #[default]
    Pi,
    /// `"fuzzy"`: the fuzzy controller with the rule table of `[control] fuzzy_rules`.
    Fuzzy,
}

impl ControllerKind {
    /// The name scenario files use.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pi => "pi",
            Self::Fuzzy => "fuzzy",
        }
    }
}

impl GuidanceKind {
    /// The name scenario files use.
    pub fn name(self) -> &'static str {
        match self {
            Self::PurePursuit => "pure_pursuit",
            Self::Los => "los",
        }
    }
}

/// `guidance`: the steering law of SPEC 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GuidanceKind {
    /// `"pure_pursuit"` (default): pure pursuit with a forward anchor.
    #[default]
    PurePursuit,
    /// `"los"`: line of sight.
    Los,
}

/// One `[[agent]]`: a robot, its task and its car.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AgentSpec {
    /// `id` (required, 1..=64, unique).
    pub id: u32,
    /// `priority` (the id; unique): lower is higher priority.
    pub priority: u32,
    /// `start` (required): its footprint must lie inside the bounds and clear of every obstacle
    /// (moving ones at their t = 0 position) and of every other agent's start footprint.
    pub start: StartState,
    /// `goal` (required).
    pub goal: Goal,
    /// `controller` (`"pi"`).
    pub controller: ControllerKind,
    /// `guidance` (`"pure_pursuit"`).
    pub guidance: GuidanceKind,
    /// `route = [[x, y], ...]` (optional, at least 1 point, all inside the bounds, no point
    /// equal to the one before it): a path to track instead of planning one.
    pub route: Option<Vec<[f64; 2]>>,
    /// `[agent.vehicle]`: the scenario's `[vehicle]` overridden key by key.
    pub vehicle: VehicleParams,
}

/// The symmetric fuzzy rule table of SPEC 3: `out = clamp(index(e) + index(de), -2, 2)`.
pub const DEFAULT_FUZZY_RULES: [[i8; 5]; 5] = [
    [-2, -2, -2, -1, 0],
    [-2, -2, -1, 0, 1],
    [-2, -1, 0, 1, 2],
    [-1, 0, 1, 2, 2],
    [0, 1, 2, 2, 2],
];

/// `[control]` (optional): guidance and speed control (SPEC 2, 3, 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlSettings {
    /// `kp` (0.2, > 0): PI proportional gain.
    pub kp: f64,
    /// `ki` (0.04, >= 0): PI integral gain.
    pub ki: f64,
    /// `anchor` (1.0, >= 0): the pure-pursuit forward anchor `l_fw`, metres ahead of the rear
    /// axle.
    pub anchor: f64,
    /// `los_factor` (2.0, >= 1): LOS circle radius in car lengths, `n`.
    pub los_factor: f64,
    /// `los_switch_radius` (2.0, > 0): LOS waypoint switching radius `R_k`; `n * length >= R_k`
    /// (SPEC eq. 4) must hold for the scenario's car and for every agent using LOS.
    pub los_switch_radius: f64,
    /// `min_coast_time` (0.5, >= 0): `t_min` of the accelerate-coast-brake profile (SPEC 4).
    pub min_coast_time: f64,
    /// `fuzzy_rules` ([`DEFAULT_FUZZY_RULES`]): a 5 x 5 table of integers in -2..=2; row = the
    /// set of the speed error (NL, NS, Z, PS, PL), column = the set of its change, entry = the
    /// output set (-2 = NL ... 2 = PL).
    pub fuzzy_rules: [[i8; 5]; 5],
}

impl Default for ControlSettings {
    fn default() -> Self {
        Self {
            kp: 0.2,
            ki: 0.04,
            anchor: 1.0,
            los_factor: 2.0,
            los_switch_radius: 2.0,
            min_coast_time: 0.5,
            fuzzy_rules: DEFAULT_FUZZY_RULES,
        }
    }
}

/// `[planner]` (optional): CL-RRT (SPEC 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlannerSettings {
    /// `extensions` (200, integer >= 1): tree extensions per cycle in lockstep mode.
    pub extensions: u32,
    /// `budget_ms` (70.0, > 0, below `1000 / plan_hz`): wall-clock budget per cycle in real-time
    /// mode, milliseconds.
    pub budget_ms: f64,
    /// `goal_bias` (0.1, in [0, 1]): share of samples drawn in the goal region.
    pub goal_bias: f64,
    /// `uniform_share` (0.05, in [0, 1], `goal_bias + uniform_share <= 1`): share of samples
    /// drawn uniformly over the bounds.
    pub uniform_share: f64,
    /// `frontier_share` (0.5, in [0, 1]): while no path to the goal is known and no other
    /// agent's trajectory constrains the agent, the share of the Gaussian samples drawn about
    /// the tree's node nearest the goal instead of the car's pose (0 is eq. 35 as written). A
    /// car that drives on carries the Gaussian forward; one that is still searching from where
    /// it stands needs the tree's frontier to do it.
    pub frontier_share: f64,
    /// `sigma_r` (8.0, > 0): radial spread of the Gaussian sampler (eq. 35), metres.
    pub sigma_r: f64,
    /// `r0` (2.0, >= 0): radial offset of the Gaussian sampler, metres.
    pub r0: f64,
    /// `sigma_theta` (0.6, > 0): angular spread of the Gaussian sampler, radians.
    pub sigma_theta: f64,
    /// `horizon` (12.0, > 0): most seconds of look-ahead one branch may simulate.
    pub horizon: f64,
    /// `clearance` (0.1, >= 0): metres every plan keeps from obstacles and walls, in either
    /// clock. The prediction is exact in lockstep and needs none there; a real robot's
    /// perception and tracking are off by centimetres, and the monitor reports every approach
    /// inside it.
    pub clearance: f64,
}

/// The default `planner.clearance`, m: above the largest tracking error measured in real time
/// through a robot driver that integrates its own cars (47 mm over ten runs of `four_agents`
/// through the Python driver), with room for a few centimetres of perception error.
pub const DEFAULT_CLEARANCE: f64 = 0.1;

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            extensions: 200,
            budget_ms: 70.0,
            goal_bias: 0.1,
            uniform_share: 0.05,
            frontier_share: 0.5,
            sigma_r: 8.0,
            r0: 2.0,
            sigma_theta: 0.6,
            horizon: 12.0,
            clearance: DEFAULT_CLEARANCE,
        }
    }
}

/// `[coordination]` (optional): many agents (SPEC 6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CoordinationSettings {
    /// `outer_steps` (50, integer >= 1): the outer safety horizon, in 0.04 s control steps.
    pub outer_steps: u32,
    /// `inner_steps` (20, integer >= 1, below `outer_steps`): the inner horizon, same unit.
    pub inner_steps: u32,
    /// `safety_distance` (2.0, > 0): footprints closer than this at the same time conflict.
    pub safety_distance: f64,
    /// `stale_timeout` (0.5, or five planning periods if longer; at least two planning
    /// periods): seconds after which another agent's trajectory is stale.
    pub stale_timeout: f64,
}

impl Default for CoordinationSettings {
    fn default() -> Self {
        Self {
            outer_steps: 50,
            inner_steps: 20,
            safety_distance: 2.0,
            stale_timeout: 0.5,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_fuzzy_rules_follow_the_saturated_sum_of_indices() {
        for (i, row) in DEFAULT_FUZZY_RULES.iter().enumerate() {
            for (j, &out) in row.iter().enumerate() {
                let expected = ((i as i32 - 2) + (j as i32 - 2)).clamp(-2, 2);
                assert_eq!(i32::from(out), expected, "entry [{i}][{j}]");
            }
        }
    }

    #[test]
    fn bounds_contain_their_edges() {
        let b = Bounds {
            xmin: 0.0,
            ymin: 0.0,
            xmax: 2.0,
            ymax: 1.0,
        };
        assert!(b.contains(0.0, 1.0));
        assert!(b.contains(1.0, 0.5));
        assert!(!b.contains(2.0 + 1e-9, 0.5));
        assert_eq!((b.width(), b.height()), (2.0, 1.0));
    }
}
