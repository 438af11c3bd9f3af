//! A car's [`Motion`]: its timed footprints, and the distance tests between two motions the
//! coordination rules are made of.

use super::*;

/// Footprint-to-footprint distance (0 on contact), cheap for footprints far apart: beyond
/// their bounding discs' gap of 10 m the discs' gap is returned, a lower bound that is enough to
/// tell "far".
pub(super) fn footprint_gap(a: &PlacedFootprint, b: &PlacedFootprint) -> f64 {
    let (ca, cb) = (a.center(), b.center());
    let gap = (ca[0] - cb[0]).hypot(ca[1] - cb[1]) - a.bounding_radius() - b.bounding_radius();
    if gap > 10.0 {
        return gap;
    }
    a.distance(b)
}

/// Every [`YIELD_CHECK_STEPS`]-th pose of a motion (and its last), placed.
pub(super) fn sparse(m: &Motion) -> Vec<(f64, PlacedFootprint)> {
    let pts = m.points();
    pts.iter()
        .step_by(YIELD_CHECK_STEPS)
        .chain(std::iter::once(&pts[pts.len() - 1]))
        .map(|p| (p.t, m.footprint.at(p.x, p.y, p.theta)))
        .collect()
}

/// A car's motion: timed rear-axle poses (in time order, not empty) and its footprint.
#[derive(Debug, Clone)]
pub struct Motion {
    pub(super) points: Vec<TrajectoryPoint>,
    pub(super) footprint: Footprint,
}

impl Motion {
    /// The motion along `points` of a car with `vehicle`'s footprint; `None` when no point is
    /// finite. Non-finite points are dropped and the rest sorted by time.
    pub fn new(points: Vec<TrajectoryPoint>, vehicle: &VehicleParams) -> Option<Self> {
        Self::with_footprint(points, Footprint::new(vehicle))
    }

    fn with_footprint(mut points: Vec<TrajectoryPoint>, footprint: Footprint) -> Option<Self> {
        points.retain(|p| [p.t, p.x, p.y, p.theta, p.v].iter().all(|c| c.is_finite()));
        if points.is_empty() {
            return None;
        }
        points.sort_by(|a, b| a.t.total_cmp(&b.t));
        Some(Self { points, footprint })
    }

    /// The timed poses.
    pub fn points(&self) -> &[TrajectoryPoint] {
        &self.points
    }

    /// The rear-axle pose at `t` (held at the ends).
    pub fn pose_at(&self, t: f64) -> [f64; 3] {
        trajectory_pose_at(&self.points, t)
    }

    /// The speed at `t` (0 after the end).
    pub fn speed_at(&self, t: f64) -> f64 {
        speed_at(&self.points, t)
    }

    /// The footprint at `t`.
    pub fn placed_at(&self, t: f64) -> PlacedFootprint {
        let [x, y, theta] = self.pose_at(t);
        self.footprint.at(x, y, theta)
    }

    /// Footprint-to-footprint distance to `other` at `t` (0 on contact).
    pub fn distance_at(&self, other: &Motion, t: f64) -> f64 {
        footprint_gap(&self.placed_at(t), &other.placed_at(t))
    }

    /// The first safety step `k` in `0..=steps` at which the two cars, at `from + k` steps, come
    /// closer than `safety`.
    pub fn first_conflict(
        &self,
        other: &Motion,
        from: f64,
        steps: u32,
        safety: f64,
    ) -> Option<u32> {
        (0..=steps).find(|&k| self.distance_at(other, from + k as f64 * SAFETY_STEP) < safety)
    }

    /// The smallest distance to `other` over `0..=steps` safety steps from `from`, and the step.
    pub fn min_distance(&self, other: &Motion, from: f64, steps: u32) -> (f64, u32) {
        (0..=steps)
            .map(|k| (self.distance_at(other, from + k as f64 * SAFETY_STEP), k))
            .fold(
                (f64::INFINITY, 0),
                |best, d| if d.0 < best.0 { d } else { best },
            )
    }

    /// Full braking from the pose and speed at `from` along this motion's path (SPEC 6: the
    /// emergency-stop trajectory): the car keeps its speed for `lag` s (dead time and actuator
    /// lag), then decelerates at `decel` to rest, and never runs past the path's end.
    pub fn braking(&self, from: f64, decel: f64, lag: f64) -> Motion {
        let [x, y, theta] = self.pose_at(from);
        let v = self.speed_at(from).max(0.0);
        let mut path = vec![[x, y, theta]];
        path.extend(
            self.points
                .iter()
                .filter(|p| p.t > from)
                .map(|p| [p.x, p.y, p.theta]),
        );
        let mut arc = vec![0.0];
        for w in path.windows(2) {
            let last = arc[arc.len() - 1];
            arc.push(last + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
        }
        let total = arc[arc.len() - 1];
        let decel = if decel.is_finite() && decel > 0.0 {
            decel
        } else {
            f64::MAX
        };
        let lag = if lag.is_finite() { lag.max(0.0) } else { 0.0 };
        let stop_time = if v > 0.0 { lag + v / decel } else { 0.0 };
        let travelled = |tau: f64| {
            let d = if tau < lag {
                v * tau
            } else {
                let b = (tau - lag).min(v / decel);
                v * lag + v * b - 0.5 * decel * b * b
            };
            d.min(total)
        };
        let pose_at_arc = |s: f64| {
            let i = arc
                .partition_point(|&a| a <= s)
                .clamp(1, path.len().max(2) - 1);
            if path.len() < 2 {
                return path[0];
            }
            let (a, b) = (path[i - 1], path[i]);
            let span = arc[i] - arc[i - 1];
            let f = if span > 0.0 {
                ((s - arc[i - 1]) / span).clamp(0.0, 1.0)
            } else {
                1.0
            };
            [
                a[0] + f * (b[0] - a[0]),
                a[1] + f * (b[1] - a[1]),
                a[2] + f * vehicle::wrap_angle(b[2] - a[2]),
            ]
        };
        let speed = |tau: f64| {
            if tau < lag {
                v
            } else {
                (v - decel * (tau - lag)).max(0.0)
            }
        };
        let mut points = Vec::new();
        let mut k = 0u32;
        loop {
            let tau = (k as f64 * SAFETY_STEP).min(stop_time);
            let [px, py, pt] = pose_at_arc(travelled(tau));
            let at_rest = tau >= stop_time;
            points.push(TrajectoryPoint {
                t: from + tau,
                x: px,
                y: py,
                theta: pt,
                v: if at_rest { 0.0 } else { speed(tau) },
            });
            if at_rest {
                break;
            }
            k += 1;
        }
        Motion {
            points,
            footprint: self.footprint,
        }
    }

    /// Where it ends (at rest, for a committed trajectory).
    pub fn end(&self) -> TrajectoryPoint {
        self.points[self.points.len() - 1]
    }
}
