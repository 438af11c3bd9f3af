//! Pure pursuit with a forward anchor (SPEC 2, the paper's eq. 6, 7, 12, 13).
//!
//! The anchor is `l_fw` ahead of the rear axle along the heading. It is projected onto the path
//! (searching from the rear axle's segment), and the lookahead point is the path point
//! `L_fw(v_cmd)` further along in arc length, so a lookahead past the end lies on the extension
//! of the last segment. `eta` is the angle from the heading to the anchor-to-lookahead line,
//! counter-clockwise positive, and
//!
//! ```text
//! delta_cmd = atan( L sin(eta) / (L_fw / 2 + l_fw cos(eta)) )
//! ```
//!
//! The paper prints a minus sign: its eta (eq. 7) is measured the other way round, from the
//! lookahead line to the heading. With eta counter-clockwise a path point on the left
//! (eta > 0) must give a left turn (delta > 0), hence the plus. The formula is evaluated as
//! `atan2`, which keeps the sign right should the denominator ever turn negative (computed as
//! `atan` of the quotient while it is positive, and not at all where the law saturates), and the
//! formula's `L_fw` is the nominal lookahead even where the anchor-to-point distance differs
//! (off the path or on a curve), as in the published law. `sin(eta)` and `cos(eta)` come
//! straight from the anchor-to-lookahead vector in the car's frame (no angle is formed: this
//! runs at every simulated tick of every planned branch).
//!
//! Stability margin: linearised about straight driving (eq. 8-11) the closed loop is stable iff
//! `L_fw > v tau - l_fw` (eq. 12) with `tau` the steering time constant; it is checked every
//! step with the car's actual speed and a violation is reported in the output.

use super::{finish_steer_toward, Guidance, MarginViolation, SteerOutput};
use crate::path::{Projection, RefPath};
use crate::ConfigError;
use nalgebra::{Complex, Matrix3};
use vehicle::{CarState, VehicleParams};

/// The lookahead `L_fw(v)` of eq. 13: 3 m below 1.34 m/s, `2.24 v` up to 5.36 m/s, 12 m above.
///
/// Computed as `clamp(2.24 v, 3, 12)`: the printed breakpoints are rounded (2.24 * 1.34 =
/// 3.0016 and 2.24 * 5.36 = 12.0064), so the literal cases would jump by a few millimetres;
/// the clamp is continuous and monotone and differs from them by at most 6.4 mm, just below
/// each breakpoint. NaN gets the low-speed value.
pub fn lookahead_distance(v: f64) -> f64 {
    if v.is_nan() {
        3.0
    } else {
        (2.24 * v).clamp(3.0, 12.0)
    }
}

/// The steering law of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct PurePursuit {
    wheelbase: f64,
    max_steer: f64,
    /// `tan(max_steer)`: past it the law saturates, and no arctangent is needed.
    tan_max_steer: f64,
    steer_tau: f64,
    anchor: f64,
}

impl PurePursuit {
    /// Default anchor distance `l_fw`, m: half the default wheelbase, between the axles. Larger
    /// anchors widen the eq. 12 margin and slow the approach to the path (the linearised
    /// lateral dynamics converge over roughly `L_fw + l_fw` of travel).
    pub const DEFAULT_ANCHOR: f64 = 1.0;

    /// A pure-pursuit law for a car with `params` and anchor distance `anchor` (`l_fw`, m).
    pub fn new(params: &VehicleParams, anchor: f64) -> Result<Self, ConfigError> {
        ConfigError::check_non_negative("anchor", anchor)?;
        Ok(Self {
            wheelbase: params.wheelbase,
            max_steer: params.max_steer,
            tan_max_steer: saturation_tangent(params.max_steer),
            steer_tau: params.steer_tau,
            anchor,
        })
    }

    /// The law with [`PurePursuit::DEFAULT_ANCHOR`].
    pub fn with_default_anchor(params: &VehicleParams) -> Self {
        Self {
            wheelbase: params.wheelbase,
            max_steer: params.max_steer,
            tan_max_steer: saturation_tangent(params.max_steer),
            steer_tau: params.steer_tau,
            anchor: Self::DEFAULT_ANCHOR,
        }
    }

    /// The anchor distance `l_fw`, m.
    pub fn anchor(&self) -> f64 {
        self.anchor
    }
}

impl Guidance for PurePursuit {
    fn steer(
        &mut self,
        state: &CarState,
        path: &RefPath,
        progress: &Projection,
        v_cmd: f64,
    ) -> SteerOutput {
        let (sin, cos) = state.theta.sin_cos();
        let anchor = [state.x + self.anchor * cos, state.y + self.anchor * sin];
        let on_path = path.project(anchor[0], anchor[1], progress.segment);
        let lookahead = lookahead_distance(v_cmd);
        let target = path.point_at(on_path.s + lookahead);
        // The anchor-to-lookahead vector in the car's frame: ahead and to the left.
        let (wx, wy) = (target[0] - anchor[0], target[1] - anchor[1]);
        let (ahead, left) = (wx * cos + wy * sin, wy * cos - wx * sin);
        let r = (ahead * ahead + left * left).sqrt();
        // On the lookahead point itself the bearing is taken as straight ahead.
        let (sin_eta, cos_eta) = if r > 0.0 {
            (left / r, ahead / r)
        } else {
            (0.0, 1.0)
        };
        let delta = pursuit_angle(
            self.wheelbase * sin_eta,
            0.5 * lookahead + self.anchor * cos_eta,
            cos_eta,
            self.max_steer,
            self.tan_max_steer,
        );
        let margin =
            (lookahead <= state.v * self.steer_tau - self.anchor).then_some(MarginViolation {
                lookahead,
                v: state.v,
                tau: self.steer_tau,
                anchor: self.anchor,
            });
        SteerOutput {
            steer: finish_steer_toward(delta, sin_eta, cos_eta, self.max_steer),
            lookahead_point: target,
            margin,
        }
    }

    fn reset(&mut self) {}
}

/// `tan(max_steer)`, or infinity for a limit at or past a right angle (no saturation test).
fn saturation_tangent(max_steer: f64) -> f64 {
    if max_steer > 0.0 && max_steer < std::f64::consts::FRAC_PI_2 {
        max_steer.tan()
    } else {
        f64::INFINITY
    }
}

/// `atan2(num, den)`, the law's steering angle, where [`finish_steer_toward`] will use it: a
/// target behind the car (`cos_eta < 0`) steers fully whatever the angle, and so does an angle
/// beyond `max_steer`, told by comparing `|num / den|` with its tangent. Only the rest needs an
/// arctangent, and with a positive denominator `atan` of the quotient is cheaper than `atan2`.
/// This runs at every simulated tick of every planned branch.
#[inline]
fn pursuit_angle(num: f64, den: f64, cos_eta: f64, max_steer: f64, tan_max_steer: f64) -> f64 {
    if cos_eta < 0.0 {
        // Unused: finish_steer_toward steers fully toward the side of the target.
        max_steer
    } else if den > 0.0 {
        if num.abs() >= tan_max_steer * den {
            max_steer.copysign(num)
        } else {
            (num / den).atan()
        }
    } else {
        num.atan2(den)
    }
}

/// Eigenvalues of the linearised lateral dynamics (eq. 9) about straight driving at speed `v`,
/// state `[y, theta, delta]`: the roots of eq. 10. All have negative real parts iff eq. 12
/// holds (and `v > 0`).
pub fn pure_pursuit_linear_poles(
    wheelbase: f64,
    steer_tau: f64,
    v: f64,
    lookahead: f64,
    anchor: f64,
) -> [Complex<f64>; 3] {
    let k = steer_tau * lookahead * (0.5 * lookahead + anchor);
    #[rustfmt::skip]
    let a = Matrix3::new(
        0.0, v, 0.0,
        0.0, 0.0, v / wheelbase,
        -wheelbase / k, -wheelbase * (lookahead + anchor) / k, -1.0 / steer_tau,
    );
    let ev = a.complex_eigenvalues();
    [ev[0], ev[1], ev[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn straight() -> RefPath {
        RefPath::new(vec![[0.0, 0.0], [100.0, 0.0]]).expect("valid path")
    }

    fn steer_from(y: f64, theta: f64) -> f64 {
        let params = VehicleParams::default();
        let mut pp = PurePursuit::with_default_anchor(&params);
        let path = straight();
        let state = CarState {
            x: 10.0,
            y,
            theta,
            v: 2.0,
            delta: 0.0,
        };
        let progress = path.project(state.x, state.y, 0);
        pp.steer(&state, &path, &progress, 2.0).steer
    }

    #[test]
    fn the_shortcut_angle_steers_as_the_clamped_atan2_does() {
        // Over bearings all round and denominators of either sign, the law's steering after
        // `finish_steer_toward` is what `atan2` then the clamp gave, to a unit in the last place.
        let max = VehicleParams::default().max_steer;
        let tan_max = saturation_tangent(max);
        for i in 0..720 {
            let eta = (i as f64 - 360.0).to_radians() * 0.5 + 1e-3;
            let (sin_eta, cos_eta) = eta.sin_cos();
            for den_scale in [-2.0, -0.1, 0.05, 0.5, 1.5, 6.0] {
                let (num, den) = (2.0 * sin_eta, den_scale + cos_eta);
                let fast = finish_steer_toward(
                    pursuit_angle(num, den, cos_eta, max, tan_max),
                    sin_eta,
                    cos_eta,
                    max,
                );
                let slow = finish_steer_toward(num.atan2(den), sin_eta, cos_eta, max);
                assert!(
                    (fast - slow).abs() <= 4.0 * f64::EPSILON,
                    "eta {eta}, den {den}: {fast} against {slow}"
                );
            }
        }
        // NaN stays NaN, which finish_steer_toward turns into straight ahead.
        assert!(pursuit_angle(f64::NAN, 1.0, 1.0, max, tan_max).is_nan());
        assert_eq!(saturation_tangent(2.0), f64::INFINITY);
    }

    #[test]
    fn the_lookahead_follows_eq_13_and_is_continuous() {
        assert_eq!(lookahead_distance(0.0), 3.0);
        assert_eq!(lookahead_distance(1.33), 3.0);
        assert!((lookahead_distance(1.34) - 3.0016).abs() < 1e-12);
        assert!((lookahead_distance(2.0) - 4.48).abs() < 1e-12);
        assert_eq!(lookahead_distance(5.359_999), 12.0);
        assert_eq!(lookahead_distance(5.36), 12.0);
        assert_eq!(lookahead_distance(40.0), 12.0);
        // Continuous and monotone: no jump anywhere on a fine grid.
        let mut prev = lookahead_distance(0.0);
        for k in 1..=10_000 {
            let l = lookahead_distance(k as f64 * 0.001);
            assert!(
                l >= prev && l - prev < 0.003,
                "jump at {}",
                k as f64 * 0.001
            );
            prev = l;
        }
        assert_eq!(lookahead_distance(f64::NAN), 3.0);
    }

    #[test]
    fn a_car_left_of_the_path_steers_right_and_one_right_of_it_steers_left() {
        assert!(steer_from(2.0, 0.0) < 0.0);
        assert!(steer_from(-2.0, 0.0) > 0.0);
        // Heading away from the path on either side: still toward it.
        assert!(steer_from(2.0, 0.5) < 0.0);
        assert!(steer_from(-2.0, -0.5) > 0.0);
        // On the path and aligned: straight ahead.
        assert_eq!(steer_from(0.0, 0.0), 0.0);
    }

    #[test]
    fn a_path_behind_the_car_gets_full_lock_toward_its_side() {
        let max = VehicleParams::default().max_steer;
        // Heading (almost) west 1 m north of an eastbound path: the lookahead point is behind
        // and to the south, which is the car's left, so full left lock; mirrored, full right.
        assert_eq!(steer_from(1.0, std::f64::consts::PI - 0.01), max);
        assert_eq!(steer_from(-1.0, -std::f64::consts::PI + 0.01), -max);
    }

    #[test]
    fn the_stability_margin_is_reported_when_v_tau_exceeds_the_lookahead_plus_anchor() {
        let sluggish = VehicleParams {
            steer_tau: 2.0,
            ..VehicleParams::default()
        };
        let mut pp = PurePursuit::new(&sluggish, 1.0).expect("valid anchor");
        let path = straight();
        let state = CarState {
            x: 10.0,
            y: 0.0,
            theta: 0.0,
            v: 3.0,
            delta: 0.0,
        };
        let progress = path.project(state.x, state.y, 0);
        // L_fw(1) = 3, v tau - l_fw = 6 - 1 = 5 > 3.
        let out = pp.steer(&state, &path, &progress, 1.0);
        assert_eq!(
            out.margin,
            Some(MarginViolation {
                lookahead: 3.0,
                v: 3.0,
                tau: 2.0,
                anchor: 1.0
            })
        );
        // With the default tau = 0.1 the margin holds at any speed the car reaches.
        let mut pp = PurePursuit::with_default_anchor(&VehicleParams::default());
        assert_eq!(pp.steer(&state, &path, &progress, 1.0).margin, None);
    }

    #[test]
    fn the_linearised_poles_are_stable_exactly_when_eq_12_holds() {
        // tau = 1, l_fw = 1, L_fw = 3: eq. 12 holds for v < 4.
        for (v, stable) in [(1.0, true), (3.9, true), (4.1, false), (6.0, false)] {
            let poles = pure_pursuit_linear_poles(2.0, 1.0, v, 3.0, 1.0);
            let all_left = poles.iter().all(|p| p.re < 0.0);
            assert_eq!(all_left, stable, "v = {v}: {poles:?}");
        }
    }

    #[test]
    fn a_negative_or_nan_anchor_is_refused() {
        let p = VehicleParams::default();
        assert!(PurePursuit::new(&p, -1.0).is_err());
        assert!(PurePursuit::new(&p, f64::NAN).is_err());
    }
}
