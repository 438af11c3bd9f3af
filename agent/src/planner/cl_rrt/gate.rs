//! Gate legs: extensions through a narrow passage ([`crate::planner::gaps`]).
//!
//! A gate leg's reference runs from a tree node straight to a circle, round the circle onto
//! the passage's axis at an *entry* point (`fillet.rs`: a Dubins-like "straight, then turn"),
//! then through the passage to an *exit* point. The entry lies far enough before the passage
//! for the steering law to settle on the axis (pure pursuit settles by about e per lookahead
//! travelled: three lookaheads where the footprint just fits, one where two metres are to
//! spare, plus a car length), shorter where a wall stands closer, but never so short that the
//! car's front is in the passage before the turn is over. The exit is the goal, where the goal
//! lies on the axis in or just beyond the passage (a parking slot); else a car length beyond
//! its far end, or nearer where the footprint does not fit that far; else its middle.
//!
//! Each try draws the turn's shape afresh: a radius from one to `gate_turn` minimum turning
//! radii, and an aim inside the axis of three quarters to all of `gate_inset` for a quarter
//! turn, less by the square of the share of a right angle for a shallower one: the closed
//! loop runs wide of a sharp turn and is still turning where the arc ends (with the lag of the
//! steering actuator), hardly so of a shallow one (the legs that enter a parking slot straight
//! aim 0.35 m inside and more). The simulation decides which shapes bring the car in straight; the tree keeps those. The leg
//! coasts at the tuning's `gate_speed` where the footprint just fits (the shortest lookahead,
//! the closest tracking), faster where there is room to spare. The node it starts from is one
//! of those nearest a point drawn across the axis before the passage, the one with the least
//! turning left unsettled at the passage, not the one that arrives soonest. The leg is
//! simulated and checked like any other and ends at rest; being slow and long, it may
//! simulate twice the horizon of an ordinary leg.

use super::*;
use crate::planner::gaps::{find_gaps, Gap};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};

mod fillet;
use fillet::Fillet;

/// The spacing of a gate leg's reference points along its arc, m: a chord of a 4 m circle
/// this long strays 2 mm from it.
const ARC_STEP: f64 = 0.25;

/// The least share of the tuning's `gate_inset` a try aims inside the axis (module doc).
const INSET_FLOOR: f64 = 0.75;

/// A straight part shorter than this (m) is none: the node is on the circle already.
const NO_STRAIGHT: f64 = 1e-6;

/// A node a gate leg may start from, with its turn onto the axis.
struct Candidate {
    /// The turning left to settle at the passage (smaller is better).
    unsettled: f64,
    node: u32,
    /// The node's position.
    at: [f64; 2],
    /// The length of the straight part from it to the circle, m.
    straight: f64,
    fillet: Fillet,
    /// Where the turn ends on (or just inside) the axis.
    entry: [f64; 2],
}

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
        // The full approach where it fits, a shorter one where a wall or an obstacle stands
        // closer before the passage, down to the car's front: the turn onto the axis must be
        // over before the front enters (the reference's arc does most of the settling). Every
        // shorter approach fits too: its line is part of the longest one's.
        let shortest = self.footprint.offset() + self.footprint.half_extents()[0];
        // Approaches a metre apart from `from` down to the shortest.
        let down_from = |from: f64| {
            (0..)
                .map(move |k| from - k as f64)
                .take_while(move |a| *a >= shortest)
        };
        let Some(longest) = down_from(approach).find(|a| {
            let e = gap.along(dir, -(a + half));
            stats.probes += 1;
            checker.bounds().contains(e[0], e[1])
                && checker.static_valid(&self.footprint.at(e[0], e[1], heading))
                && self.line_clear(e, gap.along(dir, -half), checker, stats)
        }) else {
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
        // back), each with each approach that lies ahead of it, and the reference's turn onto
        // the axis from there (`fillet.rs`). Best first by how much turning the steering law
        // still has to settle when the car reaches the passage: the node's own turn toward the
        // arc as it has decayed on the way (pure pursuit settles by about e per lookahead
        // travelled), and the arc's (the loop runs wide of an arc and straightens early, the
        // more the longer the arc, up to about a lookahead of it), decayed again over the
        // approach.
        let r_min = self.min_turn_radius;
        // The turn's shape is drawn afresh each try (module doc): its radius, and how far
        // inside the axis it aims to make up for the loop running wide of a sharp turn.
        let radius = (1.0 + (self.tuning.gate_turn - 1.0) * self.rng.uniform()) * r_min;
        let inset =
            self.tuning.gate_inset * (INSET_FLOOR + (1.0 - INSET_FLOOR) * self.rng.uniform());
        let approaches: Vec<f64> = down_from(longest).collect();
        let mut scored: Vec<Candidate> = Vec::new();
        // The candidates are the nodes nearest a point drawn across the axis at the deepest
        // entry, up to two turning diameters to either side: a turn onto the axis can start
        // from either side, and the nodes nearest the entry itself are soon those of legs
        // that failed at the passage's mouth.
        let deepest = gap.along(dir, -(longest + half));
        let sideways = 2.0 * radius * (2.0 * self.rng.uniform() - 1.0);
        for b in self.tree.nearest_briefs(
            [
                deepest[0] - sideways * dir[1],
                deepest[1] + sideways * dir[0],
            ],
            self.tuning.wide_candidates,
        ) {
            let behind = -gap.coordinates([b.x, b.y], dir).0 - half - self.tuning.min_leg;
            if b.ticks + self.tuning.min_leg_ticks > self.tuning.max_tree_ticks
                || self.gates_tried.contains(&(b.id, k))
            {
                continue;
            }
            for &a in approaches.iter().filter(|a| **a <= behind) {
                let on_axis = gap.along(dir, -(a + half));
                // No leg from a node this far can be short enough: the leg is at least the
                // distance to its entry, which lies within the inset of `on_axis`. Skipping it
                // before the two fillets' trigonometry changes nothing that is chosen.
                if (on_axis[0] - b.x).hypot(on_axis[1] - b.y) - inset > self.max_leg {
                    continue;
                }
                let Some(fillet) = Fillet::onto([b.x, b.y], on_axis, dir, radius) else {
                    continue;
                };
                // Aimed inside by the inset times the square of the share of a right angle the
                // turn sweeps (module doc).
                let aim = inset * (fillet.sweep / FRAC_PI_2).min(1.0).powi(2) * fillet.side;
                let entry = [on_axis[0] - aim * dir[1], on_axis[1] + aim * dir[0]];
                let Some(fillet) = Fillet::onto([b.x, b.y], entry, dir, radius) else {
                    continue;
                };
                let (dx, dy) = (fillet.tangent[0] - b.x, fillet.tangent[1] - b.y);
                let straight = dx.hypot(dy);
                let length = straight + fillet.arc_length();
                if length < self.tuning.min_leg || length > self.max_leg {
                    continue;
                }
                let bearing = if straight > NO_STRAIGHT {
                    if b.turns_short_of(fillet.tangent, r_min) {
                        continue;
                    }
                    dy.atan2(dx)
                } else {
                    fillet.heading_at_tangent()
                };
                // An arc starting beside or behind the node is more than pure pursuit turns
                // through cleanly.
                let turn = vehicle::wrap_angle(bearing - b.theta).abs();
                if turn > FRAC_PI_2 {
                    continue;
                }
                let arc = 0.5 * fillet.sweep.min(lookahead / radius);
                let unsettled =
                    (arc + turn * (-straight / lookahead).exp()) * (-a / lookahead).exp();
                scored.push(Candidate {
                    unsettled,
                    node: b.id,
                    at: [b.x, b.y],
                    straight,
                    fillet,
                    entry,
                });
            }
        }
        scored.sort_by(|a, b| {
            a.unsettled
                .total_cmp(&b.unsettled)
                .then(a.node.cmp(&b.node))
        });
        let from = scored
            .iter()
            .find(|c| {
                stats.probes += 1;
                checker.static_valid(&self.footprint.at(c.entry[0], c.entry[1], heading))
                    && (c.straight <= NO_STRAIGHT
                        || self.line_clear(c.at, c.fillet.tangent, checker, stats))
                    && self.arc_clear(&c.fillet, checker, stats)
            })
            .map(|c| (c.node, c.fillet));
        // Either way the passage has had a try this cycle.
        if let Some(n) = self.gate_legs.get_mut(k) {
            *n += 1;
        }
        let Some((from, fillet)) = from else {
            let entry = gap.along(dir, -(longest + half));
            return self.grow_toward(entry, SampleKind::Gaussian, checker, stats);
        };
        self.gates_tried.insert((from, k));
        let start = &self.tree.nodes[from as usize];
        let mut points = vec![start.pos(), fillet.tangent];
        points.extend(fillet.arc_points(ARC_STEP));
        points.push(exit);
        let Ok(path) = RefPath::new(points) else {
            return false;
        };
        // A sharp turn into a passage with less than a metre to spare at the slow speed: the
        // shortest lookahead follows the arc closest.
        let speed = if fillet.sweep > FRAC_PI_4 && spare < 1.0 {
            speed.min(self.tuning.gate_speed)
        } else {
            speed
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

    /// Whether the footprint clears the statics along `fillet`'s arc, facing along it.
    fn arc_clear(
        &self,
        fillet: &Fillet,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        let mut prev = fillet.tangent;
        fillet.arc_points(self.tuning.line_step).all(|p| {
            let ok = self.line_clear(prev, p, checker, stats);
            prev = p;
            ok
        })
    }

    /// The car's length (its footprint's, grown by the clearance), m.
    fn car_length(&self) -> f64 {
        2.0 * self.footprint.half_extents()[0]
    }
}

#[cfg(test)]
mod tests {
    use crate::planner::tests::{builtin, planner_for, seeds_plan_within, start_of};
    use crate::planner::{ExtensionBudget, Knowledge};

    /// Plans for the only car of `name` from its start, the whole map known and the car
    /// standing, in cycles of the scenario's budget as the planner benchmark runs them, for
    /// seeds 1 to 4; each must find a path to the goal within `cycles` cycles, and its plan
    /// is checked independently of the planner.
    fn each_seed_plans_within(name: &str, cycles: usize) {
        seeds_plan_within(name, 1..=4, cycles);
    }

    #[test]
    fn a_door_of_one_point_one_car_widths_is_crossed_within_a_few_cycles() {
        // The wall spans the map from wall to wall but for the door, so a path to the goal is a
        // path through it. Without gate legs the tree presses against the wall: in the
        // benchmark, one seed in twenty found the door within a second.
        each_seed_plans_within("narrow_gap_110", CYCLES);
    }

    #[test]
    fn a_parking_slot_off_an_aisle_is_entered_within_a_few_cycles() {
        // A quarter turn into a slot a car and a half wide from an aisle that leaves no room
        // for a straight run-up. With a corner in the reference instead of an arc, aimed at the
        // axis instead of inside it, the benchmark's median seed needed half a second, some
        // thirty cycles.
        each_seed_plans_within("narrow_parking", CYCLES);
    }

    #[test]
    fn into_the_parking_slot_twenty_seeds_of_twenty_plan_in_their_first_cycle() {
        // A quarter turn that aims far enough inside the axis comes into the slot straight, so
        // a first cycle of 200 extensions suffices; one that may aim on the axis mostly clips
        // the parked car's corner, still turning.
        seeds_plan_within("narrow_parking", 1..=20, 1);
    }

    /// Cycles the door and parking tests allow each seed (seeds 1 to 4 need three at most).
    const CYCLES: usize = 6;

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
