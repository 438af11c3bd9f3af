//! Real time under communication delay: how late the others' trajectories arrive, how far
//! ahead a new plan therefore starts, and a finished plan checked once more, before the car
//! drives it, against the trajectories that arrived while it was being planned.
//!
//! The coordination rules (SPEC 6) assume a new plan is heard at once: on one host the others
//! have it by the next tick, before it starts at the next planning tick. Across hosts it
//! arrives late, so two things happen here, after "Robust MADER: Decentralized Multiagent
//! Trajectory Planner Robust to Communication Delay in Dynamic Environments" (Kondo et al.,
//! 2023):
//!
//! - [`HearingDelay`] measures the age of every trajectory heard (the tick it arrives at less
//!   its first point's time, the tick it was published at) and a new plan starts that much
//!   later than the next planning tick, so that the others have heard it before the car drives
//!   it (what this agent hears late, it assumes the others hear late too). Until then the car
//!   drives what it published before, which the others have heard.
//! - [`DelayCheck`]: one that arrived during the cycle may already cut across the plan the
//!   cycle found. So when an outcome is applied, its plan is checked against every trajectory
//!   heard since the cycle started, of an agent that outranks this one (the ones it must give
//!   way to), over the outer safety horizon (the planner, had it known them, would have
//!   planned around them): a conflict there drops the plan as a late one is dropped (the car
//!   keeps its committed plan, and the next cycle plans with what arrived). A plan is never
//!   withdrawn once published: the others may already plan around it. (An emergency stop is
//!   driven at once: it brakes along the path the others know.)

use crate::coordination::{Motion, MARGIN_SLACK};
use ipc_types::{Trajectory, TrajectoryPoint};
use scenarios::{AgentSpec, CoordinationSettings, VehicleParams};
use std::collections::VecDeque;

/// How long the ages of [`HearingDelay`] are remembered, s: a link that was slow a moment ago
/// is taken to be slow still.
const HEARING_WINDOW: f64 = 3.0;

/// How late the other agents' trajectories arrive (module doc).
#[derive(Debug, Clone)]
pub(crate) struct HearingDelay {
    /// (tick heard at, age) of what was heard within [`HEARING_WINDOW`], oldest first.
    recent: VecDeque<(f64, f64)>,
    /// One control period, s: what one host's bus takes at most.
    control_dt: f64,
    /// The longest lead worth holding a plan back by, s (the stale timeout: a trajectory older
    /// than that makes its agent a standing obstacle anyway).
    cap: f64,
}

impl HearingDelay {
    /// An estimate for ticks of `control_dt` seconds, holding plans back by at most `cap`.
    pub(crate) fn new(control_dt: f64, cap: f64) -> Self {
        Self {
            recent: VecDeque::new(),
            control_dt,
            cap,
        }
    }

    /// Notes `trajectory`, heard by the tick at `now`: its age is `now` less its first point's
    /// time, the tick it was published at (clamped at 0: robots' time is one clock).
    pub(crate) fn heard(&mut self, now: f64, trajectory: &Trajectory) {
        let Some(first) = trajectory.valid_points().first() else {
            return;
        };
        let age = now - first.t;
        if !age.is_finite() {
            return;
        }
        while self
            .recent
            .front()
            .is_some_and(|&(at, _)| at < now - HEARING_WINDOW)
        {
            self.recent.pop_front();
        }
        self.recent.push_back((now, age.max(0.0)));
    }

    /// The oldest age heard within the window, s (0 with nothing heard).
    pub(crate) fn longest(&self) -> f64 {
        self.recent.iter().map(|&(_, age)| age).fold(0.0, f64::max)
    }

    /// How much later than the next planning tick a new plan starts: the longest age heard,
    /// up to the cap, when it is more than one host's bus takes (a control period and a half,
    /// as arrival is counted in ticks); 0 otherwise, so one host plans as it always has.
    pub(crate) fn lead(&self) -> f64 {
        let longest = self.longest();
        if longest > 1.5 * self.control_dt {
            longest.min(self.cap)
        } else {
            0.0
        }
    }
}

/// The check, with what it needs of the scenario.
#[derive(Debug, Clone)]
pub(crate) struct DelayCheck {
    id: u32,
    priority: u32,
    vehicle: VehicleParams,
    settings: CoordinationSettings,
}

/// A plan that the check refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LateConflict {
    /// The agent whose newer trajectory it conflicts with.
    pub other: u32,
    /// Seconds from the plan's start to the conflict.
    pub within: f64,
}

impl DelayCheck {
    /// The check for agent `spec` under `settings`.
    pub(crate) fn new(spec: &AgentSpec, settings: CoordinationSettings) -> Self {
        Self {
            id: spec.id,
            priority: spec.priority,
            vehicle: spec.vehicle,
            settings,
        }
    }

    /// The first conflict, within the outer safety horizon from `start`, between the plan
    /// `plan` and the newest trajectory in `arrived` of each agent that outranks this one
    /// (scripted, or of higher priority; cars that finished stand where the planner already
    /// knew them). A pair already within [`MARGIN_SLACK`] of the safety distance at `start` is
    /// left out: its margin is the residual-margin and unstick rules' (module doc of
    /// [`crate::coordination`]), which the planner applied and this side does not know.
    pub(crate) fn conflict(
        &self,
        plan: &[TrajectoryPoint],
        start: f64,
        arrived: &[Trajectory],
    ) -> Option<LateConflict> {
        let own = Motion::new(plan.to_vec(), &self.vehicle)?;
        let mut seen = Vec::new();
        let mut first: Option<LateConflict> = None;
        for t in arrived.iter().rev() {
            if t.agent == self.id || seen.contains(&t.agent) {
                continue;
            }
            seen.push(t.agent);
            let outranks = t.flags & Trajectory::SCRIPTED != 0 || t.priority < self.priority;
            if !outranks || t.flags & Trajectory::FINISHED != 0 {
                continue;
            }
            let published = VehicleParams {
                length: t.length,
                width: t.width,
                rear_overhang: t.rear_overhang.min(t.length),
                ..self.vehicle
            };
            let Some(other) = Motion::new(t.valid_points().to_vec(), &published) else {
                continue;
            };
            let safety = self.settings.safety_distance;
            if own.distance_at(&other, start) < safety + MARGIN_SLACK {
                continue;
            }
            if let Some(k) = own.first_conflict(&other, start, self.settings.outer_steps, safety) {
                let within = f64::from(k) * crate::coordination::SAFETY_STEP;
                if first.is_none_or(|f| within < f.within) {
                    first = Some(LateConflict {
                        other: t.agent,
                        within,
                    });
                }
            }
        }
        first
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight(y: f64, v: f64, from: f64, theta: f64, x0: f64) -> Vec<TrajectoryPoint> {
        (0..=100)
            .map(|i| {
                let t = from + i as f64 * 0.04;
                let d = v * (t - from);
                TrajectoryPoint {
                    t,
                    x: x0 + d * theta.cos(),
                    y: y + d * theta.sin(),
                    theta,
                    v,
                }
            })
            .collect()
    }

    fn trajectory(agent: u32, priority: u32, flags: u32, points: &[TrajectoryPoint]) -> Trajectory {
        let v = VehicleParams::default();
        let mut t = Trajectory {
            agent,
            priority,
            flags,
            length: v.length,
            width: v.width,
            rear_overhang: v.rear_overhang,
            ..Trajectory::default()
        };
        t.set_points(points);
        t
    }

    fn check(priority: u32) -> DelayCheck {
        DelayCheck {
            id: 2,
            priority,
            vehicle: VehicleParams::default(),
            settings: CoordinationSettings::default(),
        }
    }

    #[test]
    fn the_lead_is_the_oldest_age_heard_lately_and_nothing_on_one_host() {
        let dt = 0.04;
        let mut hearing = HearingDelay::new(dt, 0.5);
        assert_eq!(hearing.lead(), 0.0, "nothing heard");
        // On one host a trajectory published at a tick is heard by the next.
        for k in 0..50 {
            let now = 10.0 + f64::from(k) * dt;
            let from = straight(0.0, 1.0, now - dt, 0.0, 0.0);
            hearing.heard(now, &trajectory(1, 1, 0, &from));
        }
        assert!((hearing.longest() - dt).abs() < 1e-9);
        assert_eq!(hearing.lead(), 0.0, "one host's bus needs no lead");
        // Heard at `now`, published at `at`.
        let hear = |h: &mut HearingDelay, now: f64, at: f64| {
            h.heard(now, &trajectory(1, 1, 0, &straight(0.0, 1.0, at, 0.0, 0.0)));
        };
        // Across a slow link: 0.23 s once, then 0.1 s.
        hear(&mut hearing, 12.0, 11.77);
        hear(&mut hearing, 12.1, 12.0);
        assert!((hearing.lead() - 0.23).abs() < 1e-9, "{}", hearing.lead());
        // Remembered for the window, then forgotten.
        hear(&mut hearing, 14.9, 14.8);
        assert!((hearing.lead() - 0.23).abs() < 1e-9);
        hear(&mut hearing, 15.2, 15.1);
        assert!((hearing.lead() - 0.1).abs() < 1e-9, "{}", hearing.lead());
        // Never more than the cap (past it the stale rule takes over).
        hear(&mut hearing, 15.3, 14.3);
        assert_eq!(hearing.lead(), 0.5);
        // A trajectory from a clock ahead counts as heard at once; no points, not at all.
        let mut ahead = HearingDelay::new(dt, 0.5);
        ahead.heard(
            1.0,
            &trajectory(1, 1, 0, &straight(0.0, 1.0, 3.0, 0.0, 0.0)),
        );
        ahead.heard(1.0, &trajectory(1, 1, 0, &[]));
        assert_eq!(ahead.longest(), 0.0);
    }

    #[test]
    fn a_plan_crossing_a_newer_trajectory_of_a_higher_priority_agent_is_refused() {
        // Mine: east along y = 0 from x = 0. Theirs: newly heard, north along x = 6 through
        // the same point at the same time, 1.5 s from now.
        let mine = straight(0.0, 4.0, 10.0, 0.0, 0.0);
        let north = std::f64::consts::FRAC_PI_2;
        let crossing: Vec<TrajectoryPoint> = straight(0.0, 4.0, 10.0, north, 0.0)
            .into_iter()
            .map(|mut p| {
                p.x += 6.0;
                p.y -= 6.0;
                p
            })
            .collect();
        let heard = [trajectory(1, 1, 0, &crossing)];
        let c = check(2).conflict(&mine, 10.0, &heard).expect("a conflict");
        assert_eq!(c.other, 1);
        assert!(
            c.within > 0.0 && c.within < 1.5,
            "not at once, before they meet: {c:?}"
        );
        // The same from a lower-priority agent: its rules are its own to keep.
        assert_eq!(check(0).conflict(&mine, 10.0, &heard), None);
        // Or one that has finished.
        let finished = [trajectory(1, 1, Trajectory::FINISHED, &crossing)];
        assert_eq!(check(2).conflict(&mine, 10.0, &finished), None);
    }

    #[test]
    fn a_pair_already_near_the_safety_distance_is_left_to_the_planners_margins() {
        // Theirs stands ahead in this lane, a footprint gap of 1.5 m away.
        let mine = straight(0.0, 1.0, 10.0, 0.0, 0.0);
        let ahead = VehicleParams::default().length + 1.5;
        let standing = straight(0.0, 0.0, 10.0, 0.0, ahead);
        let heard = [trajectory(1, 1, 0, &standing)];
        assert_eq!(check(2).conflict(&mine, 10.0, &heard), None);
    }

    #[test]
    fn only_each_agents_newest_trajectory_counts_and_a_parallel_one_is_no_conflict() {
        let mine = straight(0.0, 4.0, 10.0, 0.0, 0.0);
        let beside = straight(6.0, 4.0, 10.0, 0.0, 0.0);
        // Head-on in this car's lane, from 20 m ahead: closing at 8 m/s.
        let across = straight(0.0, 4.0, 10.0, std::f64::consts::PI, 20.0);
        // It first announced a plan into this car's lane, then one that stays beside it.
        let heard = [trajectory(1, 1, 0, &across), trajectory(1, 1, 0, &beside)];
        assert_eq!(check(2).conflict(&mine, 10.0, &heard), None);
        let heard = [trajectory(1, 1, 0, &beside), trajectory(1, 1, 0, &across)];
        assert!(check(2).conflict(&mine, 10.0, &heard).is_some());
        // A scripted car outranks everyone.
        let scripted = [trajectory(3, 9, Trajectory::SCRIPTED, &across)];
        assert!(check(2).conflict(&mine, 10.0, &scripted).is_some());
    }
}
