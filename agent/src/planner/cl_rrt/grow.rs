//! Steps 3 and 4 of a cycle: the guides, the direct chain, and the sampled extensions (which
//! node extends toward a sample).

use super::*;

/// How many times the usual wide ring a goal sample asks when no node of that ring can stop at
/// the goal ([`ClRrt::farther_for_goal`]).
const GOAL_RING_GROWTH: usize = 4;

/// A node that may extend toward a sample, with its score (estimated arrival time there).
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    score: f64,
    pub(super) id: u32,
    /// The node's rear-axle position.
    pub(super) pos: [f64; 2],
}

/// The tree's node nearest the goal, not braking (the sampler's frontier), kept up to date as
/// nodes are added during one cycle's growth.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frontier {
    pub(super) id: u32,
    d2: f64,
}

impl Frontier {
    /// The frontier of `tree` (its root while nothing else is nearer).
    pub(super) fn of(tree: &Tree, goal: &Goal) -> Self {
        // Braking nodes are not indexed, so the nearest one is not braking.
        let id = tree
            .nearest([goal.x, goal.y], 1)
            .first()
            .copied()
            .unwrap_or(0);
        let d2 = tree
            .nodes
            .get(id as usize)
            .map_or(f64::INFINITY, |n| Self::d2(n, goal));
        Self { id, d2 }
    }

    /// Squared distance of a node from the goal point.
    fn d2(n: &Node, goal: &Goal) -> f64 {
        (n.state.x - goal.x).powi(2) + (n.state.y - goal.y).powi(2)
    }

    /// Takes the nearer of itself and the nodes from `first_new` on.
    pub(super) fn offer(&mut self, tree: &Tree, first_new: usize, goal: &Goal) {
        for (i, n) in tree.nodes.iter().enumerate().skip(first_new) {
            let d2 = Self::d2(n, goal);
            if !n.braking && d2 < self.d2 {
                *self = Self { id: i as u32, d2 };
            }
        }
    }
}

impl ClRrt {
    /// The direct chain (step 3): legs from the root straight at the goal, each as long as a
    /// leg may be and each from the last node of the one before that is not braking yet, so
    /// the car would drive the straight line without slowing down, until one comes to rest in
    /// the goal region or is cut short. In the open this is the straight path random samples
    /// only approximate; among obstacles it ends at the first one, cheaply. Returns the legs
    /// simulated.
    pub(super) fn direct_chain(
        &mut self,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> u32 {
        let goal = [self.goal.x, self.goal.y];
        let mut from = 0u32;
        let mut legs = 0;
        for _ in 0..self.tuning.direct_legs {
            let Some(n) = self.tree.nodes.get(from as usize) else {
                break;
            };
            if n.ticks + self.tuning.min_leg_ticks > self.tuning.max_tree_ticks {
                break;
            }
            let first_new = self.tree.nodes.len();
            if !self.extend(from, goal, checker, stats) {
                break;
            }
            legs += 1;
            let new = first_new as u32..self.tree.nodes.len() as u32;
            let nodes = &self.tree.nodes;
            // Cut short (by a collision or the horizon): no rest node at its end.
            let Some(end) = new.clone().last().filter(|&e| nodes[e as usize].rest) else {
                break;
            };
            if self.is_exact_end(&nodes[end as usize]) {
                break;
            }
            match new
                .rev()
                .find(|&i| !nodes[i as usize].braking && !nodes[i as usize].rest)
            {
                Some(next) => from = next,
                None => break,
            }
        }
        legs
    }

    /// Guide `k`'s leg from the root (step 3); its rest node if it comes to rest clear.
    pub(super) fn guide_leg(
        &mut self,
        k: usize,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let guide = self.guides.get(k)?;
        let root = self.tree.nodes[0].state;
        let mut points = Vec::with_capacity(guide.path.len() + 1);
        points.push([root.x, root.y]);
        points.extend_from_slice(&guide.path);
        let path = RefPath::new(points).ok()?;
        let profile = self
            .propagator
            .profile_capped(path.length(), root.v, guide.speed);
        let leg = Leg {
            path,
            profile,
            steps: None,
            full_brake: false,
        };
        self.run_leg(0, leg, false, self.horizon_ticks, checker, stats)
    }

    /// One extension toward `target`: the best of the nearest nodes by the heuristic of the
    /// module doc, then a leg from it.
    pub(super) fn grow_toward(
        &mut self,
        target: [f64; 2],
        kind: SampleKind,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        if !checker.bounds().contains(target[0], target[1])
            || self.tree.poses.len() >= self.tuning.max_poses
        {
            return false;
        }
        if kind == SampleKind::Goal {
            // A follower free to its slot samples the goal disc thousands of times a cycle.
            let (centre, radius) = self.sampler.goal_disc();
            self.tree.focus_on(centre, radius, self.tuning.min_leg);
            // Most of them land where the tree is thickest: with that many nodes nearer than
            // the shortest leg, every node of both rings is too near to leave from, and the
            // sample gives no leg (what `candidates` below would find, at a fraction of the cost).
            if self
                .tree
                .crowded(target, self.tuning.min_leg, self.tuning.wide_candidates)
            {
                return false;
            }
        }
        // One query for both rings: the nearest the tuning's `nearest_candidates` are the first of the
        // the tuning's `wide_candidates` nearest (ties by id either way), and most samples in a grown tree
        // need the wide ring, so asking twice cost a second query for most of them.
        let ring = self
            .tree
            .nearest_briefs(target, self.tuning.wide_candidates);
        let (near, far) = ring.split_at(ring.len().min(self.tuning.nearest_candidates));
        let scored = self.candidates(target, kind, near);
        // The best candidate whose straight reference is clear of static obstacles (a leg that
        // follows a clear line usually survives). When none of the nearest has one (a target
        // behind a wall, say), the wider ring is probed next: the nearest nodes then are the
        // ones pressed against the obstacle, and extending them only adds more nodes there.
        let clear = self
            .first_clear(&scored, target, checker, stats)
            .or_else(|| {
                self.first_clear(&self.candidates(target, kind, far), target, checker, stats)
            });
        // Failing that the best one, whose leg still adds its collision-free start to the tree.
        let mut from = clear.or(scored.first().map(|c| c.id));
        // Only until the first path to the goal: the case the wider ring is for, a first tree
        // grown thick about a goal it crossed at speed. Later, among other cars, a tree that lost
        // its path is refined from the nodes near the goal, not by legs from far back.
        if from.is_none()
            && kind == SampleKind::Goal
            && !self.found_goal_path
            && ring.len() == self.tuning.wide_candidates
        {
            from = self.farther_for_goal(target, checker, stats);
        }
        let Some(from) = from else {
            return false;
        };
        if kind == SampleKind::Goal {
            self.tree.nodes[from as usize].goal_tried = true;
        }
        self.extend(from, target, checker, stats)
    }

    /// For a goal sample whose rings hold no node that could stop there, until the first path
    /// to the goal: legs that crossed the goal at speed leave the nodes nearest it too near
    /// to brake in, and every goal sample would then be lost while the tree grows thick about
    /// the goal. The next [`GOAL_RING_GROWTH`] times as many nodes are asked, the nearest that
    /// can stop there first, and the first whose straight line is clear taken.
    fn farther_for_goal(
        &self,
        target: [f64; 2],
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let wide = self.tuning.wide_candidates;
        let ring = self.tree.nearest_briefs(target, GOAL_RING_GROWTH * wide);
        let beyond = ring.get(wide..)?;
        let scored = self.candidates(target, SampleKind::Goal, beyond);
        self.first_clear(&scored, target, checker, stats)
    }

    /// Those of the nodes `near` that may extend toward `target`, with their scores (estimated
    /// arrival time at the target: the node's time plus a turn toward it and the straight
    /// after it, speeding up from the node's speed), best first. Indexed nodes are never
    /// braking ones.
    pub(super) fn candidates(
        &self,
        target: [f64; 2],
        kind: SampleKind,
        near: &[&Brief],
    ) -> Vec<Candidate> {
        let root_t = self.tree.nodes[0].state.t;
        let r_min = self.min_turn_radius;
        let mut scored: Vec<Candidate> = Vec::with_capacity(near.len());
        for n in near {
            if n.ticks + self.tuning.min_leg_ticks > self.tuning.max_tree_ticks {
                continue;
            }
            let (dx, dy) = (target[0] - n.x, target[1] - n.y);
            // sqrt, not hypot: this runs for every candidate of every sample.
            let d = (dx * dx + dy * dy).sqrt();
            if d < self.tuning.min_leg {
                continue;
            }
            if n.turns_short_of(target, r_min) {
                continue;
            }
            // A goal leg shorter than the braking distance overshoots the goal.
            if kind == SampleKind::Goal && d < self.propagator.braking_length(n.v) {
                continue;
            }
            let alpha = vehicle::wrap_angle(dy.atan2(dx) - n.theta).abs();
            let score = (n.t - root_t) + self.travel_time(d + r_min * alpha, n.v);
            scored.push(Candidate {
                score,
                id: n.id,
                pos: [n.x, n.y],
            });
        }
        scored.sort_by(|a, b| a.score.total_cmp(&b.score));
        scored
    }

    /// The first of `scored` whose straight reference to `target` is clear of static
    /// obstacles.
    pub(super) fn first_clear(
        &self,
        scored: &[Candidate],
        target: [f64; 2],
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        // The position from the candidate, not the node: a node is several hundred bytes, and
        // reading it here was a cache miss per candidate.
        scored
            .iter()
            .find(|c| self.line_clear(c.pos, self.pulled_in(c.pos, target), checker, stats))
            .map(|c| c.id)
    }

    /// `target`, pulled in toward `origin` to at most the longest leg.
    pub(super) fn pulled_in(&self, origin: [f64; 2], target: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (target[0] - origin[0], target[1] - origin[1]);
        // Plainly within the longest leg (by a margin far beyond `hypot`'s rounding), the
        // target stays, without the `hypot`; the answer is the one below.
        if dx * dx + dy * dy < self.max_leg * self.max_leg * (1.0 - 1e-9) {
            return [origin[0] + dx, origin[1] + dy];
        }
        let d = dx.hypot(dy);
        let scale = if d > self.max_leg {
            self.max_leg / d
        } else {
            1.0
        };
        [origin[0] + dx * scale, origin[1] + dy * scale]
    }

    /// Whether the car's footprint, slid along the straight line `from -> to` (every
    /// the tuning's `line_step` metres, facing along it), stays clear of the walls and static obstacles.
    pub(super) fn line_clear(
        &self,
        from: [f64; 2],
        to: [f64; 2],
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let d = dx.hypot(dy);
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let heading = dy.atan2(dx);
        let n = (d / self.tuning.line_step).ceil() as usize;
        (1..=n).all(|k| {
            stats.probes += 1;
            let f = k as f64 / n as f64;
            checker.static_valid(
                &self
                    .footprint
                    .at(from[0] + f * dx, from[1] + f * dy, heading),
            )
        })
    }

    /// A lower estimate of the time to drive `d` metres from speed `v`: accelerating at the
    /// profile's rate up to `v_max`, then at `v_max`.
    pub(super) fn travel_time(&self, d: f64, v: f64) -> f64 {
        let (v_max, a) = (self.v_max.max(0.1), self.propagator.accel().max(0.1));
        let v = v.clamp(0.0, v_max);
        let ramp = (v_max * v_max - v * v) / (2.0 * a);
        if d <= ramp {
            ((v * v + 2.0 * a * d).sqrt() - v) / a
        } else {
            (v_max - v) / a + (d - ramp) / v_max
        }
    }

    /// Among the nodes nearest the goal, the one that would reach it soonest by a direct leg
    /// (estimated) and has not tried yet.
    pub(super) fn goal_connection_candidate(&self) -> Option<u32> {
        let g = [self.goal.x, self.goal.y];
        let root_t = self.tree.nodes[0].state.t;
        self.tree
            .nearest(g, self.tuning.goal_candidates)
            .into_iter()
            .filter_map(|i| self.tree.nodes.get(i as usize).map(|n| (i, n)))
            .filter(|(_, n)| {
                !n.goal_tried
                    && !n.braking
                    && n.ticks + self.tuning.min_leg_ticks <= self.tuning.max_tree_ticks
            })
            .filter_map(|(i, n)| {
                let (dx, dy) = (g[0] - n.state.x, g[1] - n.state.y);
                let d = dx.hypot(dy);
                let alpha = vehicle::wrap_angle(dy.atan2(dx) - n.state.theta).abs();
                let usable = d
                    >= self
                        .tuning
                        .min_leg
                        .max(self.propagator.braking_length(n.state.v));
                usable.then(|| {
                    let time = self.travel_time(d + self.min_turn_radius * alpha, n.state.v);
                    (n.state.t - root_t + time, i)
                })
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, i)| i)
    }
}
