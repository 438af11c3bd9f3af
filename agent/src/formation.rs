//! A formation follower's rules (SPEC 7): each cycle its target is its slot, which turns with
//! the leader's heading; the slot itself is the sample when the straight way there is free; its
//! speed rises with its distance behind the slot and falls as it closes in.
//!
//! The follower still plans its own CL-RRT tree in its own process, under the coordination
//! rules (it plans around the leader and every higher-priority agent), so it deforms the shape
//! to pass obstacles and re-forms after. Its plan, like every plan, ends at rest, so it aims at
//! where its slot will be a little ahead in time, along the leader's published trajectory (held
//! at its end): further ahead the more it lags, so lagging makes it reach out, and once the
//! leader stands at its goal the target is the final slot.

use crate::coordination::Motion;
use scenarios::formation::slot_position;
use scenarios::{Goal, Scenario};

/// Seconds ahead of now at which a follower in its slot aims (where the slot will be then).
pub const LEAD_TIME: f64 = 3.0;

/// Extra seconds of aim per metre the follower is behind its slot.
pub const LEAD_PER_METRE: f64 = 1.0;

/// Bounds of the aim, s.
pub const LEAD_RANGE: [f64; 2] = [1.5, 10.0];

/// Speed rule gain: m/s of extra speed cap per metre behind the slot (less when ahead).
pub const CATCH_UP_GAIN: f64 = 0.5;

/// The speed cap never falls below this, m/s (a follower ahead of its slot still moves on).
pub const MIN_SPEED_CAP: f64 = 0.8;

/// One follower's role.
#[derive(Debug, Clone, PartialEq)]
pub struct Follower {
    leader: u32,
    slot: [f64; 2],
    goal_radius: f64,
    v_max: f64,
}

/// What a follower aims at this cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerTarget {
    /// The planner's goal: where the slot will be, with the follower's goal radius.
    pub goal: Goal,
    /// The speed cap for new legs (`None` once the leader has finished).
    pub speed_limit: Option<f64>,
    /// Where the slot is now.
    pub slot_now: [f64; 2],
    /// Metres behind the slot along the leader's heading (negative: ahead).
    pub behind: f64,
}

impl Follower {
    /// Agent `id`'s role in the scenario's formation, if it follows.
    pub fn from_scenario(scenario: &Scenario, id: u32) -> Option<Self> {
        let f = scenario.formation.as_ref()?;
        let slot = f.slot_of(id)?;
        let spec = scenario.agent(id)?;
        Some(Self {
            leader: f.leader,
            slot,
            goal_radius: spec.goal.radius,
            v_max: spec.vehicle.max_speed,
        })
    }

    /// The leader it follows.
    pub fn leader(&self) -> u32 {
        self.leader
    }

    /// Its target at `now`, given the leader's published motion (and whether the leader has
    /// finished) and its own pose `me` (rear axle x, y, heading).
    pub fn target(
        &self,
        leader: &Motion,
        leader_finished: bool,
        me: [f64; 3],
        now: f64,
    ) -> FollowerTarget {
        let pose = leader.pose_at(now);
        let slot_now = slot_position(pose, self.slot);
        let (s, c) = pose[2].sin_cos();
        let behind = (slot_now[0] - me[0]) * c + (slot_now[1] - me[1]) * s;
        let lead =
            (LEAD_TIME + LEAD_PER_METRE * behind.max(0.0)).clamp(LEAD_RANGE[0], LEAD_RANGE[1]);
        let aim = slot_position(leader.pose_at(now + lead), self.slot);
        let speed_limit = (!leader_finished).then(|| {
            (leader.speed_at(now) + CATCH_UP_GAIN * behind).clamp(MIN_SPEED_CAP, self.v_max)
        });
        FollowerTarget {
            goal: Goal {
                x: aim[0],
                y: aim[1],
                radius: self.goal_radius,
            },
            speed_limit,
            slot_now,
            behind,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::TrajectoryPoint;
    use scenarios::VehicleParams;

    /// The leader drives east along y = 0 at 2 m/s for 10 s, then stands.
    fn leader() -> Motion {
        let mut pts: Vec<TrajectoryPoint> = (0..=250)
            .map(|k| {
                let t = k as f64 * 0.04;
                TrajectoryPoint {
                    t,
                    x: 2.0 * t,
                    y: 0.0,
                    theta: 0.0,
                    v: 2.0,
                }
            })
            .collect();
        pts.push(TrajectoryPoint {
            t: 10.04,
            x: 20.0,
            y: 0.0,
            theta: 0.0,
            v: 0.0,
        });
        Motion::new(pts, &VehicleParams::default()).expect("finite")
    }

    fn follower() -> Follower {
        Follower {
            leader: 1,
            slot: [-6.0, 3.0],
            goal_radius: 1.5,
            v_max: 4.0,
        }
    }

    #[test]
    fn in_its_slot_it_aims_three_seconds_ahead_at_the_leaders_speed() {
        let t = follower().target(&leader(), false, [-6.0 + 4.0, 3.0, 0.0], 2.0);
        assert!((t.slot_now[0] + 2.0).abs() < 1e-9 && (t.slot_now[1] - 3.0).abs() < 1e-9);
        assert!(t.behind.abs() < 1e-9);
        // Leader at x = 10 at t = 5: slot at x = 4.
        assert!((t.goal.x - 4.0).abs() < 1e-9, "{:?}", t.goal);
        assert_eq!(t.speed_limit, Some(2.0));
    }

    #[test]
    fn lagging_reaches_further_and_faster_and_ahead_slows_down() {
        let behind = follower().target(&leader(), false, [-6.0, 3.0, 0.0], 2.0);
        assert!((behind.behind - 4.0).abs() < 1e-9);
        // 3 + 4 s of aim: the leader's x at t = 9 is 18, the slot's 12.
        assert!((behind.goal.x - 12.0).abs() < 1e-9, "{:?}", behind.goal);
        assert_eq!(behind.speed_limit, Some(4.0));
        let ahead = follower().target(&leader(), false, [1.0, 3.0, 0.0], 2.0);
        assert!(ahead.behind < 0.0);
        assert_eq!(ahead.speed_limit, Some(MIN_SPEED_CAP));
        // Once the leader has finished, the target is the final slot and the cap is lifted.
        let done = follower().target(&leader(), true, [5.0, 3.0, 0.0], 20.0);
        assert!((done.goal.x - 14.0).abs() < 1e-9 && (done.goal.y - 3.0).abs() < 1e-9);
        assert_eq!(done.speed_limit, None);
    }
}
