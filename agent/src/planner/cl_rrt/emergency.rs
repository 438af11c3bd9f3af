//! The emergency stop (SPEC 6): full braking along the path being driven.

use super::*;

impl ClRrt {
    /// The plan that brakes fully along the committed path from `from` (SPEC 6 emergency stop),
    /// recorded as the committed plan so the next cycle roots on it.
    ///
    /// `controllers` is what the car's controllers hold now (the executor's): the prediction
    /// starts from them when `from` is not exactly a tick of the committed plan (a measured state
    /// off the prediction). Fresh controllers there would predict a different speed from the one
    /// the car then drives, and every plan rooted on this one would inherit the difference.
    pub fn emergency_stop_plan(
        &mut self,
        from: PlanState,
        controllers: Option<&ControllerMemory>,
    ) -> Plan {
        let memory = self.memory_at(&from).unwrap_or_else(|| match controllers {
            Some(c) => self.propagator.memory_with(&from, c),
            None => self.propagator.fresh_memory(&from),
        });
        let plan = self.emergency_plan(&from, &memory);
        self.commitment.commit(Committed {
            memory,
            plan: plan.clone(),
            chain: None,
            first_leg_new: true,
        });
        plan
    }

    /// Full braking from `from` along the leg being driven at `from.t` (or straight ahead when
    /// no committed plan covers that time).
    pub(super) fn emergency_plan(&self, from: &PlanState, from_memory: &NodeMemory) -> Plan {
        let dt = self.control_dt;
        let path = self
            .commitment
            .newest_first()
            .find_map(|c| {
                let start = c.plan.start_time()?;
                if from.t + ROOT_TIME_TOLERANCE < start {
                    return None;
                }
                let k = ((from.t - start) / dt).round().max(0.0) as usize;
                // Along the committed trajectory itself, the swept path that was checked: a car
                // braking on the leg's reference line instead tracks that line more tightly
                // than the faster plan did and can cut into what the plan went round.
                let ahead: Vec<[f64; 2]> = std::iter::once([from.x, from.y])
                    .chain(
                        c.plan
                            .trajectory
                            .iter()
                            .skip(k + 1)
                            .step_by(self.tuning.brake_path_step)
                            .map(|p| [p.x, p.y]),
                    )
                    .collect();
                RefPath::new(ahead)
                    .ok()
                    .filter(|p| p.length() >= self.tuning.min_brake_path)
                    .or_else(|| leg_at(&c.plan.legs, k).map(|l| l.path.clone()))
            })
            .or_else(|| {
                let (s, c) = from.theta.sin_cos();
                RefPath::new(vec![[from.x, from.y], [from.x + c, from.y + s]]).ok()
            });
        let mut trajectory = vec![from.point()];
        let mut steering = vec![from.delta];
        let mut legs = Vec::new();
        if let Some(path) = path {
            let leg = self.propagator.brake_leg(path);
            let mut out = Vec::new();
            self.propagator.propagate_into(
                from_memory,
                &leg,
                true,
                from.t,
                PLAN_CAPACITY - 1,
                &mut out,
            );
            for p in &out {
                trajectory.push(p.point());
                steering.push(p.delta);
            }
            legs.push(leg);
        }
        if let Some(last) = trajectory.last_mut() {
            // At rest even if the capacity ran out first (it cannot at full braking).
            last.v = 0.0;
        }
        let reaches_goal = trajectory.last().is_some_and(|p| self.in_goal(p.x, p.y));
        Plan {
            legs,
            trajectory,
            steering,
            reaches_goal: reaches_goal && !self.leave_on_goal,
        }
    }
}

/// The leg on which tick `k` of a plan is driven (the last leg past the end).
pub(super) fn leg_at(legs: &[Leg], k: usize) -> Option<&Leg> {
    let mut left = k;
    for leg in legs {
        match leg.steps {
            Some(n) if left >= n => left -= n,
            _ => return Some(leg),
        }
    }
    legs.last()
}
