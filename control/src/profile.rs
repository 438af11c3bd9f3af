//! The reference speed along one branch (SPEC 4, the paper's section 4.5).
//!
//! A branch of length `D` is driven from the current speed `v0` as ramp -> coast -> brake:
//! - ramp: constant acceleration `a_accel` from `v0` up to `v_coast` (or constant deceleration
//!   `a_decel` down to it when `v0` is faster), as a function of distance,
//!   `v(s)^2 = v0^2 +- 2 a s`;
//! - coast at `v_coast`;
//! - brake over the last `b(v_coast)` metres so the reference is exactly 0 at `s = D`, by
//!   constant deceleration in distance, `v(s) = v_coast sqrt((D - s) / b)`, which decreases
//!   monotonically to 0.
//!
//! The braking length is `b(v) = max(f(v), v^2 / (2 a_decel))`, `f` the fit of eq. 34. The fit
//! includes the car's lag (its `1.23 v` term is like a 1.2 s reaction), so braking starts early
//! enough for the car, not only the reference, to stop near `D`; the maximum with the ideal
//! distance only matters below about 0.44 m/s, where the fit drops under it (and, at `a0 < 0`,
//! below zero), so the reference never asks for more than `a_decel`.
//!
//! `v_coast` follows eq. 32 / 33 with these distances: if the ramp to `v_max`, `t_min` of
//! coasting and braking fit in `D`, `v_coast = v_max` and the coast takes up the rest; otherwise
//! `v_coast` solves `ramp(v) + v t_min + b(v) = D` by bisection on [0, v_max] (the left side
//! grows with `v`). The ramp distance is eq. 32's `(v^2 - v0^2) / (2 a_accel)` when speeding
//! up and `(v0^2 - v^2) / (2 a_decel)` when slowing down (the paper writes only the first).
//! If even braking straight from `v0` at `a_decel` needs more than `D`, the reference brakes
//! from `v0` over the whole branch, harder than `a_decel` ([`SpeedProfile::is_feasible`] is
//! then false): still at rest at `D`. Every profile ends at rest (SPEC 4's safety invariant).

/// Coefficients of eq. 34: `f(v) = v^2 / (2 A) + A2 v^2 + A1 v + A0`.
const A2: f64 = -0.0252;
const A1: f64 = 1.2344;
const A0: f64 = -0.5347;

/// The accelerating ramp never asks for less than this, m/s (or `v_coast` if lower): a
/// reference that is a function of distance is exactly `v0 = 0` at `s = 0`, so a car at rest
/// would wait there for ever. Starting the ramp at a walking pace costs a few centimetres of
/// ramp (0.08 m at 1.5 m/s^2).
pub const START_SPEED: f64 = 0.5;

/// Smallest acceleration or deceleration [`SpeedProfile::plan`] works with, m/s^2: a
/// non-positive or NaN rate becomes this, so the maths stays finite.
const MIN_RATE: f64 = 1e-3;

/// The braking-distance fit of eq. 34, clamped at 0 (its `a0 < 0` makes it negative at low
/// speed). NaN or negative speeds read as 0.
pub fn braking_distance(v: f64, a_decel: f64) -> f64 {
    let v = if v.is_nan() { 0.0 } else { v.max(0.0) };
    (v * v / (2.0 * a_decel) + A2 * v * v + A1 * v + A0).max(0.0)
}

/// A planned ramp -> coast -> brake reference speed over distance `d` (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedProfile {
    /// Branch length `D`, m.
    pub d: f64,
    /// Speed at the start, m/s.
    pub v0: f64,
    /// Coast speed, m/s.
    pub v_coast: f64,
    /// Signed ramp rate, m/s^2 (negative when slowing down to `v_coast`).
    ramp_rate: f64,
    /// Distance where the ramp ends and the coast starts, m.
    ramp_end: f64,
    /// Distance where braking starts, m.
    brake_start: f64,
    /// Whether braking stays within `a_decel`.
    feasible: bool,
}

impl SpeedProfile {
    /// Plans the profile (eq. 32 / 33). Inputs are sanitised rather than refused: NaN or
    /// negative distances and speeds read as 0, rates below 1e-3 m/s^2 as 1e-3, a NaN `t_min`
    /// as 0.
    pub fn plan(d: f64, v0: f64, v_max: f64, a_accel: f64, a_decel: f64, t_min: f64) -> Self {
        let nonneg = |x: f64| if x.is_nan() { 0.0 } else { x.max(0.0) };
        let rate = |x: f64| {
            if x.is_nan() {
                MIN_RATE
            } else {
                x.max(MIN_RATE)
            }
        };
        let (d, v0, v_max, t_min) = (nonneg(d), nonneg(v0), nonneg(v_max), nonneg(t_min));
        let (a_accel, a_decel) = (rate(a_accel), rate(a_decel));
        let d = if d.is_finite() { d } else { 0.0 };
        let v0 = if v0.is_finite() { v0 } else { 0.0 };
        let v_max = if v_max.is_finite() { v_max } else { v0 };

        let ramp = |v: f64| {
            if v >= v0 {
                (v * v - v0 * v0) / (2.0 * a_accel)
            } else {
                (v0 * v0 - v * v) / (2.0 * a_decel)
            }
        };
        let brake = |v: f64| braking_distance(v, a_decel).max(v * v / (2.0 * a_decel));
        let need = |v: f64| ramp(v) + v * t_min + brake(v);

        if v0 * v0 / (2.0 * a_decel) > d {
            // Cannot stop in D at a_decel: brake from v0 over the whole branch.
            return Self {
                d,
                v0,
                v_coast: 0.0,
                ramp_rate: 0.0,
                ramp_end: 0.0,
                brake_start: 0.0,
                feasible: false,
            };
        }
        let v_coast = if need(v_max) < d {
            v_max // eq. 32
        } else {
            // eq. 33: need(0) = v0^2 / (2 a_decel) <= d <= need(v_max).
            let (mut lo, mut hi) = (0.0, v_max);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if need(mid) <= d {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo
        };
        let ramp_rate = if v_coast >= v0 { a_accel } else { -a_decel };
        let ramp_end = ramp(v_coast).min(d);
        let brake_start = (d - brake(v_coast)).max(ramp_end);
        Self {
            d,
            v0,
            v_coast,
            ramp_rate,
            ramp_end,
            brake_start,
            feasible: true,
        }
    }

    /// The reference speed at travelled distance `s`; before the start as at the start, 0 at and
    /// beyond `d` (and for NaN).
    pub fn speed_at(&self, s: f64) -> f64 {
        if s.is_nan() || s >= self.d {
            return 0.0;
        }
        let s = s.max(0.0);
        if s >= self.brake_start {
            let (v, len) = if self.feasible {
                (self.v_coast, self.d - self.brake_start)
            } else {
                (self.v0, self.d)
            };
            return v * ((self.d - s) / len).sqrt();
        }
        if s < self.ramp_end {
            let v = (self.v0 * self.v0 + 2.0 * self.ramp_rate * s)
                .max(0.0)
                .sqrt();
            return if self.ramp_rate > 0.0 {
                v.max(START_SPEED.min(self.v_coast))
            } else {
                v
            };
        }
        self.v_coast
    }

    /// The reference's acceleration in time, `dv/dt = v dv/ds`, m/s^2, at travelled distance
    /// `s`, for feed-forward: the ramp rate on the ramp (0 where the start speed floors it), 0
    /// when coasting and at rest, the constant deceleration of the braking segment.
    pub fn accel_at(&self, s: f64) -> f64 {
        if s.is_nan() || s >= self.d {
            return 0.0;
        }
        let s = s.max(0.0);
        if s >= self.brake_start {
            let (v, len) = if self.feasible {
                (self.v_coast, self.d - self.brake_start)
            } else {
                (self.v0, self.d)
            };
            return -v * v / (2.0 * len);
        }
        if s < self.ramp_end {
            let floor = START_SPEED.min(self.v_coast);
            let v2 = self.v0 * self.v0 + 2.0 * self.ramp_rate * s;
            return if self.ramp_rate > 0.0 && v2 < floor * floor {
                0.0
            } else {
                self.ramp_rate
            };
        }
        0.0
    }

    /// The feed-forward acceleration for a car at speed `v` at travelled distance `s`, for a
    /// control tick of `dt` seconds: [`SpeedProfile::accel_at`], except that on the ramp it
    /// asks for no more than takes the car to the speed the ramp heads for (`v_coast`) within
    /// the tick, and for none once the car is there.
    ///
    /// The ramp is a function of distance, so its acceleration in time holds only while the car
    /// advances along the path at the reference speed. One that does not (turning round behind
    /// the start of a leg, its projection held at the start) was pushed on for as long as it
    /// stayed there: measured, 0.9 s at 1.5 m/s^2 took a car from 4.0 to 4.9 m/s, past its top
    /// speed, while the reference said 4.0. And a ramp shorter than a tick's travel (a few
    /// centimetres from 3.975 to 4 m/s) was fed forward for the whole tick.
    pub fn feedforward_at(&self, s: f64, v: f64, dt: f64) -> f64 {
        let a = self.accel_at(s);
        let on_ramp = !s.is_nan() && s < self.ramp_end && s < self.brake_start;
        if !on_ramp || dt.is_nan() || dt <= 0.0 || v.is_nan() {
            return a;
        }
        let to_coast = (self.v_coast - v) / dt;
        if a > 0.0 {
            a.min(to_coast.max(0.0))
        } else {
            a.max(to_coast.min(0.0))
        }
    }

    /// Where braking starts, m.
    pub fn brake_start(&self) -> f64 {
        self.brake_start
    }

    /// Where the ramp ends, m.
    pub fn ramp_end(&self) -> f64 {
        self.ramp_end
    }

    /// False when the car is too fast to stop within `d` at `a_decel`; the reference then
    /// brakes harder than that (module doc).
    pub fn is_feasible(&self) -> bool {
        self.feasible
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const A_ACC: f64 = 1.5;
    const A_DEC: f64 = 3.0;
    const T_MIN: f64 = 0.5;

    #[test]
    fn the_feed_forward_on_the_ramp_never_asks_past_the_coast_speed() {
        let dt = 0.04;
        let up = SpeedProfile::plan(40.0, 1.0, 4.0, A_ACC, A_DEC, T_MIN);
        assert_eq!(up.feedforward_at(1.0, 2.0, dt), A_ACC);
        assert_eq!(up.feedforward_at(1.0, 4.0, dt), 0.0);
        assert_eq!(up.feedforward_at(1.0, 4.5, dt), 0.0);
        // 2 cm/s short of the coast speed: 0.5 m/s^2 gets there in the tick.
        assert!((up.feedforward_at(1.0, 3.98, dt) - 0.5).abs() < 1e-9);
        let down = SpeedProfile::plan(40.0, 4.0, 2.0, A_ACC, A_DEC, T_MIN);
        assert_eq!(down.feedforward_at(0.5, 3.5, dt), -A_DEC);
        assert_eq!(down.feedforward_at(0.5, 2.0, dt), 0.0);
        // Braking to rest is fed forward at any speed, and the coast has none.
        let brake = up.brake_start() + 1.0;
        assert!(up.accel_at(brake) < 0.0);
        assert_eq!(up.feedforward_at(brake, 1.0, dt), up.accel_at(brake));
        assert_eq!(up.feedforward_at(up.ramp_end() + 1.0, 4.0, dt), 0.0);
    }

    #[test]
    fn the_braking_distance_follows_eq_34_and_is_clamped_at_zero() {
        // f(3) = 9/6 - 0.2268 + 3.7032 - 0.5347
        assert!((braking_distance(3.0, 3.0) - (1.5 - 0.2268 + 3.7032 - 0.5347)).abs() < 1e-12);
        assert_eq!(braking_distance(0.0, 3.0), 0.0);
        assert_eq!(braking_distance(0.3, 3.0), 0.0); // the raw fit is -0.16 there
        assert_eq!(braking_distance(f64::NAN, 3.0), 0.0);
        assert!(braking_distance(0.5, 3.0) > 0.0);
    }

    #[test]
    fn a_long_branch_coasts_at_v_max_by_eq_32() {
        let p = SpeedProfile::plan(50.0, 0.0, 3.0, A_ACC, A_DEC, T_MIN);
        assert!(p.is_feasible());
        assert_eq!(p.v_coast, 3.0);
        assert!((p.ramp_end() - 3.0).abs() < 1e-12); // 9 / (2 * 1.5)
        assert!((p.brake_start() - (50.0 - braking_distance(3.0, A_DEC))).abs() < 1e-12);
        assert_eq!(p.speed_at(20.0), 3.0);
        assert!((p.speed_at(1.5) - (2.0 * A_ACC * 1.5f64).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_short_branch_solves_eq_33_for_a_lower_coast_speed() {
        let (d, v0) = (4.0, 0.5);
        let p = SpeedProfile::plan(d, v0, 3.0, A_ACC, A_DEC, T_MIN);
        assert!(p.v_coast < 3.0 && p.v_coast > v0);
        let v = p.v_coast;
        let lhs = (v * v - v0 * v0) / (2.0 * A_ACC) + v * T_MIN + braking_distance(v, A_DEC);
        assert!((lhs - d).abs() < 1e-9, "eq. 33 residual {}", lhs - d);
        // The coast lasts exactly t_min.
        assert!(((p.brake_start() - p.ramp_end()) / v - T_MIN).abs() < 1e-9);
    }

    #[test]
    fn a_car_faster_than_v_max_slows_down_to_the_coast_speed() {
        let p = SpeedProfile::plan(40.0, 4.0, 2.0, A_ACC, A_DEC, T_MIN);
        assert_eq!(p.v_coast, 2.0);
        assert!((p.ramp_end() - (16.0 - 4.0) / (2.0 * A_DEC)).abs() < 1e-12);
        assert!(p.speed_at(1.0) < 4.0 && p.speed_at(1.0) > 2.0);
    }

    #[test]
    fn a_car_too_fast_to_stop_in_d_gets_a_harder_reference_that_still_ends_at_rest() {
        let p = SpeedProfile::plan(1.0, 4.0, 4.0, A_ACC, A_DEC, T_MIN);
        assert!(!p.is_feasible());
        assert_eq!(p.speed_at(0.0), 4.0);
        assert!((p.speed_at(0.75) - 2.0).abs() < 1e-12);
        assert_eq!(p.speed_at(1.0), 0.0);
    }

    #[test]
    fn degenerate_inputs_give_a_profile_at_rest() {
        let p = SpeedProfile::plan(f64::NAN, f64::NAN, 3.0, -1.0, 0.0, f64::NAN);
        assert_eq!(p.speed_at(0.0), 0.0);
        assert_eq!(p.speed_at(f64::NAN), 0.0);
        let p = SpeedProfile::plan(0.0, 2.0, 3.0, A_ACC, A_DEC, T_MIN);
        assert_eq!(p.speed_at(0.0), 0.0);
    }

    proptest! {
        #[test]
        fn every_profile_reaches_rest_within_d(
            d in 0.0f64..80.0, v0 in 0.0f64..5.0, v_max in 0.0f64..5.0,
            a_accel in 0.3f64..3.0, a_decel in 0.5f64..5.0, t_min in 0.0f64..2.0,
        ) {
            let p = SpeedProfile::plan(d, v0, v_max, a_accel, a_decel, t_min);
            prop_assert_eq!(p.speed_at(d), 0.0);
            prop_assert_eq!(p.speed_at(d + 1.0), 0.0);
            prop_assert!(p.v_coast <= v_max.max(0.0) + 1e-12);
            let top = v0.max(v_max);
            let mut prev = f64::INFINITY;
            let n = 400;
            for k in 0..=n {
                let s = d * k as f64 / n as f64;
                let v = p.speed_at(s);
                prop_assert!(v.is_finite() && (0.0..=top + 1e-9).contains(&v), "v({s}) = {v}");
                if p.is_feasible() {
                    // Never asks for more braking than a_decel can deliver before d.
                    prop_assert!(v * v <= 2.0 * a_decel * (d - s) + 1e-9, "v({s}) = {v}");
                }
                if s >= p.brake_start() {
                    prop_assert!(v <= prev + 1e-12, "braking not monotone at {s}");
                    prev = v;
                }
            }
        }
    }
}
