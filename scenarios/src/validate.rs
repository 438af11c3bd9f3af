//! Stage two: from the parsed file to a validated [`Scenario`], filling defaults and checking
//! every rule, each failure located at the text it is about.
//!
//! The rules are documented on the fields of the types in [`crate::model`]. Checks run in a
//! fixed order (top-level keys, `[timing]`, `[world]`, `[vehicle]`, `[control]`, `[planner]`,
//! `[coordination]`, obstacles, then agents in file order) and the first failure is reported.
//! Where a rule relates two values (`plan_hz <= control_hz`), the error points at the one the
//! user wrote (preferring the one the rule is named after) and the message names both.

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

    fn formation(&self, raw: &Spanned<RawFormation>, agents: &[AgentSpec]) -> Result<Formation> {
        let table = raw.span();
        let f = raw.get_ref();
        let known = |id: u32| agents.iter().find(|a| a.id == id);
        let ids: Vec<u32> = agents.iter().map(|a| a.id).collect();
        let leader = *f.leader.get_ref();
        let Some(leader_spec) = known(leader) else {
            return Err(self.err(
                f.leader.span(),
                "formation.leader",
                format!("agent {leader} is not in the scenario (its agents are {ids:?})"),
            ));
        };
        if f.followers.get_ref().is_empty() {
            return Err(self.err(
                f.followers.span(),
                "formation.followers",
                "a formation needs at least one follower",
            ));
        }
        let mut followers = Vec::new();
        for id in f.followers.get_ref() {
            let v = *id.get_ref();
            let msg = if known(v).is_none() {
                Some(format!(
                    "agent {v} is not in the scenario (its agents are {ids:?})"
                ))
            } else if v == leader {
                Some(format!("agent {v} is the leader; it cannot also follow"))
            } else if followers.contains(&v) {
                Some(format!("agent {v} is listed twice"))
            } else if known(v).is_some_and(|a| a.route.is_some()) {
                Some(format!(
                    "agent {v} has a `route`: a follower drives to its slot, not along a route \
                     (drop one or the other)"
                ))
            } else {
                None
            };
            if let Some(msg) = msg {
                return Err(self.err(id.span(), "formation.followers", msg));
            }
            followers.push(v);
        }
        fn needs<'v>(
            this: &Validator<'_>,
            v: &'v Option<Spanned<f64>>,
            at: Range<usize>,
            field: &str,
            shape: &str,
        ) -> Result<&'v Spanned<f64>> {
            v.as_ref().ok_or_else(|| {
                this.err(
                    at,
                    field,
                    format!(
                        "shape = \"{shape}\" needs `{}`",
                        field.trim_start_matches("formation.")
                    ),
                )
            })
        }
        let shape_at = f.shape.span();
        let refuse = |present: bool, span: Option<Range<usize>>, key: &str, shape: &str| {
            if present {
                Err(self.err(
                    first_of(&[span, Some(table.clone())]),
                    format!("formation.{key}"),
                    format!("`{key}` does not apply to shape = \"{shape}\""),
                ))
            } else {
                Ok(())
            }
        };
        let (shape, slots) = match f.shape.get_ref() {
            FormationShapeName::Triangle => {
                let leg = needs(self, &f.leg, shape_at.clone(), "formation.leg", "triangle")?;
                let leg = self.positive(leg, "formation.leg")?;
                let a = needs(
                    self,
                    &f.apex_angle,
                    shape_at.clone(),
                    "formation.apex_angle",
                    "triangle",
                )?;
                let apex_angle = self.finite(a, "formation.apex_angle")?;
                if !(apex_angle > 0.0 && apex_angle < PI) {
                    return Err(self.err(
                        a.span(),
                        "formation.apex_angle",
                        format!("must be in (0, pi) radians, got {apex_angle}"),
                    ));
                }
                refuse(
                    f.spacing.is_some(),
                    span_of(&f.spacing),
                    "spacing",
                    "triangle",
                )?;
                refuse(f.slots.is_some(), span_of(&f.slots), "slots", "triangle")?;
                let shape = FormationShape::Triangle { leg, apex_angle };
                let slots = Formation::shape_slots(&shape, followers.len());
                (shape, slots)
            }
            FormationShapeName::Line => {
                let spacing = needs(
                    self,
                    &f.spacing,
                    shape_at.clone(),
                    "formation.spacing",
                    "line",
                )?;
                let spacing = self.positive(spacing, "formation.spacing")?;
                refuse(f.leg.is_some(), span_of(&f.leg), "leg", "line")?;
                refuse(
                    f.apex_angle.is_some(),
                    span_of(&f.apex_angle),
                    "apex_angle",
                    "line",
                )?;
                refuse(f.slots.is_some(), span_of(&f.slots), "slots", "line")?;
                let shape = FormationShape::Line { spacing };
                let slots = Formation::shape_slots(&shape, followers.len());
                (shape, slots)
            }
            FormationShapeName::Slots => {
                let Some(list) = &f.slots else {
                    return Err(self.err(
                        f.shape.span(),
                        "formation.slots",
                        "shape = \"slots\" needs `slots = [[dx, dy], ...]`, one per follower",
                    ));
                };
                if list.get_ref().len() != followers.len() {
                    return Err(self.err(
                        list.span(),
                        "formation.slots",
                        format!(
                            "{} slots for {} followers: give one [dx, dy] per follower",
                            list.get_ref().len(),
                            followers.len()
                        ),
                    ));
                }
                refuse(f.leg.is_some(), span_of(&f.leg), "leg", "slots")?;
                refuse(
                    f.apex_angle.is_some(),
                    span_of(&f.apex_angle),
                    "apex_angle",
                    "slots",
                )?;
                refuse(f.spacing.is_some(), span_of(&f.spacing), "spacing", "slots")?;
                let mut slots = Vec::new();
                for (i, p) in list.get_ref().iter().enumerate() {
                    slots.push(self.point(p, &format!("formation.slots[{i}]"))?);
                }
                (FormationShape::Slots, slots)
            }
        };
        // Footprints at the slots, all facing the leader's way: none may overlap another or
        // the leader, or the shape could never be held.
        let at = |id: u32, p: [f64; 2]| {
            let spec = known(id).unwrap_or(leader_spec);
            Footprint::new(&spec.vehicle).at(p[0], p[1], 0.0)
        };
        let leader_fp = at(leader, [0.0, 0.0]);
        let slot_span = |i: usize| match &f.slots {
            Some(list) => list
                .get_ref()
                .get(i)
                .map(|p| p.span())
                .unwrap_or(list.span()),
            None => f.shape.span(),
        };
        for (i, (&id, &p)) in followers.iter().zip(&slots).enumerate() {
            let fp = at(id, p);
            if fp.intersects(&leader_fp) {
                return Err(self.err(
                    slot_span(i),
                    "formation.slots",
                    format!(
                        "follower {id}'s slot [{}, {}] overlaps the leader",
                        p[0], p[1]
                    ),
                ));
            }
            for (j, (&other, &q)) in followers.iter().zip(&slots).enumerate().take(i) {
                if fp.intersects(&at(other, q)) {
                    return Err(self.err(
                        slot_span(i),
                        "formation.slots",
                        format!(
                            "follower {id}'s slot [{}, {}] overlaps follower {other}'s (slot {j})",
                            p[0], p[1]
                        ),
                    ));
                }
            }
        }
        Ok(Formation {
            leader,
            followers,
            shape,
            slots,
        })
    }

    fn timing(&self, raw: Option<&Spanned<RawTiming>>) -> Result<Timing> {
        let d = Timing::default();
        let Some(t) = raw else { return Ok(d) };
        let table = t.span();
        let t = t.get_ref();
        let plan_hz = self.opt(&t.plan_hz, d.plan_hz, "timing.plan_hz", Self::positive)?;
        let control_hz = self.opt(
            &t.control_hz,
            d.control_hz,
            "timing.control_hz",
            Self::positive,
        )?;
        let physics_dt = self.opt(
            &t.physics_dt,
            d.physics_dt,
            "timing.physics_dt",
            Self::positive,
        )?;
        if plan_hz > control_hz {
            return Err(self.err(
                first_of(&[span_of(&t.plan_hz), span_of(&t.control_hz), Some(table)]),
                if t.plan_hz.is_some() {
                    "timing.plan_hz"
                } else {
                    "timing.control_hz"
                },
                format!("plan_hz ({plan_hz}) must not exceed control_hz ({control_hz})"),
            ));
        }
        let period = 1.0 / control_hz;
        let prediction_dt = self.opt(
            &t.prediction_dt,
            physics_dt,
            "timing.prediction_dt",
            Self::positive,
        )?;
        let at = first_of(&[
            span_of(&t.physics_dt),
            span_of(&t.control_hz),
            Some(table.clone()),
        ]);
        // SPEC 1: the world integrates no coarser than 0.01 s.
        if physics_dt > 0.01 * (1.0 + DIVIDES_TOLERANCE) {
            return Err(self.err(
                at.clone(),
                "timing.physics_dt",
                format!("must be at most 0.01 s (SPEC 1: the plant is integrated no coarser), got {physics_dt}"),
            ));
        }
        self.divides_period(
            physics_dt,
            period,
            at,
            "timing.physics_dt",
            t.physics_dt.is_some(),
        )?;
        let at = first_of(&[
            span_of(&t.prediction_dt),
            span_of(&t.control_hz),
            Some(table.clone()),
        ]);
        self.divides_period(
            prediction_dt,
            period,
            at,
            "timing.prediction_dt",
            t.prediction_dt.is_some(),
        )?;
        Ok(Timing {
            plan_hz,
            control_hz,
            physics_dt,
            prediction_dt,
        })
    }

    /// A step `dt` that is at most the control `period` and divides it into whole steps.
    /// `written` says whether the file gives the step: when it does not (its default is in
    /// force), the error is control_hz's, at its place.
    fn divides_period(
        &self,
        dt: f64,
        period: f64,
        at: Range<usize>,
        field: &str,
        written: bool,
    ) -> Result<()> {
        let key = field.trim_start_matches("timing.");
        let (field, too_long, not_whole) = if written {
            (
                field,
                format!("must not exceed the control period 1 / control_hz = {period}, got {dt}"),
                format!(
                    "must divide the control period 1 / control_hz = {period} into whole steps, got {dt} ({} steps)",
                    period / dt
                ),
            )
        } else {
            (
                "timing.control_hz",
                format!(
                    "gives a control period 1 / control_hz = {period} s, shorter than one step of `{key}` ({dt} s, its default)"
                ),
                format!(
                    "gives a control period 1 / control_hz = {period} s that is not a whole number of steps of `{key}` ({dt} s, its default): {} steps",
                    period / dt
                ),
            )
        };
        if dt > period * (1.0 + DIVIDES_TOLERANCE) {
            return Err(self.err(at.clone(), field, too_long));
        }
        let ratio = period / dt;
        if (ratio - ratio.round()).abs() > DIVIDES_TOLERANCE * ratio {
            return Err(self.err(at, field, not_whole));
        }
        Ok(())
    }

    fn world(&self, raw: &Spanned<RawWorld>) -> Result<World> {
        let w = raw.get_ref();
        let b = &w.bounds;
        if b.get_ref().len() != 4 {
            return Err(self.err(
                b.span(),
                "world.bounds",
                format!(
                    "must have exactly 4 numbers [xmin, ymin, xmax, ymax], got {}",
                    b.get_ref().len()
                ),
            ));
        }
        let mut c = [0.0; 4];
        for (i, v) in b.get_ref().iter().enumerate() {
            c[i] = self.finite(v, &format!("world.bounds[{i}]"))?;
        }
        let [xmin, ymin, xmax, ymax] = c;
        if xmin >= xmax || ymin >= ymax {
            return Err(self.err(
                b.span(),
                "world.bounds",
                format!(
                    "must be [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, got [{xmin}, {ymin}, {xmax}, {ymax}]"
                ),
            ));
        }
        let sensing_range = match &w.sensing_range {
            Some(r) => Some(self.positive(r, "world.sensing_range")?),
            None => None,
        };
        Ok(World {
            bounds: Bounds {
                xmin,
                ymin,
                xmax,
                ymax,
            },
            sensing_range,
        })
    }

    /// `base` overridden by the keys of `raw`; `table` locates errors about keys not given.
    fn merge_vehicle(
        &self,
        base: VehicleParams,
        raw: &RawVehicle,
        table: Range<usize>,
        prefix: &str,
    ) -> Result<VehicleParams> {
        let mut p = base;
        let fields: [(&Option<Spanned<f64>>, &mut f64, &str); 12] = [
            (&raw.wheelbase, &mut p.wheelbase, "wheelbase"),
            (&raw.length, &mut p.length, "length"),
            (&raw.width, &mut p.width, "width"),
            (&raw.rear_overhang, &mut p.rear_overhang, "rear_overhang"),
            (&raw.max_steer, &mut p.max_steer, "max_steer"),
            (&raw.steer_tau, &mut p.steer_tau, "steer_tau"),
            (&raw.steer_rate, &mut p.steer_rate, "steer_rate"),
            (&raw.max_speed, &mut p.max_speed, "max_speed"),
            (&raw.max_accel, &mut p.max_accel, "max_accel"),
            (&raw.max_decel, &mut p.max_decel, "max_decel"),
            (&raw.speed_tau, &mut p.speed_tau, "speed_tau"),
            (&raw.dead_time, &mut p.dead_time, "dead_time"),
        ];
        for (given, slot, name) in fields {
            if let Some(v) = given {
                *slot = self.finite(v, &join(prefix, name))?;
            }
        }
        if let Some(kn) = &raw.kn {
            p.kn = self.numbers::<3>(kn, &join(prefix, "kn"), "[c2, c1, c0]")?;
        }
        let derived_overhang =
            raw.rear_overhang.is_none() && (raw.length.is_some() || raw.wheelbase.is_some());
        if derived_overhang {
            p.rear_overhang = (p.length - p.wheelbase) / 2.0;
            if p.rear_overhang < 0.0 {
                // Not clamped quietly: where the axles sit is the user's to say.
                let (span, field) = match span_of(&raw.wheelbase) {
                    Some(s) => (Some(s), "wheelbase"),
                    None => (span_of(&raw.length), "length"),
                };
                return Err(self.err(
                    first_of(&[span, Some(table.clone())]),
                    join(prefix, field),
                    format!(
                        "the wheelbase {} is longer than the length {}, so the default \
                         rear_overhang (length - wheelbase) / 2 would be negative: give rear_overhang",
                        p.wheelbase, p.length
                    ),
                ));
            }
        }
        p.validate().map_err(|e| {
            let given = match e.field {
                "wheelbase" => span_of(&raw.wheelbase),
                "length" => span_of(&raw.length),
                "width" => span_of(&raw.width),
                "rear_overhang" if derived_overhang => {
                    span_of(&raw.length).or(span_of(&raw.wheelbase))
                }
                "rear_overhang" => span_of(&raw.rear_overhang),
                "max_steer" => span_of(&raw.max_steer),
                "steer_tau" => span_of(&raw.steer_tau),
                "steer_rate" => span_of(&raw.steer_rate),
                "max_speed" => span_of(&raw.max_speed),
                "max_accel" => span_of(&raw.max_accel),
                "max_decel" => span_of(&raw.max_decel),
                "speed_tau" => span_of(&raw.speed_tau),
                "kn" => span_of(&raw.kn),
                "dead_time" => span_of(&raw.dead_time),
                _ => None,
            };
            let mut message = e.message.clone();
            if e.field == "rear_overhang" && derived_overhang {
                message.push_str(" (rear_overhang not given: derived as (length - wheelbase) / 2)");
            }
            self.err(
                first_of(&[given, Some(table.clone())]),
                join(prefix, e.field),
                message,
            )
        })?;
        Ok(p)
    }

    fn control(
        &self,
        raw: Option<&Spanned<RawControl>>,
        vehicle: &VehicleParams,
        raw_vehicle: Option<&Spanned<RawVehicle>>,
    ) -> Result<ControlSettings> {
        let d = ControlSettings::default();
        let Some(c) = raw else {
            // The defaults satisfy every rule but eq. 4, which depends on the car.
            self.los_rule(
                &d,
                vehicle.length,
                || {
                    first_of(&[
                        raw_vehicle.and_then(|v| span_of(&v.get_ref().length)),
                        raw_vehicle.map(Spanned::span),
                    ])
                },
                "vehicle.length",
            )?;
            return Ok(d);
        };
        let table = c.span();
        let c = c.get_ref();
        let s = ControlSettings {
            kp: self.opt(&c.kp, d.kp, "control.kp", Self::positive)?,
            ki: self.opt(&c.ki, d.ki, "control.ki", |v, x, f| v.at_least(x, 0.0, f))?,
            anchor: self.opt(&c.anchor, d.anchor, "control.anchor", |v, x, f| {
                v.at_least(x, 0.0, f)
            })?,
            los_factor: self.opt(
                &c.los_factor,
                d.los_factor,
                "control.los_factor",
                |v, x, f| v.at_least(x, 1.0, f),
            )?,
            los_switch_radius: self.opt(
                &c.los_switch_radius,
                d.los_switch_radius,
                "control.los_switch_radius",
                Self::positive,
            )?,
            min_coast_time: self.opt(
                &c.min_coast_time,
                d.min_coast_time,
                "control.min_coast_time",
                |v, x, f| v.at_least(x, 0.0, f),
            )?,
            fuzzy_rules: match &c.fuzzy_rules {
                Some(t) => self.fuzzy_rules(t)?,
                None => d.fuzzy_rules,
            },
        };
        let field = if c.los_switch_radius.is_some() {
            "control.los_switch_radius"
        } else {
            "control.los_factor"
        };
        self.los_rule(
            &s,
            vehicle.length,
            || {
                first_of(&[
                    span_of(&c.los_switch_radius),
                    span_of(&c.los_factor),
                    Some(table.clone()),
                ])
            },
            field,
        )?;
        Ok(s)
    }

    /// SPEC eq. 4: `los_factor * length >= los_switch_radius`.
    fn los_rule(
        &self,
        c: &ControlSettings,
        length: f64,
        at: impl Fn() -> Range<usize>,
        field: &str,
    ) -> Result<()> {
        if c.los_factor * length >= c.los_switch_radius {
            return Ok(());
        }
        Err(self.err(
            at(),
            field,
            format!(
                "line-of-sight guidance needs los_factor * length >= los_switch_radius (SPEC eq. 4), got {} * {} = {} < {}",
                c.los_factor,
                length,
                c.los_factor * length,
                c.los_switch_radius
            ),
        ))
    }

    fn fuzzy_rules(&self, t: &IntTable) -> Result<[[i8; 5]; 5]> {
        let field = "control.fuzzy_rules";
        let rows = t.get_ref();
        if rows.len() != 5 {
            return Err(self.err(
                t.span(),
                field,
                format!(
                    "must have 5 rows (speed error NL, NS, Z, PS, PL), got {}",
                    rows.len()
                ),
            ));
        }
        let mut out = [[0i8; 5]; 5];
        for (i, row) in rows.iter().enumerate() {
            let row_field = format!("{field}[{i}]");
            if row.get_ref().len() != 5 {
                return Err(self.err(
                    row.span(),
                    row_field,
                    format!(
                        "must have 5 entries (error change NL, NS, Z, PS, PL), got {}",
                        row.get_ref().len()
                    ),
                ));
            }
            for (j, e) in row.get_ref().iter().enumerate() {
                let x = *e.get_ref();
                if !(-2..=2).contains(&x) {
                    return Err(self.err(
                        e.span(),
                        format!("{row_field}[{j}]"),
                        format!("must be an output set index in -2..=2 (NL..PL), got {x}"),
                    ));
                }
                out[i][j] = x as i8;
            }
        }
        Ok(out)
    }

    fn planner(
        &self,
        raw: Option<&Spanned<RawPlanner>>,
        timing: &Timing,
        raw_timing: Option<&Spanned<RawTiming>>,
    ) -> Result<PlannerSettings> {
        let d = PlannerSettings::default();
        let (p, table) = match raw {
            Some(p) => (Some(p.get_ref()), Some(p.span())),
            None => (None, None),
        };
        let none = RawPlanner {
            extensions: None,
            budget_ms: None,
            goal_bias: None,
            uniform_share: None,
            frontier_share: None,
            sigma_r: None,
            r0: None,
            sigma_theta: None,
            horizon: None,
            clearance: None,
        };
        let p = p.unwrap_or(&none);
        let extensions = match &p.extensions {
            Some(e) if *e.get_ref() == 0 => {
                return Err(self.err(e.span(), "planner.extensions", "must be at least 1, got 0"));
            }
            Some(e) if *e.get_ref() > MAX_EXTENSIONS => {
                return Err(self.err(
                    e.span(),
                    "planner.extensions",
                    format!(
                        "must be at most {MAX_EXTENSIONS} (a tree holds at most 160 000 simulated \
                         states, full long before that many extensions), got {}",
                        e.get_ref()
                    ),
                ));
            }
            Some(e) => *e.get_ref(),
            None => d.extensions,
        };
        let budget_ms = self.opt(
            &p.budget_ms,
            d.budget_ms,
            "planner.budget_ms",
            Self::positive,
        )?;
        let cycle_ms = 1000.0 / timing.plan_hz;
        if budget_ms >= cycle_ms {
            let plan_hz_span = raw_timing.and_then(|t| span_of(&t.get_ref().plan_hz));
            return Err(self.err(
                first_of(&[span_of(&p.budget_ms), plan_hz_span, table]),
                "planner.budget_ms",
                format!("must be below the planning period 1000 / plan_hz = {cycle_ms} ms, got {budget_ms}"),
            ));
        }
        let goal_bias = self.opt(
            &p.goal_bias,
            d.goal_bias,
            "planner.goal_bias",
            Self::fraction,
        )?;
        let uniform_share = self.opt(
            &p.uniform_share,
            d.uniform_share,
            "planner.uniform_share",
            Self::fraction,
        )?;
        if goal_bias + uniform_share > 1.0 {
            let (field, at) = match &p.uniform_share {
                Some(u) => ("planner.uniform_share", Some(u.span())),
                None => ("planner.goal_bias", span_of(&p.goal_bias)),
            };
            return Err(self.err(
                first_of(&[at, table]),
                field,
                format!("goal_bias + uniform_share must not exceed 1, got {goal_bias} + {uniform_share}"),
            ));
        }
        Ok(PlannerSettings {
            extensions,
            budget_ms,
            goal_bias,
            uniform_share,
            frontier_share: self.opt(
                &p.frontier_share,
                d.frontier_share,
                "planner.frontier_share",
                Self::fraction,
            )?,
            sigma_r: self.opt(&p.sigma_r, d.sigma_r, "planner.sigma_r", Self::positive)?,
            r0: self.opt(&p.r0, d.r0, "planner.r0", |v, x, f| v.at_least(x, 0.0, f))?,
            sigma_theta: self.opt(
                &p.sigma_theta,
                d.sigma_theta,
                "planner.sigma_theta",
                Self::positive,
            )?,
            horizon: self.opt(&p.horizon, d.horizon, "planner.horizon", Self::positive)?,
            clearance: self.opt(&p.clearance, d.clearance, "planner.clearance", |v, x, f| {
                v.at_least(x, 0.0, f)
            })?,
        })
    }

    fn coordination(
        &self,
        raw: Option<&Spanned<RawCoordination>>,
        timing: &Timing,
    ) -> Result<CoordinationSettings> {
        let mut d = CoordinationSettings::default();
        let Some(c) = raw else {
            d.stale_timeout = default_stale_timeout(d.stale_timeout, timing);
            return Ok(d);
        };
        let table = c.span();
        let c = c.get_ref();
        let steps = |v: &Option<Spanned<u32>>, default: u32, field: &str| match v {
            Some(s) if *s.get_ref() == 0 => {
                Err(self.err(s.span(), field, "must be at least 1, got 0"))
            }
            Some(s) => Ok(*s.get_ref()),
            None => Ok(default),
        };
        let outer_steps = steps(&c.outer_steps, d.outer_steps, "coordination.outer_steps")?;
        let inner_steps = steps(&c.inner_steps, d.inner_steps, "coordination.inner_steps")?;
        if inner_steps >= outer_steps {
            let (field, at) = match &c.inner_steps {
                Some(s) => ("coordination.inner_steps", Some(s.span())),
                None => ("coordination.outer_steps", span_of(&c.outer_steps)),
            };
            return Err(self.err(
                first_of(&[at, Some(table)]),
                field,
                format!("inner_steps ({inner_steps}) must be below outer_steps ({outer_steps})"),
            ));
        }
        Ok(CoordinationSettings {
            outer_steps,
            inner_steps,
            safety_distance: self.opt(
                &c.safety_distance,
                d.safety_distance,
                "coordination.safety_distance",
                Self::positive,
            )?,
            stale_timeout: self.stale_timeout(c, d.stale_timeout, timing)?,
        })
    }

    /// `coordination.stale_timeout`: positive and at least two planning periods. Agents publish
    /// a trajectory once a period, so a shorter timeout calls every one of them stale and each
    /// agent plans around the others as standing obstacles all run long.
    fn stale_timeout(&self, c: &RawCoordination, default: f64, timing: &Timing) -> Result<f64> {
        let field = "coordination.stale_timeout";
        let default = default_stale_timeout(default, timing);
        let t = self.opt(&c.stale_timeout, default, field, Self::positive)?;
        let least = 2.0 / timing.plan_hz;
        match &c.stale_timeout {
            Some(raw) if t < least => Err(self.err(
                raw.span(),
                field,
                format!(
                    "must be at least two planning periods (2 / plan_hz = {least} s): agents \
                     publish a trajectory once a period, so a shorter timeout calls every one \
                     stale; got {t}"
                ),
            )),
            _ => Ok(t),
        }
    }

    fn obstacle(&self, index: usize, raw: &Spanned<RawObstacle>) -> Result<Obstacle> {
        let prefix = format!("obstacle[{index}]");
        let header = raw.span();
        let o = raw.get_ref();
        let kind = *o.shape.get_ref();
        let kind_name = match kind {
            ShapeName::Circle => "circle",
            ShapeName::Rect => "rect",
            ShapeName::Polygon => "polygon",
        };
        let keys_of = match kind {
            ShapeName::Circle => "center, radius, velocity",
            ShapeName::Rect => "center, size, angle, velocity",
            ShapeName::Polygon => "points, velocity",
        };
        // Keys that belong to another shape.
        let foreign: [(&str, Option<Range<usize>>, bool); 5] = [
            ("center", span_of(&o.center), kind == ShapeName::Polygon),
            ("radius", span_of(&o.radius), kind != ShapeName::Circle),
            ("size", span_of(&o.size), kind != ShapeName::Rect),
            ("angle", span_of(&o.angle), kind != ShapeName::Rect),
            ("points", span_of(&o.points), kind != ShapeName::Polygon),
        ];
        if let Some((key, Some(span), _)) =
            foreign.into_iter().find(|(_, s, bad)| *bad && s.is_some())
        {
            return Err(self.err(
                span,
                join(&prefix, key),
                format!("`{key}` is not a key of a {kind_name} obstacle (it takes {keys_of})"),
            ));
        }
        let required = |key: &str| {
            self.err(
                header.clone(),
                join(&prefix, key),
                format!("missing required key `{key}` (a {kind_name} obstacle takes {keys_of})"),
            )
        };
        let velocity = match &o.velocity {
            Some(v) => self.numbers::<2>(v, &join(&prefix, "velocity"), "[vx, vy]")?,
            None => [0.0, 0.0],
        };
        let shape = match kind {
            ShapeName::Circle => {
                let center = o.center.as_ref().ok_or_else(|| required("center"))?;
                let radius = o.radius.as_ref().ok_or_else(|| required("radius"))?;
                ObstacleShape::Circle {
                    center: self.point(center, &join(&prefix, "center"))?,
                    radius: self.positive(radius, &join(&prefix, "radius"))?,
                }
            }
            ShapeName::Rect => {
                let center = o.center.as_ref().ok_or_else(|| required("center"))?;
                let size = o.size.as_ref().ok_or_else(|| required("size"))?;
                let field = join(&prefix, "size");
                let s = self.numbers::<2>(size, &field, "[length, width]")?;
                if s[0] <= 0.0 || s[1] <= 0.0 {
                    return Err(self.err(
                        size.span(),
                        field,
                        format!("both sides must be positive, got [{}, {}]", s[0], s[1]),
                    ));
                }
                ObstacleShape::Rect {
                    center: self.point(center, &join(&prefix, "center"))?,
                    size: s,
                    angle: match &o.angle {
                        Some(a) => self.finite(a, &join(&prefix, "angle"))?,
                        None => 0.0,
                    },
                }
            }
            ShapeName::Polygon => {
                let points = o.points.as_ref().ok_or_else(|| required("points"))?;
                ObstacleShape::Polygon {
                    points: self.polygon(points, &join(&prefix, "points"))?,
                }
            }
        };
        Ok(Obstacle {
            id: u32::try_from(index).unwrap_or(u32::MAX),
            shape,
            velocity,
        })
    }

    fn polygon(&self, raw: &Spanned<Vec<Point>>, field: &str) -> Result<Vec<[f64; 2]>> {
        if raw.get_ref().len() > MAX_POLYGON_POINTS {
            return Err(self.err(
                raw.span(),
                field,
                format!(
                    "a polygon may have at most {MAX_POLYGON_POINTS} points, got {}",
                    raw.get_ref().len()
                ),
            ));
        }
        let mut pts = Vec::with_capacity(raw.get_ref().len());
        for (i, p) in raw.get_ref().iter().enumerate() {
            pts.push(self.point(p, &format!("{field}[{i}]"))?);
        }
        match polygon::check_simple(&pts) {
            Ok(()) => Ok(pts),
            Err(PolygonProblem::TooFewPoints) => Err(self.err(
                raw.span(),
                field,
                format!("a polygon needs at least 3 points, got {}", pts.len()),
            )),
            Err(PolygonProblem::Repeated(i, j)) => Err(self.err(
                raw.get_ref()[j].span(),
                format!("{field}[{j}]"),
                format!("repeats point {i}: polygon points must be distinct"),
            )),
            Err(PolygonProblem::Crossing(i, j)) => {
                let n = pts.len();
                Err(self.err(
                    raw.span(),
                    field,
                    format!(
                        "the polygon is not simple: edge {i}-{} and edge {j}-{} cross or touch",
                        (i + 1) % n,
                        (j + 1) % n
                    ),
                ))
            }
            Err(PolygonProblem::ZeroArea) => Err(self.err(
                raw.span(),
                field,
                "the polygon has zero area (all points on one line)",
            )),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn agent(
        &self,
        index: usize,
        raw: &Spanned<RawAgent>,
        world: &World,
        vehicle: &VehicleParams,
        control: &ControlSettings,
        ids: &HashMap<u32, usize>,
        priorities: &HashMap<u32, u32>,
    ) -> Result<AgentSpec> {
        let a = raw.get_ref();
        let id = *a.id.get_ref();
        if !(1..=MAX_AGENTS).contains(&id) {
            return Err(self.err(
                a.id.span(),
                format!("agent[{index}].id"),
                format!("must be in 1..={MAX_AGENTS} (at most {MAX_AGENTS} agents), got {id}"),
            ));
        }
        let prefix = format!("agent[id={id}]");
        if ids.contains_key(&id) {
            return Err(self.err(
                a.id.span(),
                join(&prefix, "id"),
                format!("duplicate agent id {id}: ids must be unique"),
            ));
        }
        let priority = a.priority.as_ref().map_or(id, |p| *p.get_ref());
        if let Some(other) = priorities.get(&priority) {
            let (field, at, note) = match &a.priority {
                Some(p) => ("priority", p.span(), ""),
                None => (
                    "id",
                    a.id.span(),
                    " (an agent without `priority` takes its id)",
                ),
            };
            return Err(self.err(
                at,
                join(&prefix, field),
                format!(
                    "priority {priority} is already taken by agent {other}{note}: priorities must be unique"
                ),
            ));
        }

        let vehicle = match &a.vehicle {
            Some(v) => {
                self.merge_vehicle(*vehicle, v.get_ref(), v.span(), &join(&prefix, "vehicle"))?
            }
            None => *vehicle,
        };
        let controller = a
            .controller
            .as_ref()
            .map(|c| *c.get_ref())
            .unwrap_or_default();
        let guidance = a
            .guidance
            .as_ref()
            .map(|g| *g.get_ref())
            .unwrap_or_default();
        if guidance == GuidanceKind::Los {
            let length_span = a
                .vehicle
                .as_ref()
                .and_then(|v| span_of(&v.get_ref().length));
            let field = if length_span.is_some() {
                join(&prefix, "vehicle.length")
            } else {
                join(&prefix, "guidance")
            };
            self.los_rule(
                control,
                vehicle.length,
                || first_of(&[length_span.clone(), span_of(&a.guidance)]),
                &field,
            )?;
        }

        let s = a.start.get_ref();
        let sp = join(&prefix, "start");
        let x = self.finite(&s.x, &join(&sp, "x"))?;
        let y = self.finite(&s.y, &join(&sp, "y"))?;
        let raw_theta = self.finite(&s.theta, &join(&sp, "theta"))?;
        // Radians: beyond a whole turn either way it is most likely degrees, which wrapping
        // would silently turn into some other heading.
        if raw_theta.abs() > std::f64::consts::TAU {
            return Err(self.err(
                s.theta.span(),
                join(&sp, "theta"),
                format!(
                    "is in radians, within one turn (-2 pi to 2 pi), got {raw_theta} \
                     ({raw_theta} degrees would be {:.4} rad)",
                    raw_theta.to_radians()
                ),
            ));
        }
        let theta = normalize_angle(raw_theta);
        let speed = match &s.speed {
            Some(v) => {
                let field = join(&sp, "speed");
                let speed = self.at_least(v, 0.0, &field)?;
                if speed > vehicle.max_speed {
                    return Err(self.err(
                        v.span(),
                        field,
                        format!(
                            "must not exceed the agent's max_speed {}, got {speed}",
                            vehicle.max_speed
                        ),
                    ));
                }
                speed
            }
            None => 0.0,
        };
        let start = StartState { x, y, theta, speed };

        let g = a.goal.get_ref();
        let gp = join(&prefix, "goal");
        let goal = Goal {
            x: self.finite(&g.x, &join(&gp, "x"))?,
            y: self.finite(&g.y, &join(&gp, "y"))?,
            radius: self.opt(&g.radius, 1.5, &join(&gp, "radius"), Self::positive)?,
        };
        // A goal region wider than the whole world holds every place in it: the car would
        // have arrived where it starts.
        let diagonal = world.bounds.width().hypot(world.bounds.height());
        if goal.radius > diagonal {
            return Err(self.err(
                first_of(&[span_of(&g.radius), Some(a.goal.span())]),
                join(&gp, "radius"),
                format!(
                    "must be at most the world's diagonal, {diagonal:.3} m (a larger goal region \
                     holds every place in the world), got {}",
                    goal.radius
                ),
            ));
        }
        if !world.bounds.contains(goal.x, goal.y) {
            return Err(self.err(
                a.goal.span(),
                gp,
                format!(
                    "the goal centre ({}, {}) is outside the bounds {}",
                    goal.x,
                    goal.y,
                    format_bounds(&world.bounds)
                ),
            ));
        }

        let route = match &a.route {
            None => None,
            Some(r) => Some(self.route(r, &join(&prefix, "route"), &world.bounds)?),
        };
        // A car on a route stops at its last point: there must be the goal.
        if let (Some(r), Some(&[x, y])) = (&a.route, route.as_ref().and_then(|p| p.last())) {
            let off = (x - goal.x).hypot(y - goal.y);
            if off > goal.radius {
                let last = r.get_ref().len() - 1;
                return Err(self.err(
                    r.get_ref()[last].span(),
                    format!("{}[{last}]", join(&prefix, "route")),
                    format!(
                        "the route ends at ({x}, {y}), {off:.2} m from the goal centre ({}, {}): \
                         outside the goal region (radius {}), so the car can never reach its goal",
                        goal.x, goal.y, goal.radius
                    ),
                ));
            }
        }

        Ok(AgentSpec {
            id,
            priority,
            start,
            goal,
            controller,
            guidance,
            route,
            vehicle,
        })
    }

    fn route(
        &self,
        raw: &Spanned<Vec<Point>>,
        field: &str,
        bounds: &Bounds,
    ) -> Result<Vec<[f64; 2]>> {
        if raw.get_ref().is_empty() {
            return Err(self.err(raw.span(), field, "a route needs at least 1 point"));
        }
        let mut out: Vec<[f64; 2]> = Vec::with_capacity(raw.get_ref().len());
        for (i, p) in raw.get_ref().iter().enumerate() {
            let f = format!("{field}[{i}]");
            let q = self.point(p, &f)?;
            if !bounds.contains(q[0], q[1]) {
                return Err(self.err(
                    p.span(),
                    f,
                    format!(
                        "the route point ({}, {}) is outside the bounds {}",
                        q[0],
                        q[1],
                        format_bounds(bounds)
                    ),
                ));
            }
            if out.last() == Some(&q) {
                return Err(self.err(p.span(), f, "repeats the point before it"));
            }
            out.push(q);
        }
        Ok(out)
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
/// Spacing (m) of the rear-axle positions [`goal_has_clear_pose`] tries, at most: rings and
/// points along them; a goal region wider than 16 spacings is tried on 16 rings.
const GOAL_PROBE_SPACING: f64 = 0.25;

/// Headings [`goal_has_clear_pose`] tries at each position.
const GOAL_PROBE_HEADINGS: usize = 32;

/// Whether some footprint of the agent's car with its rear axle in its goal region lies inside
/// the bounds and clear of the static obstacles (moving ones pass by), tried on rings of
/// positions about the goal's centre at every [`GOAL_PROBE_HEADINGS`]-th of a turn. A goal that
/// fails cannot be reached: the planner would search until the run's end.
fn goal_has_clear_pose(spec: &AgentSpec, bounds: &Bounds, obstacles: &[ObstacleGeometry]) -> bool {
    let footprint = Footprint::new(&spec.vehicle);
    let g = &spec.goal;
    let statics: Vec<&ObstacleGeometry> = obstacles.iter().filter(|o| !o.is_moving()).collect();
    let clear = |x: f64, y: f64| {
        (0..GOAL_PROBE_HEADINGS).any(|k| {
            let theta = std::f64::consts::TAU * k as f64 / GOAL_PROBE_HEADINGS as f64;
            let fp = footprint.at(x, y, theta);
            fp.inside(bounds) && !statics.iter().any(|o| o.intersects(&fp, 0.0))
        })
    };
    let spacing = GOAL_PROBE_SPACING.max(g.radius / 16.0);
    let rings = (g.radius / spacing).floor() as usize;
    (0..=rings).any(|i| {
        let r = i as f64 * spacing;
        let points = ((std::f64::consts::TAU * r / spacing).ceil() as usize).max(1);
        (0..points).any(|j| {
            let a = std::f64::consts::TAU * j as f64 / points as f64;
            clear(g.x + r * a.cos(), g.y + r * a.sin())
        })
    })
}

/// An unwritten `coordination.stale_timeout`: `default`, or five planning periods where those
/// are longer (a slow planner's trajectories are older when the next one comes).
fn default_stale_timeout(default: f64, timing: &Timing) -> f64 {
    default.max(5.0 / timing.plan_hz)
}
