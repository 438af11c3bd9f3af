//! `[[agents]]`: each car's start, goal, vehicle and controllers, and its route.

use super::*;

impl Validator<'_> {
    #[allow(clippy::too_many_arguments)]
    pub(super) fn agent(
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

    pub(super) fn route(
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

/// Spacing (m) of the rear-axle positions [`goal_has_clear_pose`] tries, at most: rings and
/// points along them; a goal region wider than 16 spacings is tried on 16 rings.
pub(super) const GOAL_PROBE_SPACING: f64 = 0.25;

/// Headings [`goal_has_clear_pose`] tries at each position.
pub(super) const GOAL_PROBE_HEADINGS: usize = 32;

/// Whether some footprint of the agent's car with its rear axle in its goal region lies inside
/// the bounds and clear of the static obstacles (moving ones pass by), tried on rings of
/// positions about the goal's centre at every [`GOAL_PROBE_HEADINGS`]-th of a turn. A goal that
/// fails cannot be reached: the planner would search until the run's end.
pub(super) fn goal_has_clear_pose(
    spec: &AgentSpec,
    bounds: &Bounds,
    obstacles: &[ObstacleGeometry],
) -> bool {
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
