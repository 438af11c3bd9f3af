//! A formation follower's rules (SPEC 7): each cycle its target is its slot, which turns with
//! the leader's heading; the slot itself is the sample when the way there is free; its speed
//! rises with its distance behind the slot and falls as it closes in.
//!
//! The follower still plans its own CL-RRT tree in its own process, under the coordination
//! rules (it plans around the leader and every higher-priority agent), so it deforms the shape
//! to pass obstacles and re-forms after.
//!
//! The slot is a moving point, so "the slot itself is the sample" becomes the slot's *path*: the
//! slot's positions along the leader's published trajectory for the next [`GUIDE_SPAN`] seconds
//! (from the first one ahead of the follower) are the planner's first [`Guide`], one leg tried
//! first every cycle and driven when it is clear, at the slot's own speed plus [`CATCH_UP_GAIN`]
//! per metre behind (less when ahead). Its plan, like every plan, ends at rest, at the end of
//! that path; replanned every cycle, it never gets there while the leader drives on.
//!
//! When the slot path is blocked the shape deforms: the next guides are the same path shifted
//! sideways ([`SHIFTS`], outward first) and the leader's own track (falling in behind it); a
//! slot on the leader's line, as in a column, tries the track before the shifts. If none is
//! clear the tree plans to the slot path's end with the same speed cap, around what blocks it.
//! The unshifted path comes first every cycle, so the shape re-forms as soon as the way is
//! clear. Once the leader stands at its goal the target is the final slot.

use crate::coordination::Motion;
use crate::planner::Guide;
use scenarios::formation::slot_position;
use scenarios::{Goal, Scenario};

/// Speed rule gain: m/s of extra speed cap per metre behind the slot (less when ahead).
pub const CATCH_UP_GAIN: f64 = 0.5;

/// The speed cap never falls below this, m/s (a follower ahead of its slot still moves on).
pub const MIN_SPEED_CAP: f64 = 0.8;

/// Seconds of the leader's published trajectory the slot path covers: its leg, driven at the
/// slot's speed or faster, fits the planner's 12 s branch horizon with room to spare.
pub const GUIDE_SPAN: f64 = 8.0;

/// Time between two points of the slot path, s.
const GUIDE_STEP: f64 = 0.2;

/// A slot path point counts as ahead of the follower when it is this far ahead along the
/// leader's heading, m.
const AHEAD: f64 = 0.5;

/// The slot's speed is its mean speed over this many seconds ahead: about the speed loop's lag,
/// so the follower is already at the speed the slot will have.
const SLOT_SPEED_WINDOW: f64 = 1.0;

/// Lateral shifts (m, in the leader's frame, outward first) of the slot path the follower tries
/// when its own is blocked: the shape deforms sideways around what blocks it, and the unshifted
/// path, tried first every cycle, takes over again once it is clear.
pub const SHIFTS: [f64; 5] = [2.0, 4.0, 6.0, -2.0, -4.0];

/// Spacing of the recorded leader track, m.
pub const TRACK_STEP: f64 = 0.5;

/// How many points of the leader's track are kept (the last 150 m).
pub const TRACK_POINTS: usize = 300;

/// One follower's role.
#[derive(Debug, Clone, PartialEq)]
pub struct Follower {
    leader: u32,
    slot: [f64; 2],
    goal_radius: f64,
    v_max: f64,
    /// Where the leader has been ([`Follower::hear_leader`]), oldest first.
    track: Vec<[f64; 2]>,
}

/// What a follower aims at this cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerTarget {
    /// The planner's goal: where the slot will be, with the follower's goal radius.
    pub goal: Goal,
    /// The speed cap for new legs (`None` once the leader has finished).
    pub speed_limit: Option<f64>,
    /// Where the slot is now.
    pub slot_now: [f64; 2],
    /// Metres behind the slot along the leader's heading (negative: ahead).
    pub behind: f64,
    /// The paths for the planner to try in order: the slot path, then the same path shifted
    /// aside ([`SHIFTS`]) and the leader's track (first of these for a slot on the leader's
    /// line, last otherwise); empty when nothing of the slot path lies ahead of the follower.
    pub guides: Vec<Guide>,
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
            track: Vec::new(),
        })
    }

    /// Records where the leader is at `now` on its track (a point every [`TRACK_STEP`] m, the
    /// last [`TRACK_POINTS`] kept), which the follower falls in on when its slot is blocked.
    pub fn hear_leader(&mut self, leader: &Motion, now: f64) {
        let [x, y, _] = leader.pose_at(now);
        if !(x.is_finite() && y.is_finite()) {
            return;
        }
        let far_enough = self
            .track
            .last()
            .is_none_or(|l| (l[0] - x).hypot(l[1] - y) >= TRACK_STEP);
        if far_enough {
            self.track.push([x, y]);
            if self.track.len() > TRACK_POINTS {
                self.track.remove(0);
            }
        }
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
        let slot_speed = {
            let ahead = slot_position(leader.pose_at(now + SLOT_SPEED_WINDOW), self.slot);
            (ahead[0] - slot_now[0]).hypot(ahead[1] - slot_now[1]) / SLOT_SPEED_WINDOW
        };
        let speed_limit = (!leader_finished)
            .then(|| (slot_speed + CATCH_UP_GAIN * behind).clamp(MIN_SPEED_CAP, self.v_max));
        let speed = speed_limit.unwrap_or(self.v_max);
        // Outward (away from the leader's line) first; a slot on that line tries both sides.
        let outward = if self.slot[1] < 0.0 { -1.0 } else { 1.0 };
        let shifted = |shift: f64| {
            let slot = [self.slot[0], self.slot[1] + shift];
            self.slot_path(leader, me, now, slot)
                .map(|path| Guide { path, speed })
        };
        let guides: Vec<Guide> = match shifted(0.0) {
            None => Vec::new(),
            Some(own) => {
                let shifts: Vec<Guide> =
                    SHIFTS.iter().filter_map(|d| shifted(d * outward)).collect();
                let trail: Vec<Guide> = self
                    .trail_path(leader, me, now)
                    .map(|path| Guide { path, speed })
                    .into_iter()
                    .collect();
                let (second, third) = if self.slot[1].abs() < 1e-9 {
                    (trail, shifts)
                } else {
                    (shifts, trail)
                };
                std::iter::once(own).chain(second).chain(third).collect()
            }
        };
        // Where the slot path ends, whether or not any of it lies ahead.
        let aim = slot_position(leader.pose_at(self.guide_end(leader, now)), self.slot);
        FollowerTarget {
            goal: Goal {
                x: aim[0],
                y: aim[1],
                radius: self.goal_radius,
            },
            speed_limit,
            slot_now,
            behind,
            guides,
        }
    }

    /// The leader's track and then its published path to the end of the slot path's span,
    /// from the first point ahead of the follower at `me`, ending the slot's distance from the
    /// leader short of that end (falling in behind the leader, that far back); `None` when
    /// nothing of it is left.
    fn trail_path(&self, leader: &Motion, me: [f64; 3], now: f64) -> Option<Vec<[f64; 2]>> {
        let mut points = self.track.clone();
        for t in self.span_times(leader, now) {
            let [x, y, _] = leader.pose_at(t);
            if points
                .last()
                .is_none_or(|l| (l[0] - x).hypot(l[1] - y) > 0.05)
            {
                points.push([x, y]);
            }
        }
        // A point is ahead when it lies ahead along the track's direction there.
        let ahead = |i: usize| {
            let (a, b) = match (points.get(i), points.get(i + 1)) {
                (Some(a), Some(b)) => (*a, *b),
                _ => (*points.get(i.checked_sub(1)?)?, *points.get(i)?),
            };
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let p = points[i];
            let along = ((p[0] - me[0]) * dx + (p[1] - me[1]) * dy) / len;
            Some(len > 0.0 && along > AHEAD)
        };
        let first = (0..points.len()).find(|&i| ahead(i) == Some(true))?;
        let mut path = points.split_off(first);
        // Cut the slot's distance from the leader off the end.
        let mut cut = self.slot[0].hypot(self.slot[1]);
        while cut > 0.0 && path.len() >= 2 {
            let n = path.len();
            let (a, b) = (path[n - 2], path[n - 1]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            if len > cut {
                let f = (len - cut) / len;
                path[n - 1] = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                cut = 0.0;
            } else {
                path.pop();
                cut -= len;
            }
        }
        (cut <= 0.0).then_some(path)
    }

    /// When the slot path from `now` ends: [`GUIDE_SPAN`] s on, or at the end of the leader's
    /// trajectory (or now, past it).
    fn guide_end(&self, leader: &Motion, now: f64) -> f64 {
        (now + GUIDE_SPAN).min(leader.end().t).max(now)
    }

    /// The slot's positions along the leader's trajectory from `now` for [`GUIDE_SPAN`] s (or to
    /// the trajectory's end), from the first one ahead of the follower at `me`; `None` when none
    /// is.
    fn slot_path(
        &self,
        leader: &Motion,
        me: [f64; 3],
        now: f64,
        slot: [f64; 2],
    ) -> Option<Vec<[f64; 2]>> {
        let ahead_of_me = |pose: [f64; 3], p: [f64; 2]| {
            let (s, c) = pose[2].sin_cos();
            (p[0] - me[0]) * c + (p[1] - me[1]) * s > AHEAD
        };
        let mut times = self.span_times(leader, now);
        let first = times.find_map(|t| {
            let pose = leader.pose_at(t);
            let p = slot_position(pose, slot);
            ahead_of_me(pose, p).then_some(p)
        })?;
        let mut path = vec![first];
        path.extend(times.map(|t| slot_position(leader.pose_at(t), slot)));
        Some(path)
    }

    /// The instants of the slot path's span from `now`, every [`GUIDE_STEP`] s, the last one
    /// at its end ([`Follower::guide_end`]).
    fn span_times(&self, leader: &Motion, now: f64) -> impl Iterator<Item = f64> {
        let end = self.guide_end(leader, now);
        let steps = ((end - now) / GUIDE_STEP).ceil() as usize;
        (0..=steps).map(move |k| (now + k as f64 * GUIDE_STEP).min(end))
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
            track: Vec::new(),
        }
    }

    #[test]
    fn in_its_slot_it_drives_the_slot_path_at_the_slots_speed() {
        let t = follower().target(&leader(), false, [-6.0 + 4.0, 3.0, 0.0], 2.0);
        assert!((t.slot_now[0] + 2.0).abs() < 1e-9 && (t.slot_now[1] - 3.0).abs() < 1e-9);
        assert!(t.behind.abs() < 1e-9);
        assert_eq!(t.speed_limit, Some(2.0));
        // Own path, the shifted ones, and last the leader's track (its future here, nothing
        // recorded yet), ending the slot's 6.7 m from the leader short of its x = 20 at t = 10.
        assert_eq!(t.guides.len(), 2 + SHIFTS.len());
        let trail = t.guides.last().map(|g| g.path.clone()).unwrap_or_default();
        let end = trail.last().copied().unwrap_or_default();
        assert!(
            (end[0] - (20.0 - 45f64.sqrt())).abs() < 1e-9 && end[1] == 0.0,
            "{end:?}"
        );
        let guide = &t.guides[0];
        assert_eq!(guide.speed, 2.0);
        // From the first point more than 0.5 m ahead (t = 2.4: x = -1.2) every 0.2 s to the
        // end of the span (t = 10: the leader at x = 20, the slot at x = 14), on y = 3.
        let first = guide.path[0];
        assert!(
            (first[0] + 1.2).abs() < 1e-9 && (first[1] - 3.0).abs() < 1e-9,
            "{first:?}"
        );
        assert_eq!(guide.path.len(), 39);
        assert!(guide
            .path
            .windows(2)
            .all(|w| (w[1][0] - w[0][0] - 0.4).abs() < 1e-9));
        assert!((t.goal.x - 14.0).abs() < 1e-9 && (t.goal.y - 3.0).abs() < 1e-9);
    }

    #[test]
    fn behind_it_drives_faster_ahead_slower_and_past_the_path_it_has_no_guide() {
        let behind = follower().target(&leader(), false, [-6.0, 3.0, 0.0], 2.0);
        assert!((behind.behind - 4.0).abs() < 1e-9);
        // 2 m/s of slot speed plus 0.5 per metre behind, at most the car's 4 m/s.
        assert_eq!(behind.speed_limit, Some(4.0));
        assert!(behind.guides.iter().all(|g| g.speed == 4.0));
        // The first shifted path lies 2 m further out (the slot is on the left: +y).
        assert!((behind.guides[1].path[0][1] - 5.0).abs() < 1e-9);
        assert!((behind.guides[4].path[0][1] - 1.0).abs() < 1e-9);
        let ahead = follower().target(&leader(), false, [1.0, 3.0, 0.0], 2.0);
        assert!((ahead.behind + 3.0).abs() < 1e-9);
        assert_eq!(ahead.speed_limit, Some(MIN_SPEED_CAP));
        // Past the end of the slot path: no guide, the goal is still the path's end.
        let past = follower().target(&leader(), false, [15.0, 3.0, 0.0], 2.0);
        assert!(past.guides.is_empty());
        assert!((past.goal.x - 14.0).abs() < 1e-9);
        // Once the leader has finished, the target is the final slot and the cap is lifted.
        let done = follower().target(&leader(), true, [5.0, 3.0, 0.0], 20.0);
        assert!((done.goal.x - 14.0).abs() < 1e-9 && (done.goal.y - 3.0).abs() < 1e-9);
        assert_eq!(done.speed_limit, None);
        let guide = &done.guides[0];
        assert_eq!(guide.path, vec![[14.0, 3.0]]);
        assert_eq!(guide.speed, 4.0);
    }
}
