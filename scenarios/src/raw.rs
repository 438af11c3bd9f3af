//! Stage one: the scenario file as parsed, before any check beyond TOML types.
//!
//! Every table denies unknown keys, and every value that validation looks at is a
//! [`toml::Spanned`], so a failed check can point at the exact text. Required keys are plain
//! fields (serde reports them missing, at the table that lacks them); optional ones are
//! `Option`s, filled with defaults in [`crate::validate`]. The meaning and default of each key
//! is documented on the validated types in [`crate::model`].

use serde::Deserialize;
use toml::Spanned;

use crate::model::{ControllerKind, GuidanceKind, OnGoal};

/// A number with its span.
pub(crate) type Num = Spanned<f64>;
/// A point `[x, y]` with its span. A `Vec`, not `[f64; 2]`: serde's array impl silently drops
/// extra elements, and an error raised inside an array element would lose the element's span;
/// the length is checked in validation instead.
pub(crate) type Point = Spanned<Vec<f64>>;
/// A table of integers, rows and entries each with their span.
pub(crate) type IntTable = Spanned<Vec<Spanned<Vec<Spanned<i64>>>>>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ScenarioFile {
    pub name: Spanned<String>,
    pub seed: Spanned<u64>,
    pub duration: Num,
    pub on_goal: Option<Spanned<OnGoal>>,
    pub timing: Option<Spanned<RawTiming>>,
    pub world: Spanned<RawWorld>,
    pub vehicle: Option<Spanned<RawVehicle>>,
    pub control: Option<Spanned<RawControl>>,
    pub planner: Option<Spanned<RawPlanner>>,
    pub coordination: Option<Spanned<RawCoordination>>,
    pub formation: Option<Spanned<RawFormation>>,
    #[serde(default)]
    pub obstacle: Vec<Spanned<RawObstacle>>,
    #[serde(default)]
    pub agent: Vec<Spanned<RawAgent>>,
}

/// `[timing]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawTiming {
    pub plan_hz: Option<Num>,
    pub control_hz: Option<Num>,
    pub physics_dt: Option<Num>,
    pub prediction_dt: Option<Num>,
}

/// `[world]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawWorld {
    pub bounds: Spanned<Vec<Num>>,
    pub sensing_range: Option<Num>,
}

/// `[vehicle]` and `[agent.vehicle]`: every key of `VehicleParams`, all optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawVehicle {
    pub wheelbase: Option<Num>,
    pub length: Option<Num>,
    pub width: Option<Num>,
    pub rear_overhang: Option<Num>,
    pub max_steer: Option<Num>,
    pub steer_tau: Option<Num>,
    pub steer_rate: Option<Num>,
    pub max_speed: Option<Num>,
    pub max_accel: Option<Num>,
    pub max_decel: Option<Num>,
    pub speed_tau: Option<Num>,
    pub kn: Option<Spanned<Vec<f64>>>,
    pub dead_time: Option<Num>,
}

/// `[control]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawControl {
    pub kp: Option<Num>,
    pub ki: Option<Num>,
    pub anchor: Option<Num>,
    pub los_factor: Option<Num>,
    pub los_switch_radius: Option<Num>,
    pub min_coast_time: Option<Num>,
    pub fuzzy_rules: Option<IntTable>,
}

/// `[planner]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawPlanner {
    pub extensions: Option<Spanned<u32>>,
    pub budget_ms: Option<Num>,
    pub goal_bias: Option<Num>,
    pub uniform_share: Option<Num>,
    pub frontier_share: Option<Num>,
    pub sigma_r: Option<Num>,
    pub r0: Option<Num>,
    pub sigma_theta: Option<Num>,
    pub horizon: Option<Num>,
    pub clearance: Option<Num>,
}

/// `[coordination]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawCoordination {
    pub outer_steps: Option<Spanned<u32>>,
    pub inner_steps: Option<Spanned<u32>>,
    pub safety_distance: Option<Num>,
    pub stale_timeout: Option<Num>,
}

/// `[formation]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFormation {
    pub leader: Spanned<u32>,
    pub followers: Spanned<Vec<Spanned<u32>>>,
    pub shape: Spanned<FormationShapeName>,
    pub leg: Option<Num>,
    pub apex_angle: Option<Num>,
    pub spacing: Option<Num>,
    pub slots: Option<Spanned<Vec<Point>>>,
}

/// The names a formation's `shape` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum FormationShapeName {
    Triangle,
    Line,
    Slots,
}

/// The names `shape` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum ShapeName {
    Circle,
    Rect,
    Polygon,
}

/// One `[[obstacle]]`: a flat table whose `shape` says which of the other keys it needs
/// (checked in validation, so every mistake stays located).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawObstacle {
    pub shape: Spanned<ShapeName>,
    pub center: Option<Point>,
    pub radius: Option<Num>,
    pub size: Option<Point>,
    pub angle: Option<Num>,
    pub points: Option<Spanned<Vec<Point>>>,
    pub velocity: Option<Point>,
}

/// One `[[agent]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawAgent {
    pub id: Spanned<u32>,
    pub priority: Option<Spanned<u32>>,
    pub start: Spanned<RawStart>,
    pub goal: Spanned<RawGoal>,
    pub controller: Option<Spanned<ControllerKind>>,
    pub guidance: Option<Spanned<GuidanceKind>>,
    pub route: Option<Spanned<Vec<Point>>>,
    pub vehicle: Option<Spanned<RawVehicle>>,
}

/// `start = { x, y, theta, speed }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawStart {
    pub x: Num,
    pub y: Num,
    pub theta: Num,
    pub speed: Option<Num>,
}

/// `goal = { x, y, radius }`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawGoal {
    pub x: Num,
    pub y: Num,
    pub radius: Option<Num>,
}
