//! Gate legs: extensions through a narrow passage ([`crate::planner::gaps`]).
//!
//! A gate leg's reference runs from a tree node to an *entry* point on the passage's axis, far
//! enough before its near end for the steering law to settle on the axis (pure pursuit settles
//! by about e per lookahead travelled: three lookaheads where the footprint just fits, one
//! where two metres are to spare, plus a car length; shorter where a wall stands closer, and
//! per node, no further back than the node), then through the passage to an *exit* point: the
//! goal, where the goal lies on the axis in or just beyond the passage (a parking slot); else a
//! car length beyond its far end, or nearer where the footprint does not fit that far; else its
//! middle. It coasts at the tuning's `gate_speed` where the footprint just fits (the shortest
//! lookahead, the closest tracking), faster where there is room to spare. The node it starts
//! from is the one with the least turning left unsettled at the passage, not the one that
//! arrives soonest. The leg is simulated and checked like any other and ends at rest; being
//! slow and long, it may simulate twice the horizon of an ordinary leg.

use super::*;
use crate::planner::gaps::{find_gaps, Gap};
use std::f64::consts::FRAC_PI_2;

impl ClRrt {
    /// The passages of the checker's static map, found again when the map changed.
    pub(super) fn refresh_gaps(&mut self, checker: &impl StateValidityChecker) {
        let key = (checker.static_revision(), checker.static_obstacles().len());
        if self.gaps_of == Some(key) {
            return;
        }
        let widest = self.tuning.gap_widths * 2.0 * self.footprint.half_extents()[1];
        let footprint = self.footprint;
        self.gaps = find_gaps(
            checker.static_obstacles(),
            checker.bounds(),
            &footprint,
            widest,
            |c, heading| checker.static_valid(&footprint.at(c[0], c[1], heading)),
        );
        self.gaps_of = Some(key);
    }

    /// Picks one of the passages at random, if the map has any, in the tuning's `gap_share` of
    /// the samples, unless it has had the tuning's `gate_legs` tries this cycle.
    pub(super) fn draw_gap(&mut self) -> Option<(usize, Gap)> {
        if self.gaps.is_empty() || self.rng.uniform() >= self.tuning.gap_share {
            return None;
        }
        let k = ((self.rng.uniform() * self.gaps.len() as f64) as usize).min(self.gaps.len() - 1);
        // A passage whose gate legs keep failing (a slot too tight to turn into from where the
        // tree is) leaves the rest of the cycle to the other samples.
        (self.gate_legs.get(k).copied().unwrap_or(0) < self.tuning.gate_legs)
            .then(|| (k, self.gaps[k]))
    }

    /// One extension through `gap` (module doc): from the best of the nodes nearest its entry
    /// that lie before it and see the entry along a clear line, a gate leg; failing such a node,
    /// an ordinary extension toward the entry, which brings the tree nearer. Returns whether a
    /// leg was simulated.
    pub(super) fn grow_through_gap(
        &mut self,
        (k, gap): (usize, Gap),
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        let Some(&nearest) = self.tree.nearest(gap.centre, 1).first() else {
            return false;
        };
        let Some(n) = self.tree.nodes.get(nearest as usize) else {
            return false;
        };
        let dir = gap.crossing_from(n.pos());
        // Slow through a tight passage, faster through a wider one: half a metre per second
        // more per metre of room to spare beside the footprint.
        let spare = (gap.width - 2.0 * self.footprint.half_extents()[1]).max(0.0);
        let speed = (self.tuning.gate_speed + 0.5 * spare).min(self.v_max);
        let lookahead = control::lookahead_distance(speed);
        // Three lookaheads to settle on the axis where the footprint just fits, down to one
        // where there are two metres and more to spare.
        let approach = (3.0 - spare).clamp(1.0, 3.0) * lookahead + self.car_length();
        let half = 0.5 * gap.depth;
        let heading = dir[1].atan2(dir[0]);
        // The full approach where it fits, a shorter one (down to a lookahead and half a car
        // length) where a wall or an obstacle stands closer before the passage.
        let shortest = lookahead + 0.5 * self.car_length();
        let Some(approach) = (0..)
            .map(|k| approach - k as f64)
            .take_while(|a| *a >= shortest)
            .find(|a| {
                let e = gap.along(dir, -(a + half));
                stats.probes += 1;
                checker.bounds().contains(e[0], e[1])
                    && checker.static_valid(&self.footprint.at(e[0], e[1], heading))
                    && self.line_clear(e, gap.along(dir, -half), checker, stats)
            })
        else {
            return false;
        };
        // Where the leg comes to rest: at the goal when the goal lies on the axis within the
        // passage or just beyond it (a parking slot), else as far beyond the passage as the
        // footprint fits, else at its middle.
        let goal = [self.goal.x, self.goal.y];
        let (along, off_axis) = gap.coordinates(goal, dir);
        let at_goal = (off_axis.abs() <= 0.5 * self.goal.radius
            && (-half..=half + self.car_length()).contains(&along))
        .then(|| gap.along(dir, along));
        let beyond = [1.0, 0.5, 0.0].map(|f| gap.along(dir, half + f * self.car_length()));
        let Some(exit) = at_goal
            .into_iter()
            .chain(beyond)
            .chain([gap.centre])
            .find(|e| {
                stats.probes += 1;
                checker.static_valid(&self.footprint.at(e[0], e[1], heading))
            })
        else {
            return false;
        };
        // The candidates behind the entry (only they can turn onto the axis without doubling
        // back), each with its own entry: the full approach when the node lies behind it, else
        // as much of it as lies ahead of the node (down to the shortest). Best first by how much
        // turning the steering law still has to settle when the car reaches the passage: the
        // corner at the entry, plus the node's own turn toward the entry as it has decayed on
        // the way there, decayed again over the approach (pure pursuit settles by about e per
        // lookahead travelled).
        let r_min = self.min_turn_radius;
        let mut scored: Vec<(f64, u32, [f64; 2], [f64; 2])> = self
            .tree
            .nearest_briefs(
                gap.along(dir, -(approach + half)),
                self.tuning.wide_candidates,
            )
            .into_iter()
            .filter_map(|b| {
                let ahead = -gap.coordinates([b.x, b.y], dir).0 - half - self.tuning.min_leg;
                let a = approach.min(ahead);
                if a < shortest
                    || b.ticks + self.tuning.min_leg_ticks > self.tuning.max_tree_ticks
                    || self.gates_tried.contains(&(b.id, k))
                {
                    return None;
                }
                let entry = gap.along(dir, -(a + half));
                let (dx, dy) = (entry[0] - b.x, entry[1] - b.y);
                let d2 = dx * dx + dy * dy;
                if d2 < self.tuning.min_leg * self.tuning.min_leg
                    || d2 > self.max_leg * self.max_leg
                {
                    return None;
                }
                if b.turns_short_of(entry, r_min) {
                    return None;
                }
                let bearing = dy.atan2(dx);
                let turn = vehicle::wrap_angle(bearing - b.theta).abs();
                let corner = vehicle::wrap_angle(heading - bearing).abs();
                // An entry beside or behind the node, or a corner sharper than a right angle,
                // is more than pure pursuit turns through cleanly.
                if turn > FRAC_PI_2 || corner > FRAC_PI_2 + 1e-9 {
                    return None;
                }
                let unsettled =
                    (corner + turn * (-d2.sqrt() / lookahead).exp()) * (-a / lookahead).exp();
                Some((unsettled, b.id, [b.x, b.y], entry))
            })
            .collect();
        scored.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let from = scored
            .iter()
            .find(|c| {
                stats.probes += 1;
                checker.static_valid(&self.footprint.at(c.3[0], c.3[1], heading))
                    && self.line_clear(c.2, c.3, checker, stats)
            })
            .map(|c| (c.1, c.3));
        // Either way the passage has had a try this cycle.
        if let Some(n) = self.gate_legs.get_mut(k) {
            *n += 1;
        }
        let Some((from, entry)) = from else {
            let entry = gap.along(dir, -(approach + half));
            return self.grow_toward(entry, SampleKind::Gaussian, checker, stats);
        };
        self.gates_tried.insert((from, k));
        let start = &self.tree.nodes[from as usize];
        let Ok(path) = RefPath::new(vec![start.pos(), entry, exit]) else {
            return false;
        };
        let profile = self
            .propagator
            .profile_capped(path.length(), start.state.v, speed);
        let leg = Leg {
            path,
            profile,
            steps: None,
            full_brake: false,
        };
        self.run_leg(from, leg, false, 2 * self.horizon_ticks, checker, stats);
        true
    }

    /// The car's length (its footprint's, grown by the clearance), m.
    fn car_length(&self) -> f64 {
        2.0 * self.footprint.half_extents()[0]
    }
}

#[cfg(test)]
mod tests {
    use crate::planner::tests::{check_plan, planner_for, start_of};
    use crate::planner::{ClRrt, ExtensionBudget, Knowledge, PlannerStatus};

    /// The built-in scenario `name`.
    fn builtin(name: &str) -> scenarios::Scenario {
        match scenarios::load_named(name) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn a_door_of_one_point_one_car_widths_is_crossed_in_a_few_hundred_extensions() {
        // The wall spans the map from wall to wall but for the door, so a path to the goal is a
        // path through it. Without gate legs the tree presses against the wall: in the
        // benchmark, one seed in twenty found the door within a second.
        let s = builtin("narrow_gap_110");
        let mut k = Knowledge::new(s.world.bounds);
        k.set_obstacles(s.obstacles.clone(), 0.0);
        for seed in 1..=4 {
            let Ok(mut p) = ClRrt::with_seed(&s.agents[0], &s, seed) else {
                panic!("planner")
            };
            let r = p.cycle(start_of(&s), &k, &ExtensionBudget(300));
            assert_eq!(r.status, PlannerStatus::ExactSolution, "seed {seed}");
            let Some(plan) = r.plan else {
                panic!("seed {seed}: no plan")
            };
            check_plan(&plan, &start_of(&s), &k, &s.agents[0].vehicle);
        }
    }

    #[test]
    fn gate_legs_find_the_door_and_leave_a_map_without_one_alone() {
        let door = builtin("narrow_gap_125");
        let mut k = Knowledge::new(door.world.bounds);
        k.set_obstacles(door.obstacles.clone(), 0.0);
        let mut p = planner_for(&door);
        p.cycle(start_of(&door), &k, &ExtensionBudget(1));
        assert_eq!(p.gaps.len(), 1, "{:?}", p.gaps);
        // Open ground (the clutter map's bounds without its obstacles): no passage.
        let open = builtin("clutter");
        let empty = Knowledge::new(open.world.bounds);
        let mut q = planner_for(&open);
        q.cycle(start_of(&open), &empty, &ExtensionBudget(1));
        assert!(q.gaps.is_empty());
    }
}
