//! The closed loop of SPEC 5 step 4: guidance + speed controller + speed profile driving a car
//! model one control step at a time.
//!
//! [`ClosedLoop::command`] is one controller tick (25 Hz by default): project the rear axle onto
//! the path (from the last segment, so progress is monotone), read the reference speed (and,
//! unless switched off, its acceleration for feed-forward) from the profile at the travelled arc
//! length, steer, and compute the throttle. [`simulate`] and
//! [`simulate_with`] step a [`Plant`] between ticks at its own physics step; the agent's
//! prediction and the planner's propagator use them, the world runs its own plant instead.
//! Nothing here allocates per step.

use crate::guidance::{AnyGuidance, Guidance, MarginViolation};
use crate::path::{Projection, RefPath};
use crate::profile::SpeedProfile;
use crate::speed::{AnySpeedController, SpeedController};
use crate::ConfigError;
use vehicle::{Actuation, CarState, Plant};

/// What one control tick decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlStep {
    /// The command for the car.
    pub actuation: Actuation,
    /// The reference speed from the profile, m/s.
    pub v_ref: f64,
    /// The rear axle's projection onto the path.
    pub progress: Projection,
    /// The guidance law's stability-margin violation, if any.
    pub margin: Option<MarginViolation>,
}

/// Guidance, speed controller, reference path and speed profile, with the projection hint.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    guidance: AnyGuidance,
    speed: AnySpeedController,
    path: RefPath,
    profile: SpeedProfile,
    hint: usize,
    dt_control: f64,
    feedforward: bool,
}

impl ClosedLoop {
    /// A closed loop following `path` at `profile`'s speeds, ticking every `dt_control` seconds;
    /// refuses a non-positive or non-finite period.
    pub fn new(
        guidance: impl Into<AnyGuidance>,
        speed: impl Into<AnySpeedController>,
        path: RefPath,
        profile: SpeedProfile,
        dt_control: f64,
    ) -> Result<Self, ConfigError> {
        ConfigError::check_positive("dt_control", dt_control)?;
        Ok(Self {
            guidance: guidance.into(),
            speed: speed.into(),
            path,
            profile,
            hint: 0,
            dt_control,
            feedforward: true,
        })
    }

    /// Whether the profile's acceleration is fed forward to the speed controller (on by default;
    /// see [`SpeedController::throttle_with_feedforward`]). Off gives the controllers' laws
    /// alone, as in the paper's comparison.
    pub fn with_accel_feedforward(mut self, on: bool) -> Self {
        self.feedforward = on;
        self
    }

    /// Switches to a new path and profile (a new branch or plan). The guidance forgets its
    /// per-path state; the speed controller keeps its memory, since the car's speed carries on.
    pub fn set_reference(&mut self, path: RefPath, profile: SpeedProfile) {
        self.path = path;
        self.profile = profile;
        self.hint = 0;
        self.guidance.reset();
    }

    /// Forgets all controller memory, as before simulating from a different state.
    pub fn reset(&mut self) {
        self.hint = 0;
        self.guidance.reset();
        self.speed.reset();
    }

    /// One control tick for the measured `state`.
    pub fn command(&mut self, state: &CarState) -> ControlStep {
        let progress = self.path.project(state.x, state.y, self.hint);
        self.hint = progress.segment;
        let v_ref = self.profile.speed_at(progress.s);
        let steer = self.guidance.steer(state, &self.path, &progress, v_ref);
        let throttle = if self.feedforward {
            // No feed-forward while the reference does not advance (the car behind the path's
            // start), and on the ramp none past the speed it heads for: see
            // `SpeedProfile::feedforward_at`.
            let a_ref = if self.behind_start(state, &progress) {
                0.0
            } else {
                self.profile
                    .feedforward_at(progress.s, state.v, self.dt_control)
            };
            self.speed
                .throttle_with_feedforward(v_ref, a_ref, state.v, self.dt_control)
        } else {
            self.speed.throttle(v_ref, state.v, self.dt_control)
        };
        ControlStep {
            actuation: Actuation {
                steer: steer.steer,
                throttle,
            },
            v_ref,
            progress,
            margin: steer.margin,
        }
    }

    /// Whether the rear axle is behind the path's start (its projection held there): moving
    /// does not advance the reference then.
    fn behind_start(&self, state: &CarState, progress: &Projection) -> bool {
        if progress.segment != 0 || progress.s > 0.0 {
            return false;
        }
        let (a, b) = match self.path.points() {
            [a, b, ..] => (*a, *b),
            _ => return false,
        };
        (state.x - a[0]) * (b[0] - a[0]) + (state.y - a[1]) * (b[1] - a[1]) < 0.0
    }

    /// The reference path.
    pub fn path(&self) -> &RefPath {
        &self.path
    }

    /// The speed profile.
    pub fn profile(&self) -> &SpeedProfile {
        &self.profile
    }

    /// The control period, s.
    pub fn dt_control(&self) -> f64 {
        self.dt_control
    }

    /// The steering law.
    pub fn guidance(&self) -> &AnyGuidance {
        &self.guidance
    }

    /// The speed controller.
    pub fn speed_controller(&self) -> &AnySpeedController {
        &self.speed
    }
}

/// Physics steps per control tick: the control period rounded to whole plant steps, at least
/// one. A period that is not a multiple of the plant's step is effectively rounded to one.
pub fn substeps(control_dt: f64, physics_dt: f64) -> usize {
    let n = (control_dt / physics_dt).round();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// Runs `steps` control ticks of `cl` on `model`, holding each command for
/// [`substeps`] physics steps, and calls `visit` with the state after each tick and the command
/// that led to it; stops early when `visit` returns `false`. Returns the ticks run.
///
/// Generic over the visitor, so the planner's collision check inlines into the loop.
pub fn simulate_with<F>(cl: &mut ClosedLoop, model: &mut Plant, steps: usize, mut visit: F) -> usize
where
    F: FnMut(&CarState, &ControlStep) -> bool,
{
    let n = substeps(cl.dt_control, model.dt());
    for k in 0..steps {
        let command = cl.command(&model.state());
        model.step_held(command.actuation, n);
        if !visit(&model.state(), &command) {
            return k + 1;
        }
    }
    steps
}

/// Runs `steps` control ticks and appends the state after each to `out` (see
/// [`simulate_with`]); reuse `out` across calls to avoid reallocating.
pub fn simulate(cl: &mut ClosedLoop, model: &mut Plant, steps: usize, out: &mut Vec<CarState>) {
    out.reserve(steps);
    simulate_with(cl, model, steps, |s, _| {
        out.push(*s);
        true
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::PurePursuit;
    use crate::speed::Pi;
    use vehicle::VehicleParams;

    fn straight_loop(d: f64) -> ClosedLoop {
        let p = VehicleParams::default();
        let path = RefPath::new(vec![[0.0, 0.0], [d, 0.0]]).expect("valid path");
        let profile = SpeedProfile::plan(d, 0.0, 3.0, 1.5, 3.0, 0.5);
        ClosedLoop::new(
            PurePursuit::with_default_anchor(&p),
            Pi::with_default_gains(&p),
            path,
            profile,
            0.04,
        )
        .expect("valid loop")
    }

    #[test]
    fn the_control_period_is_rounded_to_whole_physics_steps() {
        assert_eq!(substeps(0.04, 0.01), 4);
        assert_eq!(substeps(0.04, 0.03), 1);
        assert_eq!(substeps(0.04, 0.0), 1);
        assert_eq!(substeps(0.005, 0.01), 1);
    }

    #[test]
    fn a_car_on_a_straight_branch_drives_it_and_stops_near_its_end() {
        let d = 30.0;
        let mut cl = straight_loop(d);
        let mut plant = Plant::new(VehicleParams::default(), CarState::default(), 0.01);
        let mut out = Vec::new();
        simulate(&mut cl, &mut plant, 1000, &mut out);
        assert_eq!(out.len(), 1000);
        let end = plant.state();
        assert_eq!(end.v, 0.0);
        // With feed-forward the PI follows the braking ramp: it stops within 0.3 m of the end.
        assert!((end.x - d).abs() < 0.3, "stopped at x = {}", end.x);
        assert!(end.y.abs() < 1e-9);
    }

    #[test]
    fn without_feed_forward_the_pi_lags_the_braking_ramp_and_stops_past_the_end() {
        let d = 30.0;
        let mut cl = straight_loop(d).with_accel_feedforward(false);
        let mut plant = Plant::new(VehicleParams::default(), CarState::default(), 0.01);
        simulate_with(&mut cl, &mut plant, 1000, |_, _| true);
        let end = plant.state();
        assert_eq!(end.v, 0.0);
        // Measured 3.1 m: the loop's 1.5 s time constant times the 1 m/s^2 braking and more.
        assert!(
            end.x - d > 1.0 && end.x - d < 4.0,
            "stopped at x = {}",
            end.x
        );
    }

    #[test]
    fn a_car_turning_round_behind_a_ramping_leg_is_not_pushed_past_the_reference() {
        // The car at 3.975 m/s heading north-north-west; the leg turns it through 115 degrees
        // and its reference ramps up to 4 m/s. The rear axle stays behind the leg's start
        // while it turns, so the reference holds at 3.975; the ramp's feed-forward must not push
        // on regardless (that reaches 4.87 m/s after 0.9 s, and its first tick alone 4.035).
        let p = VehicleParams::default();
        let path = RefPath::new(vec![[0.0, 0.0], [26.5, -7.1]]).expect("valid path");
        let profile = SpeedProfile::plan(path.length(), 3.975, 4.0, 1.5, 3.0, 0.5);
        let mut cl = ClosedLoop::new(
            PurePursuit::with_default_anchor(&p),
            Pi::with_default_gains(&p),
            path,
            profile,
            0.04,
        )
        .expect("valid loop");
        let start = CarState {
            theta: 100f64.to_radians(),
            v: 3.975,
            ..CarState::default()
        };
        let mut plant = Plant::new(p, start, 0.01);
        let mut top: f64 = 0.0;
        simulate_with(&mut cl, &mut plant, 50, |s, _| {
            top = top.max(s.v);
            true
        });
        // The ramp's last 2.5 cm/s, fed forward over one tick, lands within 0.1 mm/s of 4.
        assert!(top <= 4.0 + 1e-4, "top speed {top} m/s");
    }

    #[test]
    fn simulate_with_stops_when_the_visitor_says_so() {
        let mut cl = straight_loop(30.0);
        let mut plant = Plant::new(VehicleParams::default(), CarState::default(), 0.01);
        let ran = simulate_with(&mut cl, &mut plant, 1000, |s, _| s.x < 5.0);
        assert!(ran < 1000);
        assert!(plant.state().x >= 5.0);
    }

    #[test]
    fn a_zero_control_period_is_refused() {
        let p = VehicleParams::default();
        let path = RefPath::new(vec![[0.0, 0.0], [1.0, 0.0]]).expect("valid path");
        let profile = SpeedProfile::plan(1.0, 0.0, 1.0, 1.0, 1.0, 0.5);
        let made = ClosedLoop::new(
            PurePursuit::with_default_anchor(&p),
            Pi::with_default_gains(&p),
            path,
            profile,
            0.0,
        );
        assert!(made.is_err());
    }
}
