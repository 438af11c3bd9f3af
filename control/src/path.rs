//! The reference path: a polyline with cumulative arc length, and projection onto it.
//!
//! The planner hands the controller one of these per branch (node -> sample, SPEC 5) or per
//! committed plan. Projection is local: it searches forward from a hint segment, so progress
//! along a path that folds back on itself never jumps ahead, and a control step costs a handful
//! of segment tests instead of a scan of the whole path.

/// Why a set of points is not a usable reference path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PathError {
    /// Fewer than two points: no segment to follow.
    #[error("a path needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    /// A coordinate is NaN or infinite.
    #[error("point {0} has a non-finite coordinate")]
    NonFinite(usize),
    /// All points coincide: no direction to follow.
    #[error("the path has zero length")]
    ZeroLength,
}

/// Where a point projects onto a [`RefPath`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Projection {
    /// Index of the segment `points[segment] -> points[segment + 1]`.
    pub segment: usize,
    /// Arc length of the projected point from the path's start, m. Beyond the end it exceeds
    /// [`RefPath::length`]: the last segment is extended (see [`RefPath::project`]).
    pub s: f64,
    /// Signed distance from the path, m, positive when the point is left of the direction of
    /// travel.
    pub lateral: f64,
    /// The projected point.
    pub point: [f64; 2],
}

/// A polyline reference path with cumulative arc length.
///
/// Consecutive duplicate points are dropped at construction, so every stored segment has a
/// positive length and a direction.
#[derive(Debug, Clone, PartialEq)]
pub struct RefPath {
    points: Vec<[f64; 2]>,
    /// `cumulative[i]` is the arc length at `points[i]`; `cumulative[0] = 0`.
    cumulative: Vec<f64>,
    /// `1 / (cumulative[i + 1] - cumulative[i])`, segment `i`'s reciprocal length: projecting
    /// and interpolating then multiply (a division costs as much as ten multiplications, and
    /// both run at every simulated tick).
    inv_length: Vec<f64>,
}

/// Segments shorter than this are duplicates of their start point.
const MIN_SEGMENT: f64 = 1e-9;

impl RefPath {
    /// A path through `points` (the start point first, then the waypoints).
    pub fn new(points: Vec<[f64; 2]>) -> Result<Self, PathError> {
        if points.len() < 2 {
            return Err(PathError::TooFewPoints(points.len()));
        }
        if let Some(i) = points
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(PathError::NonFinite(i));
        }
        let mut kept: Vec<[f64; 2]> = Vec::with_capacity(points.len());
        let mut cumulative = Vec::with_capacity(points.len());
        for p in points {
            match kept.last() {
                None => cumulative.push(0.0),
                Some(&last) => {
                    let d = dist(last, p);
                    if d < MIN_SEGMENT {
                        continue;
                    }
                    let s = cumulative.last().copied().unwrap_or(0.0) + d;
                    cumulative.push(s);
                }
            }
            kept.push(p);
        }
        if kept.len() < 2 {
            return Err(PathError::ZeroLength);
        }
        let inv_length = cumulative.windows(2).map(|c| 1.0 / (c[1] - c[0])).collect();
        Ok(Self {
            points: kept,
            cumulative,
            inv_length,
        })
    }

    /// Total arc length, m.
    pub fn length(&self) -> f64 {
        self.cumulative.last().copied().unwrap_or(0.0)
    }

    /// The points, without consecutive duplicates.
    pub fn points(&self) -> &[[f64; 2]] {
        &self.points
    }

    /// Number of segments (`points().len() - 1`, at least 1).
    pub fn segment_count(&self) -> usize {
        self.points.len() - 1
    }

    /// The point at arc length `s`. Below 0 it is the start; beyond the end it continues along
    /// the last segment's direction, so a lookahead past the end still has a point ahead of the
    /// car. NaN gives the start.
    pub fn point_at(&self, s: f64) -> [f64; 2] {
        let s = if s.is_nan() { 0.0 } else { s.max(0.0) };
        // The first segment whose end lies at or beyond s; the last one for s beyond the end.
        let i = self.cumulative[1..]
            .partition_point(|&c| c < s)
            .min(self.segment_count() - 1);
        let (a, b) = (self.points[i], self.points[i + 1]);
        let t = (s - self.cumulative[i]) * self.inv_length[i];
        lerp(a, b, t)
    }

    /// The unit direction of segment `i` (clamped to the last segment).
    pub fn direction(&self, i: usize) -> [f64; 2] {
        let i = i.min(self.segment_count() - 1);
        let (a, b) = (self.points[i], self.points[i + 1]);
        let len = self.cumulative[i + 1] - self.cumulative[i];
        [(b[0] - a[0]) / len, (b[1] - a[1]) / len]
    }

    /// The nearest point to `(x, y)` searching forward from segment `hint`.
    ///
    /// The search walks segments `hint, hint + 1, ...` and stops once a segment starts more than
    /// `2 d + 1 m` of arc length past the best point so far (`d` its distance): what lies
    /// further on is taken as a later part of the path, not the car's place on it. Segments
    /// before the hint are never considered, so `s` is monotone when the hint is the previous
    /// projection's segment. The last segment is extended beyond the end (so `s` can exceed
    /// [`RefPath::length`] and `lateral` stays the cross-track error of a car that overshot);
    /// the first is not extended before the start.
    pub fn project(&self, x: f64, y: f64, hint: usize) -> Projection {
        let q = [x, y];
        let last = self.segment_count() - 1;
        let mut best = self.project_on_segment(q, hint.min(last), last);
        // |lateral| is the distance to the projected point, already computed.
        let mut best_dist = best.lateral.abs();
        for i in hint.min(last) + 1..=last {
            if self.cumulative[i] > best.s + 2.0 * best_dist + 1.0 {
                break;
            }
            let cand = self.project_on_segment(q, i, last);
            let d = cand.lateral.abs();
            if d < best_dist {
                best = cand;
                best_dist = d;
            }
        }
        best
    }

    /// Unsigned distance from `(x, y)` to the whole polyline (no extension), for metrics.
    pub fn distance_to(&self, x: f64, y: f64) -> f64 {
        let q = [x, y];
        self.points
            .windows(2)
            .map(|w| dist(q, closest_on_segment(q, w[0], w[1]).0))
            .fold(f64::INFINITY, f64::min)
    }

    fn project_on_segment(&self, q: [f64; 2], i: usize, last: usize) -> Projection {
        let (a, b) = (self.points[i], self.points[i + 1]);
        let len = self.cumulative[i + 1] - self.cumulative[i];
        let inv_len = self.inv_length[i];
        let (ab, aq) = ([b[0] - a[0], b[1] - a[1]], [q[0] - a[0], q[1] - a[1]]);
        // How far along the segment the foot of the perpendicular lies, m.
        let along = (ab[0] * aq[0] + ab[1] * aq[1]) * inv_len;
        let cross = ab[0] * aq[1] - ab[1] * aq[0];
        if along >= 0.0 && (i == last || along <= len) {
            // The foot lies on the segment (or the last one's extension): the distance is the
            // cross product over the length, no square root.
            return Projection {
                segment: i,
                s: self.cumulative[i] + along,
                // `+ 0.0`: on the line the distance is +0, as the square root gives it.
                lateral: cross * inv_len + 0.0,
                point: lerp(a, b, along * inv_len),
            };
        }
        let t = along * inv_len;
        let t = if i == last {
            t.max(0.0)
        } else {
            t.clamp(0.0, 1.0)
        };
        let point = lerp(a, b, t);
        let d = dist(q, point);
        Projection {
            segment: i,
            s: self.cumulative[i] + t * len,
            lateral: if cross < 0.0 { -d } else { d },
            point,
        }
    }
}

/// The closest point of segment `a -> b` to `q`, and its parameter in [0, 1].
pub(crate) fn closest_on_segment(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> ([f64; 2], f64) {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    if len2 <= 0.0 {
        return (a, 0.0);
    }
    let t = (((q[0] - a[0]) * ab[0] + (q[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0);
    (lerp(a, b, t), t)
}

pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    // sqrt, not hypot: metres never overflow, and this runs at every simulated tick.
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    (dx * dx + dy * dy).sqrt()
}

pub(crate) fn lerp(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l_path() -> RefPath {
        // East 10 m, then north 10 m.
        RefPath::new(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]).expect("valid path")
    }

    #[test]
    fn bad_point_lists_are_refused_with_the_reason() {
        assert_eq!(
            RefPath::new(vec![[0.0, 0.0]]),
            Err(PathError::TooFewPoints(1))
        );
        assert_eq!(
            RefPath::new(vec![[0.0, 0.0], [f64::NAN, 1.0]]),
            Err(PathError::NonFinite(1))
        );
        assert_eq!(
            RefPath::new(vec![[1.0, 1.0], [1.0, 1.0]]),
            Err(PathError::ZeroLength)
        );
    }

    #[test]
    fn duplicate_points_are_dropped_and_the_length_is_the_sum_of_segments() {
        let p = RefPath::new(vec![
            [0.0, 0.0],
            [0.0, 0.0],
            [3.0, 4.0],
            [3.0, 4.0],
            [3.0, 5.0],
        ])
        .expect("valid path");
        assert_eq!(p.points().len(), 3);
        assert_eq!(p.length(), 6.0);
    }

    #[test]
    fn point_at_interpolates_clamps_the_start_and_extends_past_the_end() {
        let p = l_path();
        assert_eq!(p.point_at(5.0), [5.0, 0.0]);
        assert_eq!(p.point_at(10.0), [10.0, 0.0]);
        assert_eq!(p.point_at(15.0), [10.0, 5.0]);
        assert_eq!(p.point_at(-3.0), [0.0, 0.0]);
        assert_eq!(p.point_at(23.0), [10.0, 13.0]);
        assert_eq!(p.point_at(f64::NAN), [0.0, 0.0]);
    }

    proptest::proptest! {
        /// Projecting onto one segment, by the cross product where the foot lies on it and by
        /// the distance to the nearer end otherwise, agrees with the plain geometry: |lateral|
        /// is the distance to the projected point, its sign the side of the segment, and the
        /// point lies `s` along the path (the last segment extended).
        #[test]
        fn a_projection_is_the_nearest_point_of_its_segment(
            ax in -50.0f64..50.0, ay in -50.0f64..50.0,
            bx in -50.0f64..50.0, by in -50.0f64..50.0,
            qx in -80.0f64..80.0, qy in -80.0f64..80.0,
        ) {
            let Ok(p) = RefPath::new(vec![[ax, ay], [bx, by]]) else { return Ok(()) };
            let pr = p.project(qx, qy, 0);
            let d = dist([qx, qy], pr.point);
            proptest::prop_assert!((pr.lateral.abs() - d).abs() < 1e-9, "{pr:?} at {d}");
            let cross = (bx - ax) * (qy - ay) - (by - ay) * (qx - ax);
            if cross.abs() > 1e-6 {
                proptest::prop_assert_eq!(pr.lateral > 0.0, cross > 0.0);
            }
            let along = p.point_at(pr.s);
            proptest::prop_assert!(dist(along, pr.point) < 1e-9, "{along:?} against {pr:?}");
            // Nothing on the (extended) segment is nearer.
            for k in 0..=20 {
                let s = p.length() * 1.5 * k as f64 / 20.0;
                proptest::prop_assert!(dist([qx, qy], p.point_at(s)) >= d - 1e-9);
            }
        }
    }

    #[test]
    fn projection_gives_arc_length_and_lateral_positive_on_the_left() {
        let p = l_path();
        let left = p.project(4.0, 2.0, 0);
        assert_eq!((left.segment, left.s, left.lateral), (0, 4.0, 2.0));
        let right = p.project(4.0, -2.0, 0);
        assert_eq!(right.lateral, -2.0);
        // On the northbound leg, east of it is to the right.
        let second = p.project(12.0, 6.0, 0);
        assert_eq!((second.segment, second.s, second.lateral), (1, 16.0, -2.0));
    }

    #[test]
    fn projection_past_the_end_extends_the_last_segment() {
        let p = l_path();
        let beyond = p.project(9.0, 14.0, 1);
        assert_eq!(beyond.segment, 1);
        assert!((beyond.s - 24.0).abs() < 1e-12);
        assert!((beyond.lateral - 1.0).abs() < 1e-12);
    }

    #[test]
    fn projection_never_goes_back_before_the_hint() {
        let p = l_path();
        // Near the first leg, but the hint says we are on the second.
        let proj = p.project(2.0, 0.5, 1);
        assert_eq!(proj.segment, 1);
        assert!(proj.s >= 10.0);
    }

    #[test]
    fn projection_does_not_jump_to_a_later_pass_of_a_folded_path() {
        // Out 20 m east, back 20 m west 1 m north: at (15, 0.6) the return leg is nearer (0.4 m)
        // but 10 m of arc further on; from hint 0 the car is on the way out.
        let p = RefPath::new(vec![[0.0, 0.0], [20.0, 0.0], [20.0, 1.0], [0.0, 1.0]])
            .expect("valid path");
        assert_eq!(p.project(15.0, 0.6, 0).segment, 0);
        assert!((p.distance_to(15.0, 0.6) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn distance_to_measures_to_the_polyline_itself() {
        let p = l_path();
        assert_eq!(p.distance_to(13.0, 14.0), 5.0);
        assert_eq!(p.distance_to(-3.0, -4.0), 5.0);
        assert_eq!(p.distance_to(5.0, 0.0), 0.0);
    }
}
