//! Stage two: from the parsed file to a validated [`Scenario`], filling defaults and checking
//! every rule, each failure located at the text it is about.
//!
//! The rules are documented on the fields of the types in [`crate::model`]. Checks run in a
//! fixed order (top-level keys, `[timing]`, `[world]`, `[vehicle]`, `[control]`, `[planner]`,
//! `[coordination]`, obstacles, then agents in file order) and the first failure is reported.
//! Where a rule relates two values (`plan_hz <= control_hz`), the error points at the one the
//! user wrote (preferring the one the rule is named after) and the message names both.
//!
//! This file holds the order and the checks of whole values; each group of tables has its file
//! under `validate/`: `settings.rs` (`[timing]` to `[coordination]`), `obstacles.rs`,
//! `agents.rs`, `formation.rs`.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::ops::Range;

use toml::Spanned;
use vehicle::VehicleParams;

use crate::error::{ScenarioError, Source};
use crate::formation::{Formation, FormationShape};
use crate::geometry::polygon::{self, PolygonProblem};
use crate::geometry::{Footprint, ObstacleGeometry, PlacedFootprint};
use crate::model::*;
use crate::raw::*;

mod agents;
mod formation;
mod obstacles;
mod settings;

use agents::{goal_has_clear_pose, GOAL_PROBE_HEADINGS, GOAL_PROBE_SPACING};

type Result<T> = std::result::Result<T, ScenarioError>;

/// Relative tolerance of "`physics_dt` divides the control period".
const DIVIDES_TOLERANCE: f64 = 1e-9;

/// Validates a parsed file. `src` gives the origin and the text (kept in the scenario).
pub(crate) fn validate(src: Source<'_>, raw: ScenarioFile) -> Result<Scenario> {
    let v = Validator { src };
    v.scenario(raw)
}

struct Validator<'a> {
    src: Source<'a>,
}

/// The span of an optional value.
fn span_of<T>(v: &Option<Spanned<T>>) -> Option<Range<usize>> {
    v.as_ref().map(Spanned::span)
}

/// The first span that is present, or the start of the file.
fn first_of(spans: &[Option<Range<usize>>]) -> Range<usize> {
    spans.iter().flatten().next().cloned().unwrap_or(0..0)
}

fn join(prefix: &str, key: &str) -> String {
    format!("{prefix}.{key}")
}

/// Normalises an angle into (-pi, pi].
fn normalize_angle(a: f64) -> f64 {
    let r = a.rem_euclid(2.0 * PI);
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

impl Validator<'_> {
    fn err(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        msg: impl Into<String>,
    ) -> ScenarioError {
        self.src.error(span, field, msg)
    }

    fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = *v.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(v.span(), field, format!("must be a finite number, got {x}")))
        }
    }

    fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(v.span(), field, format!("must be positive, got {x}")))
        }
    }

    fn at_least(&self, v: &Spanned<f64>, min: f64, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if x >= min {
            Ok(x)
        } else {
            Err(self.err(v.span(), field, format!("must be at least {min}, got {x}")))
        }
    }

    fn fraction(&self, v: &Spanned<f64>, field: &str) -> Result<f64> {
        let x = self.finite(v, field)?;
        if (0.0..=1.0).contains(&x) {
            Ok(x)
        } else {
            Err(self.err(v.span(), field, format!("must be in [0, 1], got {x}")))
        }
    }

    /// `N` finite numbers; `what` names them in messages (`[x, y]`).
    fn numbers<const N: usize>(
        &self,
        v: &Spanned<Vec<f64>>,
        field: &str,
        what: &str,
    ) -> Result<[f64; N]> {
        let values = v.get_ref();
        let Ok(a) = <[f64; N]>::try_from(values.as_slice()) else {
            return Err(self.err(
                v.span(),
                field,
                format!("must be {N} numbers {what}, got {}", values.len()),
            ));
        };
        if a.iter().all(|c| c.is_finite()) {
            Ok(a)
        } else {
            let shown: Vec<String> = a.iter().map(f64::to_string).collect();
            Err(self.err(
                v.span(),
                field,
                format!(
                    "must be {N} finite numbers {what}, got [{}]",
                    shown.join(", ")
                ),
            ))
        }
    }

    fn point(&self, v: &Point, field: &str) -> Result<[f64; 2]> {
        self.numbers::<2>(v, field, "[x, y]")
    }

    /// An optional number: its default when absent, else checked by `check`.
    fn opt(
        &self,
        v: &Option<Spanned<f64>>,
        default: f64,
        field: &str,
        check: impl Fn(&Self, &Spanned<f64>, &str) -> Result<f64>,
    ) -> Result<f64> {
        match v {
            Some(v) => check(self, v, field),
            None => Ok(default),
        }
    }

    fn scenario(&self, raw: ScenarioFile) -> Result<Scenario> {
        let name = raw.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(self.err(raw.name.span(), "name", "must not be empty"));
        }
        let seed = *raw.seed.get_ref();
        let duration = self.positive(&raw.duration, "duration")?;
        let on_goal = raw
            .on_goal
            .as_ref()
            .map(|s| *s.get_ref())
            .unwrap_or_default();

        let timing = self.timing(raw.timing.as_ref())?;
        // A run shorter than one planning period plans nothing and ends at once, a failure
        // that only says the goal was missed.
        let plan_period = 1.0 / timing.plan_hz;
        if duration < plan_period {
            return Err(self.err(
                raw.duration.span(),
                "duration",
                format!(
                    "must be at least one planning period (1 / timing.plan_hz = {plan_period} s), \
                     got {duration}"
                ),
            ));
        }
        let world = self.world(&raw.world)?;
        let vehicle_span = first_of(&[span_of(&raw.vehicle)]);
        let vehicle = match &raw.vehicle {
            Some(v) => self.merge_vehicle(
                VehicleParams::default(),
                v.get_ref(),
                vehicle_span,
                "vehicle",
            )?,
            None => VehicleParams::default(),
        };
        let control = self.control(raw.control.as_ref(), &vehicle, raw.vehicle.as_ref())?;
        let planner = self.planner(raw.planner.as_ref(), &timing, raw.timing.as_ref())?;
        let coordination = self.coordination(raw.coordination.as_ref(), &timing)?;

        if let Some(extra) = raw.obstacle.get(MAX_OBSTACLES) {
            return Err(self.err(
                extra.span(),
                format!("obstacle[{MAX_OBSTACLES}]"),
                format!(
                    "a scenario holds at most {MAX_OBSTACLES} obstacles (what one perception \
                     message carries), got {}",
                    raw.obstacle.len()
                ),
            ));
        }
        let mut obstacles = Vec::with_capacity(raw.obstacle.len());
        for (i, o) in raw.obstacle.iter().enumerate() {
            obstacles.push(self.obstacle(i, o)?);
        }
        let geometries: Vec<ObstacleGeometry> =
            obstacles.iter().map(ObstacleGeometry::new).collect();
        let b = &world.bounds;
        for (i, (g, raw_o)) in geometries.iter().zip(&raw.obstacle).enumerate() {
            let [x0, y0, x1, y1] = g.aabb_at(0.0);
            // A moving one may come in; a static one wholly outside is a slip of the keyboard.
            if !g.is_moving() && (x1 < b.xmin || x0 > b.xmax || y1 < b.ymin || y0 > b.ymax) {
                return Err(self.err(
                    raw_o.span(),
                    format!("obstacle[{i}]"),
                    format!(
                        "lies wholly outside the world bounds [{}, {}, {}, {}] (its box is \
                         [{x0}, {y0}, {x1}, {y1}]): no car can meet it; a typo in its \
                         coordinates?",
                        b.xmin, b.ymin, b.xmax, b.ymax
                    ),
                ));
            }
        }

        if raw.agent.is_empty() {
            return Err(self.err(0..0, "agent", "a scenario needs at least one [[agent]]"));
        }
        let mut agents: Vec<AgentSpec> = Vec::with_capacity(raw.agent.len());
        let mut placed: Vec<PlacedFootprint> = Vec::with_capacity(raw.agent.len());
        let mut ids: HashMap<u32, usize> = HashMap::new();
        let mut priorities: HashMap<u32, u32> = HashMap::new();
        for (index, a) in raw.agent.iter().enumerate() {
            let spec = self.agent(index, a, &world, &vehicle, &control, &ids, &priorities)?;
            let ra = a.get_ref();
            let prefix = format!("agent[id={}]", spec.id);
            let start_field = join(&prefix, "start");
            let footprint =
                Footprint::new(&spec.vehicle).at(spec.start.x, spec.start.y, spec.start.theta);
            if !footprint.inside(&world.bounds) {
                return Err(self.err(
                    ra.start.span(),
                    start_field,
                    format!(
                        "the start footprint is not entirely inside the bounds (corners {})",
                        format_corners(&footprint.corners())
                    ),
                ));
            }
            if let Some(g) = geometries.iter().find(|g| g.intersects(&footprint, 0.0)) {
                return Err(self.err(
                    ra.start.span(),
                    start_field,
                    format!(
                        "the start footprint overlaps obstacle {} (obstacle[{}]{})",
                        g.id(),
                        g.id(),
                        if g.is_moving() {
                            ", at its t = 0 position"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            if let Some((other, _)) = agents
                .iter()
                .zip(&placed)
                .find(|(_, f)| f.intersects(&footprint))
            {
                return Err(self.err(
                    ra.start.span(),
                    start_field,
                    format!(
                        "the start footprint overlaps the start footprint of agent {}",
                        other.id
                    ),
                ));
            }
            if spec.route.is_none() && !goal_has_clear_pose(&spec, &world.bounds, &geometries) {
                return Err(self.err(
                    ra.goal.span(),
                    join(&prefix, "goal"),
                    format!(
                        "the car cannot stop in its goal region: no footprint with its rear axle \
                         within {} m of ({}, {}), at any heading, is inside the bounds and clear \
                         of the static obstacles (checked every {GOAL_PROBE_SPACING} m and every \
                         {} degrees)",
                        spec.goal.radius,
                        spec.goal.x,
                        spec.goal.y,
                        360.0 / GOAL_PROBE_HEADINGS as f64
                    ),
                ));
            }
            ids.insert(spec.id, agents.len());
            priorities.insert(spec.priority, spec.id);
            placed.push(footprint);
            agents.push(spec);
        }

        let formation = match &raw.formation {
            Some(f) => Some(self.formation(f, &agents)?),
            None => None,
        };

        Ok(Scenario {
            name,
            origin: self.src.origin.to_string(),
            text: self.src.text.to_string(),
            seed,
            duration,
            on_goal,
            timing,
            world,
            vehicle,
            obstacles,
            agents,
            control,
            planner,
            coordination,
            formation,
        })
    }
}

fn format_bounds(b: &Bounds) -> String {
    format!("[{}, {}, {}, {}]", b.xmin, b.ymin, b.xmax, b.ymax)
}

fn format_corners(c: &[[f64; 2]; 4]) -> String {
    c.iter()
        .map(|p| format!("({:.3}, {:.3})", p[0], p[1]))
        .collect::<Vec<_>>()
        .join(", ")
}

/// An unwritten `coordination.stale_timeout`: `default`, or five planning periods where those
/// are longer (a slow planner's trajectories are older when the next one comes).
fn default_stale_timeout(default: f64, timing: &Timing) -> f64 {
    default.max(5.0 / timing.plan_hz)
}
