//! A leg simulated from a node: the closed loop run tick by tick and checked, the tree nodes
//! it leaves, the stop branches.

use super::*;

impl ClRrt {
    /// Simulates a leg from node `from` toward `target` (pulled in to the longest leg), keeping
    /// a node every the tuning's `node_spacing_ticks` ticks and a rest node where the car stops; stops at
    /// the first colliding tick (keeping what came before it) or at the horizon.
    pub(super) fn extend(
        &mut self,
        from: u32,
        target: [f64; 2],
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> bool {
        let Some(start) = self.tree.nodes.get(from as usize) else {
            return false;
        };
        let origin = start.pos();
        let (dx, dy) = (target[0] - origin[0], target[1] - origin[1]);
        let d = dx.hypot(dy);
        if d.is_nan() || d < self.tuning.min_leg {
            return false;
        }
        let target = self.pulled_in(origin, target);
        // A car cannot come to rest at a target its footprint does not fit at.
        stats.probes += 1;
        if !checker.static_valid(&self.footprint.at(target[0], target[1], dy.atan2(dx))) {
            return false;
        }
        let Some(leg) = self.propagator.leg_to(origin, target, start.state.v) else {
            return false;
        };
        self.run_leg(from, leg, false, self.horizon_ticks, checker, stats);
        true
    }

    /// Simulates `leg` from node `from` as a new leg (module doc, step 3) for at most `horizon`
    /// ticks; returns the rest node it ends in when it ends at rest, clear for parking.
    pub(super) fn run_leg(
        &mut self,
        from: u32,
        leg: Leg,
        is_stop: bool,
        horizon: usize,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let start = self.tree.nodes.get(from as usize)?;
        let mut rollout = self.propagator.rollout(&start.memory, &leg, true);
        let profile = leg.profile;
        let leg_id = self.tree.legs.len() as u32;
        self.tree.legs.push(leg);

        let dt = self.control_dt;
        let goal = self.goal;
        let mut parent = from;
        let mut parent_ticks = start.ticks;
        let mut parent_entry = start.goal_entry;
        let t0 = start.state.t;
        let mut ticks = 0usize;
        let mut created = 0usize;
        loop {
            let chunk_start = self.tree.poses.len();
            let (mut hit, mut rest, mut braking) = (false, false, false);
            let poses = &mut self.tree.poses;
            let ran = rollout.run(self.tuning.node_spacing_ticks, |s, step| {
                ticks += 1;
                braking = step.progress.s >= profile.brake_start();
                let p = PlanState::from_car(s, t0 + ticks as f64 * dt);
                poses.push(p);
                if !checker.pose_valid(p.x, p.y, p.theta, p.t) {
                    hit = true;
                    return false;
                }
                if at_rest(s, step, &profile) {
                    rest = true;
                    return false;
                }
                ticks < horizon
            });
            stats.steps_simulated += ran as u64;
            stats.steps_checked += ran as u64;
            if hit {
                self.tree.poses.truncate(chunk_start);
                break;
            }
            let end = self.tree.poses.len();
            if end == chunk_start {
                break;
            }
            let state = self.tree.poses[end - 1];
            let entry = parent_entry.or_else(|| {
                self.tree.poses[chunk_start..end]
                    .iter()
                    .find(|p| goal.contains(p.x, p.y))
                    .map(|p| p.t)
            });
            let park_ok = rest && {
                stats.steps_checked += self.tuning.park_ticks as u64;
                park_clear(checker, &state, dt, &self.tuning)
            };
            let node = Node {
                parent,
                leg: leg_id,
                poses: (chunk_start as u32, end as u32),
                state,
                memory: rollout.memory(),
                ticks: parent_ticks + (end - chunk_start) as u32,
                rest,
                park_ok,
                goal_entry: entry,
                goal_tried: false,
                stop_tried: false,
                is_stop,
                braking: braking && !rest,
            };
            let node_ticks = node.ticks;
            let exact = self.is_exact_end(&node);
            parent = self.tree.push(node);
            created += 1;
            self.solved |= exact;
            self.found_goal_path |= exact;
            parent_ticks = node_ticks;
            parent_entry = entry;
            if rest {
                return park_ok.then_some(parent);
            }
            if ticks >= horizon || node_ticks > self.tuning.max_tree_ticks {
                break;
            }
        }
        if created == 0 {
            // Nothing uses the leg: give its slot back.
            self.tree.legs.pop();
        }
        None
    }

    /// A stop branch from node `from`: straight ahead along its heading, braking to rest over
    /// the comfortable braking distance (SPEC 4's fit) after `t_min` of coasting; returns the
    /// rest node if it is clear. A node is tried once.
    pub(super) fn stop_branch(
        &mut self,
        from: u32,
        checker: &impl StateValidityChecker,
        stats: &mut CycleStats,
    ) -> Option<u32> {
        let n = self.tree.nodes.get_mut(from as usize)?;
        if n.stop_tried {
            return None;
        }
        n.stop_tried = true;
        let s = n.state;
        let d = self.propagator.stop_distance(s.v);
        let (sin, cos) = s.theta.sin_cos();
        let leg = self
            .propagator
            .leg_to([s.x, s.y], [s.x + d * cos, s.y + d * sin], s.v)?;
        self.run_leg(from, leg, true, self.horizon_ticks, checker, stats)
    }
}

/// Whether a car at rest at `s` stays clear of moving things for the tuning's `park_ticks` ticks, and of
/// the other agents for as long as their trajectories are known (checked every
/// the tuning's `late_park_step` s after the first second): a car waiting where a higher-priority car will
/// pass later would only be found in the way when it is too late to move.
pub(super) fn park_clear(
    checker: &impl StateValidityChecker,
    s: &PlanState,
    dt: f64,
    tuning: &Tuning,
) -> bool {
    if !checker.has_time_dependence() {
        return true;
    }
    let fp = checker.footprint().at(s.x, s.y, s.theta);
    if !(1..=tuning.park_ticks).all(|j| checker.dynamic_valid(&fp, s.t + j as f64 * dt)) {
        return false;
    }
    let Some(end) = checker.others_horizon() else {
        return true;
    };
    let mut t = s.t + tuning.park_ticks as f64 * dt;
    while t < end {
        t = (t + tuning.late_park_step).min(end);
        if !checker.others_valid(&fp, t) {
            return false;
        }
    }
    true
}
