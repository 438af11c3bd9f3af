//! The PI speed controller (SPEC 3, eq. 14) with anti-windup and the acceleration clamp.
//!
//! ```text
//! u = kp (b v_cmd - v) + ki integral(v_cmd - v)
//! ```
//!
//! `b` is a set-point weight. With `b = 1` this is eq. 14 exactly; the default is `b = 0.8`,
//! and here is why. The closed loop with the plant `Kn / (tau_v s + 1)` is
//! `V/V_cmd = Kn (b kp s + ki) / (tau_v s^2 + (1 + Kn kp) s + Kn ki)`: the poles (eq. 19) do not
//! depend on `b`, the zero at `-ki / (b kp)` does. With the default gains the poles are about
//! -0.25 and -0.65, and at `b = 1` the zero sits at -0.2, slower than both poles, which makes a
//! step overshoot by about 6.8 % although both poles are real: more than the 3 % SPEC 3 asks.
//! At `b = ki / (kp |p_slow|)`, 0.79 to 0.81 over 0 to 3 m/s, the zero cancels the slow pole and
//! the step response is that of the fast pole alone: monotone, 2 % settling in about 6 s
//! (against 12 s, with the overshoot, at `b = 1`). The default 0.8 sits there; lower values
//! are monotone too but slower. Set `setpoint_weight = 1` for the literal eq. 14.
//!
//! Tracking a profile ([`SpeedController::throttle_with_feedforward`]) is a different use: the
//! reference is smooth, so there is no step to overshoot, and the job is to follow ramps. There
//! the throttle is the inverse model's `u` for the reference (`v_cmd`, `a_cmd`) plus
//! `kp e + ki integral(e)` on the full error (`b = 1`): with an exact model the integral stays
//! near zero and the car follows the ramp without lag; with a wrong one the PI corrects. (A
//! set-point weight below 1 would make the integral carry `kp (1 - b) v` at every speed, which
//! it can only build slowly during a ramp.)
//!
//! Anti-windup is conditional integration: the integral does not grow while the output is
//! beyond the throttle range of the acceleration clamp in the direction the error pushes. The
//! output is clamped to that range, so the plant's own clamp never sees a larger command.

use super::{preamble, throttle_limits, usable_accel, usable_dt, SpeedController};
use crate::ConfigError;
use nalgebra::Complex;
use vehicle::{throttle_for_accel, VehicleParams};

/// PI gains and set-point weight (module doc).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PiGains {
    /// Proportional gain, throttle per m/s.
    pub kp: f64,
    /// Integral gain, throttle per m.
    pub ki: f64,
    /// Set-point weight `b` of the proportional term, in [0, 1]; 1 is eq. 14.
    pub setpoint_weight: f64,
}

impl Default for PiGains {
    /// kp = 0.2, ki = 0.04 (SPEC 3: the paper's printed pair is swapped), b = 0.8.
    fn default() -> Self {
        Self {
            kp: 0.2,
            ki: 0.04,
            setpoint_weight: 0.8,
        }
    }
}

/// The PI controller of the module doc.
#[derive(Debug, Clone, PartialEq)]
pub struct Pi {
    gains: PiGains,
    params: VehicleParams,
    /// Integral of the speed error, m.
    integral: f64,
    /// False until the first call after a reset, which sets the integral bumplessly.
    primed: bool,
    /// Whether the last call tracked with feed-forward.
    tracking: bool,
}

impl Pi {
    /// A PI controller for a car with `params`; refuses negative or non-finite gains and a
    /// set-point weight outside [0, 1].
    pub fn new(params: &VehicleParams, gains: PiGains) -> Result<Self, ConfigError> {
        ConfigError::check_non_negative("kp", gains.kp)?;
        ConfigError::check_non_negative("ki", gains.ki)?;
        ConfigError::check_non_negative("setpoint_weight", gains.setpoint_weight)?;
        if gains.setpoint_weight > 1.0 {
            return Err(ConfigError::OutOfRange {
                field: "setpoint_weight",
                value: gains.setpoint_weight,
                range: "[0, 1]",
            });
        }
        Ok(Self {
            gains,
            params: *params,
            integral: 0.0,
            primed: false,
            tracking: false,
        })
    }

    /// The controller with [`PiGains::default`].
    pub fn with_default_gains(params: &VehicleParams) -> Self {
        Self {
            gains: PiGains::default(),
            params: *params,
            integral: 0.0,
            primed: false,
            tracking: false,
        }
    }

    /// The gains in use.
    pub fn gains(&self) -> PiGains {
        self.gains
    }

    /// The closed-loop poles with these gains at speed `v` (see [`pi_closed_loop_poles`]).
    pub fn poles(&self, v: f64) -> [Complex<f64>; 2] {
        pi_closed_loop_poles(&self.params, self.gains.kp, self.gains.ki, v)
    }

    /// What changes as it runs (see [`super::SpeedMemory`]).
    pub fn memory(&self) -> PiMemory {
        PiMemory {
            integral: self.integral,
            primed: self.primed,
            tracking: self.tracking,
        }
    }

    /// Takes up the state `memory` holds; gains and parameters stay.
    pub fn resume(&mut self, memory: &PiMemory) {
        self.integral = memory.integral;
        self.primed = memory.primed;
        self.tracking = memory.tracking;
    }
}

/// The state of a [`Pi`] without its gains and parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiMemory {
    integral: f64,
    primed: bool,
    tracking: bool,
}

impl Pi {
    /// The law of the module doc; `a_cmd` is `Some` when tracking with feed-forward.
    fn law(&mut self, v_cmd: f64, a_cmd: Option<f64>, v: f64, dt: f64) -> f64 {
        let v_cmd = match preamble(&self.params, v_cmd, v) {
            Ok(v_cmd) => v_cmd,
            Err(u) => {
                // Standstill (or no speed): restart bumplessly from rest afterwards.
                self.reset();
                return u;
            }
        };
        if a_cmd.is_some() != self.tracking {
            // The integral means something else in the other use: restart bumplessly.
            self.tracking = a_cmd.is_some();
            self.primed = false;
        }
        let PiGains { kp, ki, .. } = self.gains;
        let (b, direct) = match a_cmd {
            Some(a) => (
                1.0,
                throttle_for_accel(&self.params, v_cmd, usable_accel(a)),
            ),
            None => (self.gains.setpoint_weight, 0.0),
        };
        if !self.primed {
            // At v_cmd = v (and no acceleration) the output should hold v.
            let hold = throttle_for_accel(&self.params, v, 0.0);
            let needed = if a_cmd.is_some() {
                0.0
            } else {
                hold - kp * (b - 1.0) * v
            };
            self.integral = if ki > 0.0 { needed / ki } else { 0.0 };
            self.primed = true;
        }
        let e = v_cmd - v;
        let proportional = kp * (b * v_cmd - v) + direct;
        let (lo, hi) = throttle_limits(&self.params, v);
        let integrated = self.integral + e * usable_dt(dt);
        let mut u = proportional + ki * integrated;
        if (u > hi && e > 0.0) || (u < lo && e < 0.0) {
            // Saturated and the error pushes further in: hold the integral (anti-windup).
            u = proportional + ki * self.integral;
        } else {
            self.integral = integrated;
        }
        u.clamp(lo, hi)
    }
}

impl SpeedController for Pi {
    fn throttle(&mut self, v_cmd: f64, v: f64, dt: f64) -> f64 {
        self.law(v_cmd, None, v, dt)
    }

    fn throttle_with_feedforward(&mut self, v_cmd: f64, a_cmd: f64, v: f64, dt: f64) -> f64 {
        self.law(v_cmd, Some(a_cmd), v, dt)
    }

    fn reset(&mut self) {
        self.integral = 0.0;
        self.primed = false;
    }
}

/// Roots of the closed-loop characteristic polynomial `tau_v s^2 + (1 + Kn(v) kp) s + Kn(v) ki`
/// (eq. 19) at speed `v`; the first is the one nearer the imaginary axis. With the default car
/// and gains they are near -0.25 and -0.65.
pub fn pi_closed_loop_poles(params: &VehicleParams, kp: f64, ki: f64, v: f64) -> [Complex<f64>; 2] {
    let kn = params.kn_at(v);
    let (a, b, c) = (params.speed_tau, 1.0 + kn * kp, kn * ki);
    let disc = b * b - 4.0 * a * c;
    let re = -b / (2.0 * a);
    if disc >= 0.0 {
        let d = disc.sqrt() / (2.0 * a);
        [Complex::new(re + d, 0.0), Complex::new(re - d, 0.0)]
    } else {
        let d = (-disc).sqrt() / (2.0 * a);
        [Complex::new(re, d), Complex::new(re, -d)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_gains_put_the_poles_near_minus_0_25_and_minus_0_65() {
        let p = VehicleParams::default();
        let [slow, fast] = pi_closed_loop_poles(&p, 0.2, 0.04, 0.0);
        assert_eq!((slow.im, fast.im), (0.0, 0.0));
        assert!((slow.re + 0.25).abs() < 0.01, "slow pole {slow}");
        assert!((fast.re + 0.65).abs() < 0.01, "fast pole {fast}");
        // Both beyond the paper's sigma1 = 0.224 over the whole speed range.
        for v in [0.0, 2.0, 4.0] {
            assert!(Pi::with_default_gains(&p)
                .poles(v)
                .iter()
                .all(|s| s.re < -0.224));
        }
    }

    #[test]
    fn the_printed_gains_of_the_paper_give_lightly_damped_complex_poles() {
        // kp = 0.04, ki = 0.2: damping ratio near 0.14 (SPEC 3), i.e. the pair is swapped.
        let [s, _] = pi_closed_loop_poles(&VehicleParams::default(), 0.04, 0.2, 0.0);
        let zeta = -s.re / s.norm();
        assert!(s.im != 0.0 && (zeta - 0.14).abs() < 0.02, "zeta = {zeta}");
    }

    #[test]
    fn the_output_stays_inside_the_acceleration_clamp_range() {
        let p = VehicleParams::default();
        let mut pi = Pi::with_default_gains(&p);
        let (lo, hi) = throttle_limits(&p, 0.0);
        assert_eq!(pi.throttle(100.0, 0.0, 0.04), hi);
        pi.reset();
        let u = pi.throttle(0.0, 3.0, 0.04);
        assert!(u >= throttle_limits(&p, 3.0).0 && u < 0.0);
        assert!(lo < 0.0);
    }

    #[test]
    fn the_integral_does_not_wind_up_while_saturated() {
        let p = VehicleParams::default();
        let mut pi = Pi::with_default_gains(&p);
        for _ in 0..1000 {
            pi.throttle(100.0, 0.0, 0.04);
        }
        assert_eq!(pi.integral, 0.0);
    }

    #[test]
    fn the_first_call_holds_the_current_speed_when_the_command_equals_it() {
        let p = VehicleParams::default();
        let mut pi = Pi::with_default_gains(&p);
        let u = pi.throttle(3.0, 3.0, 0.04);
        assert!((u - throttle_for_accel(&p, 3.0, 0.0)).abs() < 1e-12);
    }

    #[test]
    fn a_stop_command_at_standstill_holds_the_brakes_and_clears_the_integral() {
        let p = VehicleParams::default();
        let mut pi = Pi::with_default_gains(&p);
        pi.throttle(3.0, 2.9, 0.04);
        assert!(pi.integral > 0.0);
        let u = pi.throttle(0.0, 0.0, 0.04);
        assert!(u < 0.0);
        assert_eq!(pi.integral, 0.0);
        assert!(!pi.primed);
        assert_eq!(pi.throttle(f64::NAN, 0.0, 0.04), u);
        assert!(pi.throttle(1.0, f64::NAN, 0.04) < -1e6);
    }

    #[test]
    fn tracking_with_an_exact_model_needs_no_integral() {
        let p = VehicleParams::default();
        let mut pi = Pi::with_default_gains(&p);
        // On the reference, accelerating at 1 m/s^2: the output is the model's throttle.
        let u = pi.throttle_with_feedforward(2.0, 1.0, 2.0, 0.04);
        assert!((u - throttle_for_accel(&p, 2.0, 1.0)).abs() < 1e-12);
        assert_eq!(pi.integral, 0.0);
        // Switching back to the plain law restarts bumplessly: holds the speed.
        let u = pi.throttle(2.0, 2.0, 0.04);
        assert!((u - throttle_for_accel(&p, 2.0, 0.0)).abs() < 1e-12);
    }

    #[test]
    fn bad_gains_are_refused() {
        let p = VehicleParams::default();
        assert!(Pi::new(
            &p,
            PiGains {
                kp: -0.1,
                ..PiGains::default()
            }
        )
        .is_err());
        assert!(Pi::new(
            &p,
            PiGains {
                ki: f64::NAN,
                ..PiGains::default()
            }
        )
        .is_err());
        assert!(Pi::new(
            &p,
            PiGains {
                setpoint_weight: 1.5,
                ..PiGains::default()
            }
        )
        .is_err());
        assert!(Pi::new(&p, PiGains::default()).is_ok());
    }
}
