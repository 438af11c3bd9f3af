//! `[formation]`: the leader, the followers' slots and the shape.

use super::*;

impl Validator<'_> {
    pub(super) fn formation(
        &self,
        raw: &Spanned<RawFormation>,
        agents: &[AgentSpec],
    ) -> Result<Formation> {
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
}
