//! Speed control: the two controllers of SPEC 3 behind one trait.
//!
//! Both output the plant's gas/brake command `u` and respect the acceleration clamp: `u` is
//! kept in the range that [`vehicle::throttle_for_accel`] maps to `[-max_decel, max_accel]`
//! at the current speed, so the controllers' anti-windup knows when the car cannot follow;
//! near the top speed the upper end shrinks ([`top_accel`], a speed governor) so the car
//! never passes `max_speed`.
//! The hot path uses [`AnySpeedController`], an enum that dispatches by `match`.
//!
//! Shared behaviour, in [`SpeedController::throttle`] of both:
//! - Standstill hold: with a zero (or negative) command and the car below
//!   [`STANDSTILL_SPEED`], the output is full braking and the controller's memory is cleared.
//!   A PI integrator left positive at the end of a stop would otherwise creep the car forward,
//!   and every profile ends at rest (SPEC 4).
//! - Bad inputs do not panic: a NaN command is read as "stop", a NaN speed gives full braking,
//!   a non-positive or NaN `dt` skips the controller's time-dependent update for that call.
//! - After [`SpeedController::reset`] the first call starts bumpless from the measured speed:
//!   if the command equals the speed, the output holds it. A branch simulated from a tree node
//!   at speed `v` then starts as if the car had been cruising at `v`.

mod fuzzy;
mod pi;

pub use fuzzy::{fuzzy_inference, Fuzzy, FuzzyConfig, FuzzyMemory, FuzzyRules};
pub use pi::{pi_closed_loop_poles, Pi, PiGains, PiMemory};

use vehicle::{throttle_for_accel, VehicleParams, FULL_BRAKE_THROTTLE};

/// Below this speed, m/s, a stop command holds the brakes (see the module doc).
pub const STANDSTILL_SPEED: f64 = 0.05;

/// A longitudinal controller.
pub trait SpeedController {
    /// The throttle `u` for the plant, given the commanded speed `v_cmd`, the measured speed `v`
    /// and the control period `dt` since the last call: the controller's law alone (SPEC 3), as
    /// in a step test.
    fn throttle(&mut self, v_cmd: f64, v: f64, dt: f64) -> f64;
    /// The throttle for tracking a speed reference that also gives its own acceleration
    /// `a_cmd` (m/s^2), as a profile does: the inverse speed model turns the reference into a
    /// feed-forward throttle and the controller's law corrects what the model gets wrong.
    /// Feedback alone lags a ramp by about `a_cmd` times the loop's time constant (1.5 s for
    /// the default PI), which at the end of a branch means stopping metres past it. Switching
    /// between this and [`SpeedController::throttle`] restarts the controller bumplessly.
    fn throttle_with_feedforward(&mut self, v_cmd: f64, a_cmd: f64, v: f64, dt: f64) -> f64;
    /// Forgets the controller's memory; the next call starts bumpless (see the module doc).
    fn reset(&mut self);
}

/// Either speed controller, dispatched by `match` (no trait object on the hot path).
#[derive(Debug, Clone, PartialEq)]
pub enum AnySpeedController {
    /// PI, eq. 14.
    Pi(Pi),
    /// Fuzzy, section 4.4.
    Fuzzy(Fuzzy),
}

impl SpeedController for AnySpeedController {
    fn throttle(&mut self, v_cmd: f64, v: f64, dt: f64) -> f64 {
        match self {
            Self::Pi(c) => c.throttle(v_cmd, v, dt),
            Self::Fuzzy(c) => c.throttle(v_cmd, v, dt),
        }
    }

    fn throttle_with_feedforward(&mut self, v_cmd: f64, a_cmd: f64, v: f64, dt: f64) -> f64 {
        match self {
            Self::Pi(c) => c.throttle_with_feedforward(v_cmd, a_cmd, v, dt),
            Self::Fuzzy(c) => c.throttle_with_feedforward(v_cmd, a_cmd, v, dt),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Pi(c) => c.reset(),
            Self::Fuzzy(c) => c.reset(),
        }
    }
}

/// What changes in a speed controller as it runs, without its configuration: a planner keeps
/// one per tree node (a few words instead of the whole controller with its parameters) and
/// resumes the controller from it ([`AnySpeedController::resumed`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedMemory {
    /// A [`Pi`]'s.
    Pi(PiMemory),
    /// A [`Fuzzy`] controller's.
    Fuzzy(FuzzyMemory),
}

impl AnySpeedController {
    /// What changes as it runs.
    pub fn memory(&self) -> SpeedMemory {
        match self {
            Self::Pi(c) => SpeedMemory::Pi(c.memory()),
            Self::Fuzzy(c) => SpeedMemory::Fuzzy(c.memory()),
        }
    }

    /// This controller (its kind and configuration) in the state `memory` holds: exactly the
    /// controller the memory was taken from when that one was configured alike. A memory of
    /// the other kind of controller says nothing about this one: the copy is reset (it starts
    /// bumpless from the next measured speed).
    pub fn resumed(&self, memory: &SpeedMemory) -> Self {
        let mut c = self.clone();
        match (&mut c, memory) {
            (Self::Pi(c), SpeedMemory::Pi(m)) => c.resume(m),
            (Self::Fuzzy(c), SpeedMemory::Fuzzy(m)) => c.resume(m),
            (c, _) => c.reset(),
        }
        c
    }
}

impl From<Pi> for AnySpeedController {
    fn from(c: Pi) -> Self {
        Self::Pi(c)
    }
}

impl From<Fuzzy> for AnySpeedController {
    fn from(c: Fuzzy) -> Self {
        Self::Fuzzy(c)
    }
}

/// What both controllers do before their own law (see the module doc): `Err(u)` is a final
/// output (standstill hold or a NaN speed), `Ok(v_cmd)` the sanitised command to work on.
fn preamble(params: &VehicleParams, v_cmd: f64, v: f64) -> Result<f64, f64> {
    if v.is_nan() {
        return Err(FULL_BRAKE_THROTTLE);
    }
    let v_cmd = if v_cmd.is_nan() { 0.0 } else { v_cmd };
    if v_cmd <= 0.0 && v <= STANDSTILL_SPEED {
        return Err(throttle_for_accel(params, v.max(0.0), -params.max_decel));
    }
    Ok(v_cmd)
}

/// How fast the speed governor ([`top_accel`]) lets the car close on its top speed: the
/// acceleration it allows is this times the speed still to go, 1/s (a 0.2 s time constant;
/// 0.2 of the gap per 0.04 s control tick, so it never steps over; with a `dead_time` the
/// throttle of the last `dead_time` seconds still arrives, and can carry the car a little past).
pub const GOVERNOR_GAIN: f64 = 5.0;

/// The largest acceleration either controller asks for at speed `v`: `max_accel`, less near
/// the top speed, `GOVERNOR_GAIN (max_speed - v)`, so the car never passes `max_speed` (above
/// it, a deceleration back to it, at most `max_decel`). Without it a PI integral wound up
/// during a slow launch carried the car 2 % past its top speed for seconds; whatever the
/// controller's state, this is a limit of the car.
pub fn top_accel(params: &VehicleParams, v: f64) -> f64 {
    (GOVERNOR_GAIN * (params.max_speed - v)).clamp(-params.max_decel, params.max_accel)
}

/// The throttle range `[u_lo, u_hi]` that the plant turns into `[-max_decel, top_accel(v)]` at
/// speed `v`.
fn throttle_limits(params: &VehicleParams, v: f64) -> (f64, f64) {
    (
        throttle_for_accel(params, v, -params.max_decel),
        throttle_for_accel(params, v, top_accel(params, v)),
    )
}

/// A feed-forward acceleration that cannot harm: NaN or infinite reads as none.
fn usable_accel(a: f64) -> f64 {
    if a.is_finite() {
        a
    } else {
        0.0
    }
}

/// `dt` if it is a usable step, else 0 (no time-dependent update).
fn usable_dt(dt: f64) -> f64 {
    if dt.is_finite() && dt > 0.0 {
        dt
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn both() -> [AnySpeedController; 2] {
        let p = VehicleParams::default();
        [
            Pi::with_default_gains(&p).into(),
            Fuzzy::with_default_config(&p).into(),
        ]
    }

    /// The throttles of `c` over a ramp-and-hold reference from `k0`, the speed following it
    /// loosely (the controllers only need plausible inputs).
    fn drive(c: &mut AnySpeedController, k0: usize, n: usize) -> Vec<f64> {
        (k0..k0 + n)
            .map(|k| {
                let v_cmd = (0.1 * k as f64).min(4.0);
                let v = 0.9 * v_cmd;
                if k % 3 == 0 {
                    c.throttle(v_cmd, v, 0.04)
                } else {
                    c.throttle_with_feedforward(v_cmd, 1.0, v, 0.04)
                }
            })
            .collect()
    }

    #[test]
    fn a_controller_resumed_from_a_memory_goes_on_exactly_as_the_original() {
        for mut original in both() {
            drive(&mut original, 0, 37);
            let memory = original.memory();
            let fresh = both()
                .into_iter()
                .find(|c| std::mem::discriminant(c) == std::mem::discriminant(&original))
                .expect("same kind");
            let mut resumed = fresh.resumed(&memory);
            assert_eq!(resumed, original);
            assert_eq!(drive(&mut resumed, 37, 60), drive(&mut original, 37, 60));
        }
    }

    #[test]
    fn a_memory_of_the_other_kind_resets_the_copy() {
        let [mut pi, mut fuzzy] = both();
        drive(&mut pi, 0, 37);
        drive(&mut fuzzy, 0, 37);
        let mut reset = pi.clone();
        reset.reset();
        assert_eq!(pi.resumed(&fuzzy.memory()), reset);
        let mut reset = fuzzy.clone();
        reset.reset();
        assert_eq!(fuzzy.resumed(&pi.memory()), reset);
    }
}
