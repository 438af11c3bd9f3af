//! Line-of-sight guidance (SPEC 2, the paper's eq. 1-4).
//!
//! The reference path is the polyline `p0, p1, ...`. With target waypoint `p(k)`, a circle of
//! radius `R = n L_pp` about the rear axle (`L_pp` the car's length, `n >= 1`) is cut with the
//! segment `p(k-1) -> p(k)`; the cut nearer `p(k)` is the temporary target. Rules where the
//! paper is silent, chosen so the car keeps moving along the path:
//! - `p(k)` inside the circle (the only cut would be the one behind): aim at `p(k)` itself.
//!   On the last segment the segment is extended past the final point instead, so the car
//!   drives on along the last direction rather than circling the end point (as pure pursuit's
//!   lookahead does).
//! - No cut at all (the car is more than `R` from the segment): aim at the segment's nearest
//!   point, which turns the car straight at the line.
//! - `k` advances while the car is within `R_k` of `p(k)` (eq. 4 makes `R >= R_k` so the target
//!   stays ahead), and also when the rear axle's projection is already on a later segment,
//!   so a waypoint missed by more than `R_k` does not send the car back to it.
//!
//! Steering: the rear-axle pure-pursuit arc through the target,
//! `delta = atan(2 L sin(alpha) / d)`, with `alpha` the angle from the heading to the target
//! (counter-clockwise positive) and `d` the distance to it.

use super::{bearing, finish_steer, Guidance, SteerOutput};
use crate::path::{closest_on_segment, dist, lerp, Projection, RefPath};
use crate::ConfigError;
use vehicle::{CarState, VehicleParams};

/// LOS tuning: the circle is `n` car lengths, waypoints are reached within `acceptance_radius`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LosConfig {
    /// Circle radius in car lengths, `n >= 1`.
    pub n: f64,
    /// Waypoint acceptance radius `R_k`, m.
    pub acceptance_radius: f64,
}

impl Default for LosConfig {
    /// Two car lengths (6 m for the default car) and a 2 m acceptance radius.
    fn default() -> Self {
        Self {
            n: 2.0,
            acceptance_radius: 2.0,
        }
    }
}

/// The LOS steering law of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct Los {
    wheelbase: f64,
    max_steer: f64,
    radius: f64,
    acceptance: f64,
    /// Index of the target waypoint `p(k)`, at least 1.
    target: usize,
}

impl Los {
    /// LOS for a car with `params`; refuses `n < 1`, a non-positive acceptance radius, and a
    /// circle smaller than the acceptance radius (eq. 4).
    pub fn new(params: &VehicleParams, config: LosConfig) -> Result<Self, ConfigError> {
        ConfigError::check_positive("n", config.n)?;
        ConfigError::check_positive("acceptance_radius", config.acceptance_radius)?;
        if config.n < 1.0 {
            return Err(ConfigError::OutOfRange {
                field: "n",
                value: config.n,
                range: "[1, inf)",
            });
        }
        let radius = config.n * params.length;
        if radius < config.acceptance_radius {
            return Err(ConfigError::LosCircleTooSmall {
                circle: radius,
                acceptance: config.acceptance_radius,
            });
        }
        Ok(Self {
            wheelbase: params.wheelbase,
            max_steer: params.max_steer,
            radius,
            acceptance: config.acceptance_radius,
            target: 1,
        })
    }

    /// The circle radius `n L_pp`, m.
    pub fn circle_radius(&self) -> f64 {
        self.radius
    }

    /// The index of the current target waypoint `p(k)` in [`RefPath::points`].
    pub fn target_index(&self) -> usize {
        self.target
    }

    /// The temporary target for a car at `car` with waypoint `k` (see the module doc).
    fn aim_point(&self, path: &RefPath, car: [f64; 2]) -> [f64; 2] {
        let pts = path.points();
        let (a, b) = (pts[self.target - 1], pts[self.target]);
        let last = self.target == pts.len() - 1;
        if !last && dist(car, b) <= self.radius {
            return b;
        }
        let t_max = if last { f64::INFINITY } else { 1.0 };
        match circle_line_intersection(car, self.radius, a, b, t_max) {
            Some(p) => p,
            None if last => {
                // Nearest point of the ray a -> b -> beyond.
                let ab = [b[0] - a[0], b[1] - a[1]];
                let t = ((car[0] - a[0]) * ab[0] + (car[1] - a[1]) * ab[1])
                    / (ab[0] * ab[0] + ab[1] * ab[1]);
                lerp(a, b, t.max(0.0))
            }
            None => closest_on_segment(car, a, b).0,
        }
    }
}

impl Guidance for Los {
    fn steer(
        &mut self,
        state: &CarState,
        path: &RefPath,
        progress: &Projection,
        _v_cmd: f64,
    ) -> SteerOutput {
        let car = [state.x, state.y];
        let last = path.points().len() - 1;
        // Paths are replaced between calls in principle: keep k a valid waypoint index.
        self.target = self
            .target
            .clamp(1, last)
            .max((progress.segment + 1).min(last));
        while self.target < last && dist(car, path.points()[self.target]) <= self.acceptance {
            self.target += 1;
        }
        let aim = self.aim_point(path, car);
        let alpha = bearing(car, state.theta, aim);
        let d = dist(car, aim);
        let delta = if d > 1e-9 {
            (2.0 * self.wheelbase * alpha.sin()).atan2(d)
        } else {
            0.0
        };
        SteerOutput {
            steer: finish_steer(delta, alpha, self.max_steer),
            lookahead_point: aim,
            margin: None,
        }
    }

    fn reset(&mut self) {
        self.target = 1;
    }
}

/// Where the circle about `center` with radius `r` cuts the segment `a -> b`: the cut nearer
/// `b`, or `None` if the circle misses the segment. A tangent segment gives the touching point.
pub fn circle_segment_intersection(
    center: [f64; 2],
    r: f64,
    a: [f64; 2],
    b: [f64; 2],
) -> Option<[f64; 2]> {
    circle_line_intersection(center, r, a, b, 1.0)
}

/// The cut of the circle with `a + t (b - a)`, `t` in `[0, t_max]`, with the largest `t`.
fn circle_line_intersection(
    center: [f64; 2],
    r: f64,
    a: [f64; 2],
    b: [f64; 2],
    t_max: f64,
) -> Option<[f64; 2]> {
    if r.is_nan() || r < 0.0 {
        return None;
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let f = [a[0] - center[0], a[1] - center[1]];
    let dd = d[0] * d[0] + d[1] * d[1];
    let ff = f[0] * f[0] + f[1] * f[1];
    if dd <= 0.0 {
        // A point segment: on the circle or not.
        return ((ff.sqrt() - r).abs() <= 1e-12 * r.max(1.0)).then_some(a);
    }
    let fd = f[0] * d[0] + f[1] * d[1];
    let mut disc = fd * fd - dd * (ff - r * r);
    if disc < 0.0 {
        // Rounding can push a tangent just below zero; accept that, relative to the scale.
        if disc < -1e-12 * dd * (ff + r * r) {
            return None;
        }
        disc = 0.0;
    }
    let root = disc.sqrt();
    let (t_near_b, t_near_a) = ((-fd + root) / dd, (-fd - root) / dd);
    [t_near_b, t_near_a]
        .into_iter()
        .find(|t| (0.0..=t_max).contains(t))
        .map(|t| lerp(a, b, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(p: Option<[f64; 2]>, q: [f64; 2]) -> bool {
        p.is_some_and(|p| dist(p, q) < 1e-9)
    }

    #[test]
    fn a_secant_segment_gives_the_cut_nearer_its_end() {
        // Unit circle at the origin, segment along y = 0 from x = -2 to 2: cuts at x = -1, 1.
        assert!(close(
            circle_segment_intersection([0.0, 0.0], 1.0, [-2.0, 0.0], [2.0, 0.0]),
            [1.0, 0.0]
        ));
        assert!(close(
            circle_segment_intersection([0.0, 0.0], 1.0, [2.0, 0.0], [-2.0, 0.0]),
            [-1.0, 0.0]
        ));
        // Radius 5 about (1, 1), segment x = 4 from y = -10 to 10: (4, 1 +- 4).
        assert!(close(
            circle_segment_intersection([1.0, 1.0], 5.0, [4.0, -10.0], [4.0, 10.0]),
            [4.0, 5.0]
        ));
    }

    #[test]
    fn a_segment_ending_inside_the_circle_gives_its_single_cut() {
        // From (-2, 0) to the centre: the only cut is (-1, 0).
        assert!(close(
            circle_segment_intersection([0.0, 0.0], 1.0, [-2.0, 0.0], [0.0, 0.0]),
            [-1.0, 0.0]
        ));
    }

    #[test]
    fn a_tangent_segment_gives_the_touching_point() {
        assert!(close(
            circle_segment_intersection([0.0, 1.0], 1.0, [-1.0, 0.0], [1.0, 0.0]),
            [0.0, 0.0]
        ));
        // Tangent at a non-representable radius, sqrt(2)/2 to the line x + y = 1: rounding of the
        // discriminant is accepted, and a tangent is ill-conditioned (an error e in it moves the
        // point by sqrt(e)), hence the looser check.
        let r = std::f64::consts::FRAC_1_SQRT_2;
        let p = circle_segment_intersection([0.0, 0.0], r, [1.0, 0.0], [0.0, 1.0]);
        assert!(p.is_some_and(|p| dist(p, [0.5, 0.5]) < 1e-6), "{p:?}");
    }

    #[test]
    fn a_missed_or_too_short_segment_gives_none() {
        assert_eq!(
            circle_segment_intersection([0.0, 0.0], 1.0, [-2.0, 2.0], [2.0, 2.0]),
            None
        );
        // The line cuts the circle, the segment stops short of it.
        assert_eq!(
            circle_segment_intersection([0.0, 0.0], 1.0, [2.0, 0.0], [3.0, 0.0]),
            None
        );
        // Wholly inside the circle: no cut.
        assert_eq!(
            circle_segment_intersection([0.0, 0.0], 5.0, [-1.0, 0.0], [1.0, 0.0]),
            None
        );
        assert_eq!(
            circle_segment_intersection([0.0, 0.0], f64::NAN, [-2.0, 0.0], [2.0, 0.0]),
            None
        );
    }

    #[test]
    fn new_refuses_a_circle_smaller_than_the_acceptance_radius() {
        let p = VehicleParams::default(); // length 3 m
        let err = Los::new(
            &p,
            LosConfig {
                n: 1.0,
                acceptance_radius: 3.5,
            },
        );
        assert_eq!(
            err,
            Err(ConfigError::LosCircleTooSmall {
                circle: 3.0,
                acceptance: 3.5
            })
        );
        assert!(Los::new(
            &p,
            LosConfig {
                n: 0.5,
                acceptance_radius: 1.0
            }
        )
        .is_err());
        assert!(Los::new(
            &p,
            LosConfig {
                n: 1.0,
                acceptance_radius: 3.0
            }
        )
        .is_ok());
    }

    #[test]
    fn the_target_waypoint_advances_within_the_acceptance_radius() {
        let p = VehicleParams::default();
        let mut los = Los::new(&p, LosConfig::default()).expect("valid config");
        let path = RefPath::new(vec![[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [40.0, 20.0]])
            .expect("valid path");
        let mut steer_at = |x: f64, y: f64, theta: f64| {
            let state = CarState {
                x,
                y,
                theta,
                v: 2.0,
                delta: 0.0,
            };
            let progress = path.project(x, y, 0);
            (los.steer(&state, &path, &progress, 2.0), los.target_index())
        };
        // Far from p1: aiming 6 m ahead on the first segment.
        let (out, k) = steer_at(5.0, 0.0, 0.0);
        assert_eq!(k, 1);
        assert!(dist(out.lookahead_point, [11.0, 0.0]) < 1e-9);
        // 5 m short of p1, inside the circle but outside R_k: aiming at p1 itself.
        let (out, k) = steer_at(15.0, 0.0, 0.0);
        assert_eq!(k, 1);
        assert_eq!(out.lookahead_point, [20.0, 0.0]);
        // Within 2 m of p1: the target switches to p2 and the car turns left.
        let (out, k) = steer_at(18.5, 0.0, 0.0);
        assert_eq!(k, 2);
        assert!(out.steer > 0.0);
        assert!(out.lookahead_point[0] == 20.0 && out.lookahead_point[1] > 0.0);
    }

    #[test]
    fn a_missed_waypoint_is_skipped_once_the_car_is_past_its_segment() {
        let p = VehicleParams::default();
        let mut los = Los::new(&p, LosConfig::default()).expect("valid config");
        let path = RefPath::new(vec![[0.0, 0.0], [20.0, 0.0], [20.0, 20.0]]).expect("valid path");
        // 3 m east of the corner, already beside the second segment: R_k was missed.
        let state = CarState {
            x: 23.0,
            y: 5.0,
            theta: std::f64::consts::FRAC_PI_2,
            v: 2.0,
            delta: 0.0,
        };
        let progress = path.project(state.x, state.y, 0);
        assert_eq!(progress.segment, 1);
        los.steer(&state, &path, &progress, 2.0);
        assert_eq!(los.target_index(), 2);
        los.reset();
        assert_eq!(los.target_index(), 1);
    }

    #[test]
    fn on_the_last_segment_the_target_runs_on_past_the_end() {
        let p = VehicleParams::default();
        let mut los = Los::new(&p, LosConfig::default()).expect("valid config");
        let path = RefPath::new(vec![[0.0, 0.0], [10.0, 0.0]]).expect("valid path");
        let state = CarState {
            x: 8.0,
            y: 0.0,
            theta: 0.0,
            v: 2.0,
            delta: 0.0,
        };
        let progress = path.project(state.x, state.y, 0);
        let out = los.steer(&state, &path, &progress, 2.0);
        assert!(dist(out.lookahead_point, [14.0, 0.0]) < 1e-9);
        assert_eq!(out.steer, 0.0);
    }

    #[test]
    fn a_car_far_from_the_segment_aims_at_its_nearest_point() {
        let p = VehicleParams::default();
        let mut los = Los::new(&p, LosConfig::default()).expect("valid config");
        let path = RefPath::new(vec![[0.0, 0.0], [50.0, 0.0], [50.0, 50.0]]).expect("valid path");
        let state = CarState {
            x: 10.0,
            y: 10.0,
            theta: 0.0,
            v: 2.0,
            delta: 0.0,
        };
        let progress = path.project(state.x, state.y, 0);
        let out = los.steer(&state, &path, &progress, 2.0);
        assert_eq!(out.lookahead_point, [10.0, 0.0]);
        // 90 degrees right, 10 m away: atan(2 L sin(-pi/2) / d) = atan(-0.4).
        assert!((out.steer - (-0.4f64).atan()).abs() < 1e-9);
    }
}
