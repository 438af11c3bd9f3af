//! Steps 5 and 6 of a cycle: which end the plan goes to, and the plan along the tree to it.

use super::*;

impl ClRrt {
    /// Whether a node is a plan end that reaches the goal.
    pub(super) fn is_exact_end(&self, n: &Node) -> bool {
        if !(n.rest && n.park_ok) {
            return false;
        }
        if self.leave_on_goal {
            n.goal_entry.is_some()
        } else {
            self.in_goal(n.state.x, n.state.y)
        }
    }

    /// Picks the plan end (module doc, step 5), builds the plan and commits it; also says which
    /// path to the goal the plan follows, if any.
    pub(super) fn select_and_commit(
        &mut self,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> (PlannerStatus, Option<Plan>, Option<GoalPath>) {
        let cap = (PLAN_CAPACITY - 1) as u32;
        let root = self.tree.nodes[0].state;
        let g = [self.goal.x, self.goal.y];
        let dist_goal = |s: &PlanState| (s.x - g[0]).hypot(s.y - g[1]);
        // The root can be a plan end when it is at rest and stays clear where it stands.
        let root_rest = root.v <= ROOT_REST_SPEED && {
            stats.steps_checked += self.tuning.park_ticks as u64;
            park_clear(checker, &root, self.control_dt, &self.tuning)
        };
        {
            let r = &mut self.tree.nodes[0];
            r.rest = root_rest;
            r.park_ok = root_rest;
            if r.goal_entry.is_none() && self.goal.contains(root.x, root.y) {
                r.goal_entry = Some(root.t);
            }
        }
        // The stop branch of each node, if any, in one pass.
        let mut stop_of = vec![NONE; self.tree.nodes.len()];
        for (i, n) in self.tree.ends() {
            if n.is_stop && n.park_ok && n.ticks <= cap {
                if let Some(slot) = stop_of.get_mut(n.parent as usize) {
                    *slot = i;
                }
            }
        }

        let mut end = None;
        let mut goal_path = None;
        let guide_end = self.guide_end.take().filter(|&g| {
            let n = &self.tree.nodes[g as usize];
            n.rest && n.park_ok && n.ticks <= cap
        });
        if let Some(g) = guide_end {
            end = Some(g);
            self.commitment.goal_end = None;
            if self.is_exact_end(&self.tree.nodes[g as usize]) {
                goal_path = Some(self.goal_path(g));
                self.commitment.goal_end = Some(g);
            }
        } else if let Some(goal_end) = self.best_goal_end() {
            end = if self.tree.nodes[goal_end as usize].ticks <= cap {
                Some(goal_end)
            } else {
                self.stop_along(goal_end, cap, &stop_of, checker, stats)
            };
            if end.is_some() {
                goal_path = Some(self.goal_path(goal_end));
                self.commitment.goal_end = Some(goal_end);
            }
        }
        if end.is_none() {
            self.commitment.goal_end = None;
            end = self.best_partial_end(cap, checker, stats);
        }
        let Some(end) = end else {
            self.commitment.endpoint = None;
            return (PlannerStatus::Timeout, None, None);
        };
        let end_node = &self.tree.nodes[end as usize];
        let reaches_goal = self.is_exact_end(end_node);
        let status = if goal_path.is_some() {
            PlannerStatus::ExactSolution
        } else if dist_goal(&end_node.state) < dist_goal(&root) - self.tuning.progress {
            PlannerStatus::ApproximateSolution
        } else {
            PlannerStatus::Timeout
        };
        let chain = self.tree.path_to(end);
        let plan = self.plan_along(&chain, reaches_goal);
        let first_leg_new = chain
            .get(1)
            .is_none_or(|&c| self.tree.nodes[c as usize].leg != self.tree.nodes[0].leg);
        let memory = self.tree.nodes[0].memory.clone();
        self.commitment.endpoint = Some(end);
        self.commitment.commit(Committed {
            memory,
            plan: plan.clone(),
            chain: Some(chain),
            first_leg_new,
        });
        (status, Some(plan), goal_path)
    }

    /// When the path to `n` arrives in the goal region.
    pub(super) fn arrival(&self, n: &Node) -> f64 {
        if self.leave_on_goal {
            n.goal_entry.unwrap_or(n.state.t)
        } else {
            n.state.t
        }
    }

    /// How a goal end ranks, lower first: its arrival time and, for a car that parks there,
    /// the tuning's `centre_weight` seconds per metre from the goal point.
    pub(super) fn goal_rank(&self, n: &Node) -> f64 {
        if self.leave_on_goal {
            self.arrival(n)
        } else {
            let off = (n.state.x - self.goal.x).hypot(n.state.y - self.goal.y);
            self.arrival(n) + self.tuning.centre_weight * off
        }
    }

    /// The goal end of least rank ([`ClRrt::goal_rank`]) anywhere in the tree; the committed
    /// one unless the new best ranks clearly better (no dithering).
    pub(super) fn best_goal_end(&self) -> Option<u32> {
        let best = self
            .tree
            .ends()
            .filter(|(_, n)| self.is_exact_end(n))
            .map(|(i, n)| (self.goal_rank(n), i))
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let keep = self.commitment.goal_end.and_then(|p| {
            let n = self.tree.nodes.get(p as usize)?;
            (self.is_exact_end(n) && self.goal_rank(n) <= best.0 + self.tuning.keep_margin_time)
                .then_some(p)
        });
        Some(keep.unwrap_or(best.1))
    }

    /// A plan end on the way to `goal_end` when the whole path does not fit in one plan: the
    /// latest node with room for a stop branch that has a clear one (tried from the latest
    /// backwards, the tuning's `stop_tries` new tries at most), or a rest node on the path.
    pub(super) fn stop_along(
        &mut self,
        goal_end: u32,
        cap: u32,
        stop_of: &[u32],
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let chain = self.tree.path_to(goal_end);
        let mut tries = 0;
        // The root is not a stop on the way: holding there would stall on a known path.
        for &n in chain.iter().skip(1).rev() {
            let node = &self.tree.nodes[n as usize];
            if node.ticks + self.tuning.stop_reserve > cap && !(node.rest && node.ticks <= cap) {
                continue;
            }
            if node.rest && node.park_ok {
                return Some(n);
            }
            if let Some(&c) = stop_of.get(n as usize).filter(|&&c| c != NONE) {
                return Some(c);
            }
            // A braking node is already stopping along its own leg; no leg branches from it.
            if node.stop_tried || node.braking {
                continue;
            }
            if tries >= self.tuning.stop_tries {
                break;
            }
            tries += 1;
            if let Some(c) = self.stop_branch(n, checker, stats) {
                if self.tree.nodes[c as usize].ticks <= cap {
                    return Some(c);
                }
            }
        }
        None
    }

    /// The best safe end toward the goal when no goal path is known: among the rest nodes (and
    /// stop branches from the few moving nodes nearest the goal), the one nearest the goal that
    /// is not a dead end ([`ClRrt::escapable`]); the committed end unless the new one is clearly
    /// nearer (no dithering). With no escapable end among the best the root holds if it can,
    /// else the committed end if it is escapable, else no plan (so the car brakes), since
    /// driving into a dead end is worse than waiting.
    pub(super) fn best_partial_end(
        &mut self,
        cap: u32,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let root_t = self.tree.nodes[0].state.t;
        let g = [self.goal.x, self.goal.y];
        let v_max = self.v_max;
        let h = |n: &Node| {
            (n.state.x - g[0]).hypot(n.state.y - g[1]) + 0.01 * v_max * (n.state.t - root_t)
        };
        let mut ends: Vec<(f64, u32)> = self
            .tree
            .ends()
            .filter(|(_, n)| n.park_ok && n.ticks <= cap)
            .map(|(i, n)| (h(n), i))
            .collect();
        let best_rest = ends.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        // The few moving nodes nearest the goal that could still stop within the plan, best
        // first; squared distances keep this pass over every node cheap.
        let mut moving: Vec<(f64, u32)> = Vec::with_capacity(self.tuning.partial_stop_tries + 1);
        for (i, n) in self.tree.nodes.iter().enumerate() {
            if n.rest || n.braking || n.stop_tried || n.ticks + self.tuning.stop_reserve > cap {
                continue;
            }
            let (dx, dy) = (n.state.x - g[0], n.state.y - g[1]);
            let d2 = dx * dx + dy * dy;
            if moving.len() == self.tuning.partial_stop_tries
                && moving.last().is_some_and(|w| d2 >= w.0)
            {
                continue;
            }
            let at = moving.partition_point(|m| m.0 <= d2);
            moving.insert(at, (d2, i as u32));
            moving.truncate(self.tuning.partial_stop_tries);
        }
        for (_, n) in moving {
            if h(&self.tree.nodes[n as usize]) >= best_rest - self.tuning.keep_margin_dist {
                continue;
            }
            if let Some(c) = self.stop_branch(n, checker, stats) {
                let node = &self.tree.nodes[c as usize];
                if node.ticks <= cap {
                    ends.push((h(node), c));
                }
            }
        }
        ends.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut best = None;
        for &(hn, i) in ends.iter().take(self.tuning.escape_tries) {
            let s = self.tree.nodes[i as usize].state;
            if i == 0 || self.escapable(&s, checker, stats) {
                best = Some((hn, i));
                break;
            }
        }
        // No escapable end among the best: a car at rest that stays clear where it stands
        // holds; otherwise it drives on to its committed end if that still is one (the best
        // ends can all lie in a pocket ahead of it), and failing that commits nothing, so it
        // brakes (the node's no-safe-plan stop; a car already at rest stays), replanning every
        // cycle, rather than drive on to a dead end it could never leave.
        let (hb, b) = match best {
            Some(b) => b,
            None if ends.iter().any(|e| e.1 == 0) => return Some(0),
            None => {
                if let Some(p) = self.committed_rest_end(cap) {
                    let s = self.tree.nodes[p as usize].state;
                    if self.escapable(&s, checker, stats) {
                        return Some(p);
                    }
                }
                stats.dead_end = !ends.is_empty();
                return None;
            }
        };
        let keep = self
            .committed_rest_end(cap)
            .filter(|&p| p != b)
            .and_then(|p| {
                let n = &self.tree.nodes[p as usize];
                let close = h(n) <= hb + self.tuning.keep_margin_dist;
                (close && (p == 0 || self.escapable(&n.state, checker, stats))).then_some(p)
            });
        Some(keep.unwrap_or(b))
    }

    /// The committed end, while it still is a rest node clear to stand at within a plan's
    /// `cap` ticks: the end a plan may keep.
    pub(super) fn committed_rest_end(&self, cap: u32) -> Option<u32> {
        let p = self.commitment.endpoint?;
        let n = self.tree.nodes.get(p as usize)?;
        (n.rest && n.park_ok && n.ticks <= cap).then_some(p)
    }

    /// Whether a car at rest at `s` can drive on without reversing: straight ahead, or a
    /// quarter turn left or right on a circle a little wider than its tightest, is clear of the
    /// walls and static obstacles. A rest spot that fails all three is a dead end for a car
    /// that cannot reverse.
    pub(super) fn escapable(
        &self,
        s: &PlanState,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        let r = 1.2 * self.min_turn_radius;
        let (sin, cos) = s.theta.sin_cos();
        let clear = |x: f64, y: f64, theta: f64, stats: &mut CycleStats| {
            stats.probes += 1;
            checker.static_valid(&self.footprint.at(x, y, theta))
        };
        let steps = ((2.0 * r) / self.tuning.escape_step).ceil() as usize;
        let straight = (1..=steps).all(|k| {
            let d = k as f64 * self.tuning.escape_step;
            clear(s.x + d * cos, s.y + d * sin, s.theta, stats)
        });
        if straight {
            return true;
        }
        let arc_steps =
            ((std::f64::consts::FRAC_PI_2 * r) / self.tuning.escape_step).ceil() as usize;
        [1.0f64, -1.0].iter().any(|&side| {
            // Centre of the turn: r to the left (side 1) or right (side -1) of the rear axle.
            let (cx, cy) = (s.x - side * r * sin, s.y + side * r * cos);
            (1..=arc_steps).all(|k| {
                let phi = side * std::f64::consts::FRAC_PI_2 * k as f64 / arc_steps as f64;
                let heading = s.theta + phi;
                let (hs, hc) = heading.sin_cos();
                clear(cx + side * r * hs, cy - side * r * hc, heading, stats)
            })
        })
    }

    /// Length and duration of the path root -> `end`.
    pub(super) fn goal_path(&self, end: u32) -> GoalPath {
        let root = self.tree.nodes[0].state;
        let mut length = 0.0;
        let mut last = [root.x, root.y];
        for id in self.tree.path_to(end).into_iter().skip(1) {
            for p in self.tree.poses_of(&self.tree.nodes[id as usize]) {
                length += (p.x - last[0]).hypot(p.y - last[1]);
                last = [p.x, p.y];
            }
        }
        let n = &self.tree.nodes[end as usize];
        GoalPath {
            length,
            duration: self.arrival(n) - root.t,
            fits_one_plan: n.ticks <= (PLAN_CAPACITY - 1) as u32,
        }
    }

    /// The plan along `chain` (root first).
    pub(super) fn plan_along(&self, chain: &[u32], reaches_goal: bool) -> Plan {
        let nodes = &self.tree.nodes;
        let root = nodes[0].state;
        let mut trajectory = vec![root.point()];
        let mut steering = vec![root.delta];
        let mut legs: Vec<Leg> = Vec::new();
        let mut current = NONE;
        let mut steps = 0usize;
        for &id in chain.iter().skip(1) {
            let n = &nodes[id as usize];
            if n.leg != current {
                if let Some(leg) = self.tree.legs.get(current as usize) {
                    legs.push(Leg {
                        steps: Some(steps),
                        ..leg.clone()
                    });
                }
                current = n.leg;
                steps = 0;
            }
            steps += n.pose_count();
            for p in self.tree.poses_of(n) {
                trajectory.push(p.point());
                steering.push(p.delta);
            }
        }
        if let Some(leg) = self.tree.legs.get(current as usize) {
            legs.push(Leg {
                steps: None,
                ..leg.clone()
            });
        }
        Plan {
            legs,
            trajectory,
            steering,
            reaches_goal,
        }
    }
}
