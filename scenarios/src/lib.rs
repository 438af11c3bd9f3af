//! Scenario files: the TOML contract users and outside tools write against, its loading and
//! validation with located errors, the collision geometry every crate shares, and the built-in
//! scenarios.
//!
//! # Loading
//!
//! Two stages, as ripgrep does with its flags: the text is parsed into a raw file whose tables
//! deny unknown keys and whose values keep their byte spans, then validated into a
//! [`Scenario`] with every default filled in. Any failure is a [`ScenarioError`] displayed as
//! `<origin>:<line>:<column>: <field>: <message>`:
//!
//! ```
//! let text = r#"
//! name = "x"
//! seed = 1
//! duration = -5.0
//! [world]
//! bounds = [0.0, 0.0, 10.0, 10.0]
//! [[agent]]
//! id = 1
//! start = { x = 1.0, y = 5.0, theta = 0.0 }
//! goal = { x = 9.0, y = 5.0 }
//! "#;
//! let err = scenarios::load_str(text, "example.toml").unwrap_err();
//! assert_eq!(err.to_string(), "example.toml:4:12: duration: must be positive, got -5");
//! ```
//!
//! Field paths name keys from the top of the file: `timing.plan_hz`, `world.bounds[2]`,
//! `obstacle[3].radius`, `agent[id=2].vehicle.max_speed`. Array indexes count from 0 in file
//! order (an obstacle's index is also its id); an agent is named by its id, `agent[id=N]`, once
//! the id is known (when it is not, by its index, `agent[0]`).
//!
//! [`load`] reads a file, [`load_str`] takes text, and [`load_named`] takes either a path or the
//! name of a built-in scenario ([`builtin_names`]), so users need no file to start.
//!
//! # The format
//!
//! ```toml
//! name = "contract-example"   # required: a label for reports
//! seed = 7                    # required: seeds every random choice
//! duration = 120.0            # required, > 0: simulated seconds before the run is cut off
//! on_goal = "park"            # "park" (default: stays, an obstacle to others) or "leave"
//!
//! [timing]                    # optional; the defaults
//! plan_hz = 10.0              # planning cycles per second, <= control_hz
//! control_hz = 25.0           # controller ticks per second
//! physics_dt = 0.01           # world step, <= 1 / control_hz and dividing it
//! prediction_dt = 0.01        # agents' prediction step; default physics_dt, dividing 1 / control_hz
//!
//! [world]                     # required
//! bounds = [-10.0, -20.0, 90.0, 30.0]   # xmin, ymin, xmax, ymax (min < max)
//! sensing_range = 25.0        # optional, > 0; omitted: every obstacle is known from the start
//!
//! [vehicle]                   # optional: the default car (vehicle::VehicleParams::default())
//! wheelbase = 2.0             # any key of VehicleParams: wheelbase, length, width,
//! length = 3.0                # rear_overhang, max_steer, steer_tau, steer_rate, max_speed,
//! width = 1.6                 # max_accel, max_decel, speed_tau, kn = [c2, c1, c0], dead_time.
//! max_speed = 4.0             # Changing length or wheelbase without rear_overhang sets it to
//!                             # (length - wheelbase) / 2 (an error if that is negative).
//!
//! [control]                   # optional; the defaults (see ControlSettings)
//! kp = 0.2                    # PI gains: kp > 0, ki >= 0
//! ki = 0.04
//! anchor = 1.0                # pure-pursuit forward anchor l_fw, >= 0
//! los_factor = 2.0            # LOS circle radius in car lengths, >= 1
//! los_switch_radius = 2.0     # LOS switching radius R_k; los_factor * length >= R_k
//! min_coast_time = 0.5        # t_min of the speed profile, >= 0
//! # fuzzy_rules = [[...5 integers in -2..=2...], ...5 rows]   # see DEFAULT_FUZZY_RULES
//!
//! [planner]                   # optional; the defaults (see PlannerSettings)
//! extensions = 200            # per cycle in lockstep, >= 1
//! budget_ms = 70.0            # wall clock per cycle in real time, < 1000 / plan_hz
//! goal_bias = 0.1             # in [0, 1]
//! uniform_share = 0.05        # in [0, 1], goal_bias + uniform_share <= 1
//! frontier_share = 0.5        # in [0, 1]: Gaussian samples about the tree's frontier
//! sigma_r = 8.0               # Gaussian sampler (eq. 35): sigma_r > 0, r0 >= 0,
//! r0 = 2.0                    # sigma_theta > 0
//! sigma_theta = 0.6
//! horizon = 12.0              # most seconds one branch may simulate, > 0
//! clearance = 0.1             # m kept from obstacles and walls, >= 0
//!
//! [coordination]              # optional; the defaults (see CoordinationSettings)
//! outer_steps = 50            # outer safety horizon in 0.04 s steps, >= 1
//! inner_steps = 20            # inner horizon, >= 1 and < outer_steps
//! safety_distance = 2.0       # > 0
//! stale_timeout = 0.5         # >= 2 / plan_hz; default 0.5 or 5 / plan_hz if longer
//!
//! [[obstacle]]                # any number; id = index in file order, from 0
//! shape = "circle"            # "circle": center, radius > 0
//! center = [25.0, 3.0]
//! radius = 2.5
//!
//! [[obstacle]]
//! shape = "rect"              # "rect": center, size = [length, width] > 0, angle (0.0)
//! center = [45.0, -6.0]
//! size = [4.0, 10.0]
//! angle = 0.3
//!
//! [[obstacle]]
//! shape = "polygon"           # "polygon": >= 3 distinct points, simple, either winding
//! points = [[60.0, 18.0], [66.0, 18.0], [63.0, 24.0]]
//! velocity = [0.0, 1.0]       # any shape, optional ([0, 0]): straight line, constant speed
//!
//! [[agent]]                   # at least one
//! id = 2                      # required, 1..=64, unique
//! priority = 3                # optional (the id), unique; lower is higher
//! start = { x = 0.0, y = 10.0, theta = 0.0 }   # rear axle; speed (0) <= max_speed
//! goal = { x = 80.0, y = 10.0 }                # inside the bounds; radius (1.5) > 0
//! controller = "pi"           # "pi" (default) or "fuzzy"
//! guidance = "pure_pursuit"   # "pure_pursuit" (default) or "los"
//! route = [[20.0, 12.0], [80.0, 10.0]]   # optional: track it instead of planning
//!
//! [agent.vehicle]             # optional: overrides [vehicle] for this agent, key by key
//! max_speed = 3.0
//! ```
//!
//! Every number must be finite (TOML allows `nan` and `inf`; they are rejected). Each agent's
//! start footprint must lie inside the bounds and clear of every obstacle (moving ones at
//! t = 0) and of the other agents' start footprints; goal centres and route points must lie
//! inside the bounds.
#![warn(missing_docs)]

mod builtin;
mod error;
pub mod formation;
pub mod generate;
pub mod geometry;
mod model;
mod raw;
mod validate;

use std::path::Path;

pub use builtin::{builtin_names, builtin_summary, builtin_text};
pub use error::ScenarioError;
pub use model::{
    AgentSpec, Bounds, ControlSettings, ControllerKind, CoordinationSettings, Goal, GuidanceKind,
    Obstacle, ObstacleShape, OnGoal, PlannerSettings, Scenario, StartState, Timing, World,
    DEFAULT_CLEARANCE, DEFAULT_FUZZY_RULES, MAX_AGENTS, MAX_OBSTACLES, MAX_POLYGON_POINTS,
};
pub use vehicle::VehicleParams;

use error::Source;

/// Reads and validates a scenario file; errors name the path as their origin.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        origin: origin.clone(),
        line: 1,
        column: 1,
        field: error::FILE_FIELD.to_string(),
        message: format!("cannot read the scenario file: {e}"),
    })?;
    load_str(&text, &origin)
}

/// Parses and validates scenario text; `origin` is what errors name as its source.
pub fn load_str(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
    let src = Source { origin, text };
    let raw: raw::ScenarioFile = toml::from_str(text).map_err(|e| error::from_toml(src, &e))?;
    validate::validate(src, raw)
}

/// A path to an existing file, or the name of a built-in scenario (`four_routes`; a trailing
/// `.toml` is allowed), so users need no path. A file wins over a built-in of the same name.
/// Built-ins report `builtin:<name>` as their origin.
pub fn load_named(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    let path = Path::new(name_or_path);
    if path.is_file() {
        return load(path);
    }
    let name = name_or_path.strip_suffix(".toml").unwrap_or(name_or_path);
    if let Some(text) = builtin_text(name) {
        return load_str(text, &format!("builtin:{name}"));
    }
    let what = if path.is_dir() {
        "is a directory, not a file,"
    } else if path.exists() {
        "is not a regular file"
    } else {
        "no such file,"
    };
    let hint = nearest_builtin(name)
        .map(|b| format!(" (did you mean `{b}`?)"))
        .unwrap_or_default();
    Err(ScenarioError {
        origin: name_or_path.to_string(),
        line: 1,
        column: 1,
        field: error::FILE_FIELD.to_string(),
        message: format!(
            "{what} and not the name of a built-in scenario{hint}; built-ins: {}",
            builtin_names().join(", ")
        ),
    })
}

/// The built-in name a misspelt `name` most likely meant, if one is close (by the Jaro-Winkler
/// similarity and threshold clap uses for its own suggestions); never for a path.
fn nearest_builtin(name: &str) -> Option<&'static str> {
    if name.contains(['/', '\\']) {
        return None;
    }
    builtin_names()
        .into_iter()
        .map(|b| (strsim::jaro_winkler(name, b), b))
        .filter(|(score, _)| *score > 0.7)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, b)| b)
}

#[cfg(test)]
mod tests;
