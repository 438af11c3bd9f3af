//! The settings tables: `[timing]`, `[world]`, `[vehicle]`, `[control]`, `[planner]` and
//! `[coordination]`.

use super::*;

impl Validator<'_> {
    pub(super) fn timing(&self, raw: Option<&Spanned<RawTiming>>) -> Result<Timing> {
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
    pub(super) fn divides_period(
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

    pub(super) fn world(&self, raw: &Spanned<RawWorld>) -> Result<World> {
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
    pub(super) fn merge_vehicle(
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

    pub(super) fn control(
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
    pub(super) fn los_rule(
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

    pub(super) fn fuzzy_rules(&self, t: &IntTable) -> Result<[[i8; 5]; 5]> {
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

    pub(super) fn planner(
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

    pub(super) fn coordination(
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
    pub(super) fn stale_timeout(
        &self,
        c: &RawCoordination,
        default: f64,
        timing: &Timing,
    ) -> Result<f64> {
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
}
