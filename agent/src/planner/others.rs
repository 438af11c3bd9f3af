//! The other agents' timed trajectories as the checker holds them ([`OtherTrajectory`] prepared
//! with bounding discs), and the interpolation of a trajectory at a time.

use scenarios::geometry::{Footprint, PlacedFootprint};
use scenarios::VehicleParams;

/// Another agent's committed trajectory, as received on the bus, with its footprint and the
/// distance to keep from it.
#[derive(Debug, Clone, PartialEq)]
pub struct OtherTrajectory {
    /// Timed rear-axle poses in time order (absolute time).
    pub points: Vec<ipc_types::TrajectoryPoint>,
    /// Footprint length, m.
    pub length: f64,
    /// Footprint width, m.
    pub width: f64,
    /// Rear bumper to rear axle, m.
    pub rear_overhang: f64,
    /// Footprints closer than this (m) at the same time conflict (SPEC 6).
    pub safety_distance: f64,
}

/// How much the cheap tests of [`PreparedOther::clear_of`] add to their bounds for rounding, m:
/// far above the error of a few float operations on coordinates of a few km, far below anything
/// that matters to a car.
const ROUNDING_MARGIN: f64 = 1e-6;

/// An other agent ready for time-indexed queries.
///
/// Most states a planner checks are far from most other agents, so [`PreparedOther::clear_of`]
/// tries two cheap tests before interpolating a pose: the box around everything the other car's
/// bounding disc covers over its whole trajectory, then the disc between the two points around
/// the query time. Both only ever answer "clear" when the exact test would, so they change
/// nothing but the cost.
#[derive(Debug, Clone)]
pub(crate) struct PreparedOther {
    points: Vec<ipc_types::TrajectoryPoint>,
    /// The bounding disc's centre at each point, computed as the exact test computes it.
    centres: Vec<[f64; 2]>,
    /// Per interval `i` (points `i` and `i + 1`): how far the disc centre at a time inside it
    /// can be from the straight line between the two centres. The centre is the rear axle plus
    /// `offset` along the heading; the axle moves on that line, the heading turns by `dtheta`,
    /// and a unit vector turned by `s dtheta` is within `dtheta^2 / 8` of the chord (the bound on
    /// linear interpolation with a second derivative of at most `dtheta^2`).
    bends: Vec<f64>,
    /// `[xmin, ymin, xmax, ymax]` of every centre and interval, bends and rounding included.
    reach_box: [f64; 4],
    footprint: Footprint,
    safety: f64,
}

impl PreparedOther {
    /// Keeps the finite points in time order; `None` when none is left.
    pub(crate) fn new(traj: OtherTrajectory) -> Option<Self> {
        let mut points: Vec<_> = traj
            .points
            .into_iter()
            .filter(|p| [p.t, p.x, p.y, p.theta, p.v].iter().all(|c| c.is_finite()))
            .collect();
        if points.is_empty() {
            return None;
        }
        points.sort_by(|a, b| a.t.total_cmp(&b.t));
        let size = |x: f64| if x.is_finite() && x > 0.0 { x } else { 0.0 };
        let length = size(traj.length);
        let params = VehicleParams {
            length,
            width: size(traj.width),
            rear_overhang: size(traj.rear_overhang).min(length),
            ..VehicleParams::default()
        };
        let footprint = Footprint::new(&params);
        let off = footprint.offset();
        let centres: Vec<[f64; 2]> = points
            .iter()
            .map(|p| {
                let (s, c) = p.theta.sin_cos();
                [p.x + off * c, p.y + off * s]
            })
            .collect();
        let bends: Vec<f64> = points
            .windows(2)
            .map(|w| {
                let dtheta = vehicle::wrap_angle(w[1].theta - w[0].theta);
                off.abs() * dtheta * dtheta / 8.0 + ROUNDING_MARGIN
            })
            .collect();
        let grow = bends.iter().copied().fold(ROUNDING_MARGIN, f64::max);
        let mut reach_box = [f64::INFINITY, f64::INFINITY, -f64::INFINITY, -f64::INFINITY];
        for c in &centres {
            reach_box = [
                reach_box[0].min(c[0]),
                reach_box[1].min(c[1]),
                reach_box[2].max(c[0]),
                reach_box[3].max(c[1]),
            ];
        }
        let reach_box = [
            reach_box[0] - grow,
            reach_box[1] - grow,
            reach_box[2] + grow,
            reach_box[3] + grow,
        ];
        Some(Self {
            points,
            centres,
            bends,
            reach_box,
            footprint,
            safety: size(traj.safety_distance),
        })
    }

    /// The rear-axle pose at `t` ([`pose_at`]).
    #[inline]
    pub(crate) fn pose_at(&self, t: f64) -> [f64; 3] {
        pose_at(&self.points, t)
    }

    /// The time of its last point: it stays there after.
    pub(crate) fn end_time(&self) -> f64 {
        self.points[self.points.len() - 1].t
    }

    /// Whether `fp` (bounding disc about `c` of radius `r`) keeps the safety distance from this
    /// agent at time `t`.
    #[inline]
    pub(crate) fn clear_of(&self, fp: &PlacedFootprint, c: [f64; 2], r: f64, t: f64) -> bool {
        let reach = r + self.footprint.bounding_radius() + self.safety;
        // The cheap tests (see the type's doc); NaN coordinates fall through to the exact one.
        let b = &self.reach_box;
        if c[0] < b[0] - reach || c[0] > b[2] + reach || c[1] < b[1] - reach || c[1] > b[3] + reach
        {
            return true;
        }
        let (first, last) = (self.points[0].t, self.points[self.points.len() - 1].t);
        if t > first && t < last {
            let (i, s) = bracket_index(&self.points, t);
            let (ca, cb) = (self.centres[i], self.centres[i + 1]);
            let (dx, dy) = (
                c[0] - (ca[0] + s * (cb[0] - ca[0])),
                c[1] - (ca[1] + s * (cb[1] - ca[1])),
            );
            let far = reach + self.bends[i];
            if dx * dx + dy * dy > far * far {
                return true;
            }
        }
        self.clear_of_exactly(fp, c, reach, t)
    }

    /// [`PreparedOther::clear_of`] without the cheap tests (`reach`: the distance between disc
    /// centres beyond which the footprints are clear).
    #[inline]
    fn clear_of_exactly(&self, fp: &PlacedFootprint, c: [f64; 2], reach: f64, t: f64) -> bool {
        let [x, y, theta] = self.pose_at(t);
        let (s, co) = theta.sin_cos();
        let off = self.footprint.offset();
        let oc = [x + off * co, y + off * s];
        let (dx, dy) = (c[0] - oc[0], c[1] - oc[1]);
        if dx * dx + dy * dy > reach * reach {
            return true;
        }
        let other = self.footprint.at(x, y, theta);
        if self.safety > 0.0 {
            // distance() is 0 for overlapping footprints, so this also rules out overlap.
            fp.distance(&other) >= self.safety
        } else {
            !fp.intersects(&other)
        }
    }
}

/// The rear-axle pose at `t` along timed points in time order: interpolated between points, the
/// first point before they start and the last one after they end (a car stays where it
/// stopped). `points` must not be empty.
pub(crate) fn pose_at(pts: &[ipc_types::TrajectoryPoint], t: f64) -> [f64; 3] {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if t.is_nan() || t <= first.t {
        return [first.x, first.y, first.theta];
    }
    if t >= last.t {
        return [last.x, last.y, last.theta];
    }
    let (a, b, s) = bracket(pts, t);
    let dtheta = vehicle::wrap_angle(b.theta - a.theta);
    [
        a.x + s * (b.x - a.x),
        a.y + s * (b.y - a.y),
        a.theta + s * dtheta,
    ]
}

/// The speed at `t` along timed points (as [`pose_at`]; 0 after the end).
pub(crate) fn speed_at(pts: &[ipc_types::TrajectoryPoint], t: f64) -> f64 {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    if t.is_nan() || t <= first.t {
        return first.v;
    }
    if t >= last.t {
        return 0.0;
    }
    let (a, b, s) = bracket(pts, t);
    a.v + s * (b.v - a.v)
}

/// The two points around `t` (strictly inside the span) and the fraction between them.
fn bracket(
    pts: &[ipc_types::TrajectoryPoint],
    t: f64,
) -> (ipc_types::TrajectoryPoint, ipc_types::TrajectoryPoint, f64) {
    let (i, s) = bracket_index(pts, t);
    (pts[i], pts[i + 1], s)
}

/// The index `i` of the interval `[pts[i].t, pts[i + 1].t]` around `t` (strictly inside the
/// span: the last `i` with `pts[i].t <= t`) and the fraction of it at `t`.
#[inline]
fn bracket_index(pts: &[ipc_types::TrajectoryPoint], t: f64) -> (usize, f64) {
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    // Points are (nearly always) evenly spaced: guess, then walk to the right interval.
    let n = pts.len();
    let guess = ((t - first.t) / (last.t - first.t) * (n - 1) as f64) as usize;
    let mut i = guess.min(n - 2);
    while i > 0 && pts[i].t > t {
        i -= 1;
    }
    while i + 2 < n && pts[i + 1].t <= t {
        i += 1;
    }
    let (a, b) = (pts[i], pts[i + 1]);
    let span = b.t - a.t;
    let s = if span > 0.0 {
        ((t - a.t) / span).clamp(0.0, 1.0)
    } else {
        1.0
    };
    (i, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::PlannerRng;
    use ipc_types::TrajectoryPoint;
    /// A car that turns hard between its points (up to 0.6 rad a point, so the bends matter),
    /// with `safety` kept from it.
    fn swerving_other(rng: &mut PlannerRng, safety: f64) -> PreparedOther {
        let (mut x, mut y, mut theta) = (0.0, 0.0, 0.0);
        let points = (0..40)
            .map(|k| {
                theta = vehicle::wrap_angle(theta + 1.2 * (rng.uniform() - 0.5));
                let step = 3.0 * rng.uniform();
                x += step * theta.cos();
                y += step * theta.sin();
                TrajectoryPoint {
                    t: 0.04 * k as f64,
                    x,
                    y,
                    theta,
                    v: 2.0,
                }
            })
            .collect();
        PreparedOther::new(OtherTrajectory {
            points,
            length: 4.5,
            width: 1.8,
            rear_overhang: 0.5,
            safety_distance: safety,
        })
        .expect("finite points")
    }

    #[test]
    fn the_cheap_tests_never_change_the_answer() {
        let mut rng = PlannerRng::new(7, 1);
        let own = Footprint::new(&VehicleParams::default());
        let (mut clear, mut blocked) = (0, 0);
        for safety in [0.0, 2.0] {
            for _ in 0..50 {
                let other = swerving_other(&mut rng, safety);
                for _ in 0..400 {
                    // A time inside the trajectory, before it or after it.
                    let t = -0.2 + 1.8 * rng.uniform();
                    // A pose whose disc centre is near the edge of the other's reach at `t`,
                    // where a wrong cheap test would answer differently from the exact one.
                    let [ox, oy, otheta] = other.pose_at(t);
                    let reach = 2.0 * own.bounding_radius() + safety;
                    let (dist, dir) = (reach + 0.2 * (rng.uniform() - 0.5), 6.3 * rng.uniform());
                    let theta = 6.3 * rng.uniform();
                    let centre_x = ox + other.footprint.offset() * otheta.cos() + dist * dir.cos();
                    let centre_y = oy + other.footprint.offset() * otheta.sin() + dist * dir.sin();
                    let fp = own.at(
                        centre_x - own.offset() * theta.cos(),
                        centre_y - own.offset() * theta.sin(),
                        theta,
                    );
                    let (c, r) = (fp.center(), fp.bounding_radius());
                    let exact = other.clear_of_exactly(
                        &fp,
                        c,
                        r + other.footprint.bounding_radius() + other.safety,
                        t,
                    );
                    assert_eq!(other.clear_of(&fp, c, r, t), exact, "t = {t}, centre {c:?}");
                    if exact {
                        clear += 1;
                    } else {
                        blocked += 1;
                    }
                }
            }
        }
        // Both answers came up often, so the edge was actually probed.
        assert!(
            clear > 5000 && blocked > 5000,
            "clear {clear}, blocked {blocked}"
        );
    }

    #[test]
    fn the_bend_bound_covers_the_centre_between_two_points() {
        // Without the bend term the interval test would answer "clear" for a footprint that
        // touches the other car's disc between two points where it turns.
        let mut rng = PlannerRng::new(3, 2);
        let other = swerving_other(&mut rng, 0.0);
        let off = other.footprint.offset();
        let mut worst: f64 = 0.0;
        for i in 0..other.points.len() - 1 {
            for k in 1..20 {
                let s = k as f64 / 20.0;
                let t = other.points[i].t + s * (other.points[i + 1].t - other.points[i].t);
                let [x, y, theta] = other.pose_at(t);
                let exact = [x + off * theta.cos(), y + off * theta.sin()];
                let (ca, cb) = (other.centres[i], other.centres[i + 1]);
                let line = [ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1])];
                let stray = (exact[0] - line[0]).hypot(exact[1] - line[1]);
                assert!(stray <= other.bends[i], "interval {i}, s {s}: {stray} m");
                worst = worst.max(stray);
            }
        }
        assert!(
            worst > 0.01,
            "the trajectory turned too little to test the bound: {worst}"
        );
    }
}
