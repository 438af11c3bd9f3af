//! Formation error (SPEC 7): how far each follower's rear axle is from its slot, every tick,
//! from the truth — whatever the agents do about it.
//!
//! The slot turns with the leader's heading ([`scenarios::formation::slot_position`]). Figures
//! per follower: mean, 95th percentile and largest error over the ticks where leader and follower
//! are both in the environment; the same after the first [`SETTLE_TIME`] seconds (the shape has
//! to form first); and the detours: an excursion starts when the error rises above
//! [`REFORM_THRESHOLD`] after having been below it, and ends (the follower has re-formed) when it
//! is back below.

use crate::check::CarPose;
use scenarios::formation::{slot_position, Formation};
use serde::Serialize;

/// Error (m) under which a follower counts as in formation.
pub const REFORM_THRESHOLD: f64 = 1.0;

/// Seconds from the start during which the shape is still forming (excluded from the
/// `*_settled` figures).
pub const SETTLE_TIME: f64 = 10.0;

/// The distance of a follower's rear axle from its slot when the leader is at `leader`.
pub fn formation_error(leader: [f64; 3], follower: [f64; 2], slot: [f64; 2]) -> f64 {
    let p = slot_position(leader, slot);
    (p[0] - follower[0]).hypot(p[1] - follower[1])
}

/// One follower's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerFormation {
    /// The follower.
    pub id: u32,
    /// Its slot `[dx, dy]` in the leader's frame, m.
    pub slot: [f64; 2],
    /// Ticks measured.
    pub samples: usize,
    /// Mean error, m.
    pub mean: f64,
    /// 95th-percentile error, m.
    pub p95: f64,
    /// Largest error, m.
    pub max: f64,
    /// 95th-percentile error after the first [`SETTLE_TIME`] s, m (None if the run was shorter).
    pub p95_settled: Option<f64>,
    /// Largest error after the first [`SETTLE_TIME`] s, m.
    pub max_settled: Option<f64>,
    /// Excursions above [`REFORM_THRESHOLD`] after having been in formation.
    pub detours: u32,
    /// The longest time to re-form after one, s (an excursion still open at the end counts up
    /// to the end).
    pub longest_reform_time: Option<f64>,
    /// In formation at the last sample.
    pub in_formation_at_end: bool,
}

/// The formation part of `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FormationReport {
    /// The leader.
    pub leader: u32,
    /// Per follower, in the scenario's order.
    pub followers: Vec<FollowerFormation>,
}

#[derive(Debug, Clone, Default)]
struct Track {
    errors: Vec<(f64, f64)>,
    formed: bool,
    open_since: Option<f64>,
    detours: u32,
    longest: Option<f64>,
}

/// Accumulates the formation error tick by tick.
#[derive(Debug, Clone)]
pub struct FormationMeter {
    formation: Formation,
    tracks: Vec<Track>,
}

impl FormationMeter {
    /// A meter for `formation`.
    pub fn new(formation: &Formation) -> Self {
        Self {
            formation: formation.clone(),
            tracks: vec![Track::default(); formation.followers.len()],
        }
    }

    /// Takes one tick.
    pub fn on_tick(&mut self, t: f64, cars: &[CarPose]) {
        let find = |id: u32| cars.iter().find(|c| c.id == id && c.active);
        let Some(leader) = find(self.formation.leader) else {
            return;
        };
        let lp = [leader.x, leader.y, leader.theta];
        for (k, &id) in self.formation.followers.iter().enumerate() {
            let Some(f) = find(id) else { continue };
            let e = formation_error(lp, [f.x, f.y], self.formation.slots[k]);
            let track = &mut self.tracks[k];
            track.errors.push((t, e));
            if e <= REFORM_THRESHOLD {
                if let Some(since) = track.open_since.take() {
                    let d = t - since;
                    track.longest = Some(track.longest.map_or(d, |l: f64| l.max(d)));
                }
                track.formed = true;
            } else if track.formed && track.open_since.is_none() {
                track.open_since = Some(t);
                track.detours += 1;
            }
        }
    }

    /// The figures so far.
    pub fn report(&self) -> FormationReport {
        let followers = self
            .formation
            .followers
            .iter()
            .zip(&self.tracks)
            .zip(&self.formation.slots)
            .map(|((&id, track), &slot)| {
                let all: Vec<f64> = track.errors.iter().map(|e| e.1).collect();
                let settled: Vec<f64> = track
                    .errors
                    .iter()
                    .filter(|e| e.0 >= SETTLE_TIME)
                    .map(|e| e.1)
                    .collect();
                let end = track.errors.last().map(|e| e.0);
                let open = match (track.open_since, end) {
                    (Some(since), Some(end)) => Some(end - since),
                    _ => None,
                };
                let longest = match (track.longest, open) {
                    (Some(a), Some(b)) => Some(a.max(b)),
                    (a, b) => a.or(b),
                };
                FollowerFormation {
                    id,
                    slot,
                    samples: all.len(),
                    mean: if all.is_empty() {
                        0.0
                    } else {
                        all.iter().sum::<f64>() / all.len() as f64
                    },
                    p95: percentile(&all, 0.95).unwrap_or(0.0),
                    max: all.iter().copied().fold(0.0, f64::max),
                    p95_settled: percentile(&settled, 0.95),
                    max_settled: (!settled.is_empty())
                        .then(|| settled.iter().copied().fold(0.0, f64::max)),
                    detours: track.detours,
                    longest_reform_time: longest,
                    in_formation_at_end: track
                        .errors
                        .last()
                        .is_some_and(|e| e.1 <= REFORM_THRESHOLD),
                }
            })
            .collect();
        FormationReport {
            leader: self.formation.leader,
            followers,
        }
    }
}

/// The `q` quantile (nearest rank) of `values`, if any.
fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    Some(v[rank - 1])
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenarios::formation::FormationShape;

    fn car(id: u32, x: f64, y: f64, theta: f64) -> CarPose {
        CarPose {
            id,
            x,
            y,
            theta,
            v: 1.0,
            active: true,
        }
    }

    fn line() -> Formation {
        Formation {
            leader: 1,
            followers: vec![2],
            shape: FormationShape::Line { spacing: 5.0 },
            slots: vec![[-5.0, 0.0]],
        }
    }

    #[test]
    fn the_error_is_the_distance_from_the_slot_turned_with_the_leader() {
        // Leader heading north at the origin: the slot 5 m behind is at (0, -5).
        let e = formation_error(
            [0.0, 0.0, std::f64::consts::FRAC_PI_2],
            [3.0, -1.0],
            [-5.0, 0.0],
        );
        assert!((e - 5.0).abs() < 1e-12, "{e}");
    }

    #[test]
    fn detours_and_reform_times_are_measured_from_the_first_time_in_formation() {
        let mut m = FormationMeter::new(&line());
        // Forming (error 3 m) for 2 s, in formation, a 4 s detour, back in formation.
        let script: Vec<(f64, f64)> = (0..200)
            .map(|k| {
                let t = k as f64 * 0.1;
                let err = if t < 2.0 {
                    3.0
                } else if (10.0..14.0).contains(&t) {
                    2.0
                } else {
                    0.2
                };
                (t, err)
            })
            .collect();
        for (t, err) in &script {
            m.on_tick(*t, &[car(1, 10.0, 0.0, 0.0), car(2, 5.0, *err, 0.0)]);
        }
        let r = m.report();
        let f = &r.followers[0];
        assert_eq!(f.samples, 200);
        assert_eq!(f.detours, 1, "forming at the start is not a detour");
        let reform = f.longest_reform_time.expect("a reform time");
        assert!((reform - 4.0).abs() < 0.1 + 1e-9, "{reform}");
        assert!(f.in_formation_at_end);
        assert!((f.max - 3.0).abs() < 1e-12);
        assert!((f.max_settled.expect("settled") - 2.0).abs() < 1e-12);
        assert!(f.p95_settled.expect("settled") <= 2.0);
        // A follower that has left (inactive) is not measured.
        let mut m = FormationMeter::new(&line());
        let mut gone = car(2, 5.0, 0.0, 0.0);
        gone.active = false;
        m.on_tick(0.0, &[car(1, 10.0, 0.0, 0.0), gone]);
        assert_eq!(m.report().followers[0].samples, 0);
    }
}
