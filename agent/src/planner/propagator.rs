//! The propagator: the car's closed loop (guidance + speed controller + speed profile) driving
//! the agent's prediction model at the control rate, as `control::simulate_with` runs it, and so
//! exactly as the executor will drive the real car tick by tick.
//!
//! A [`NodeMemory`] is everything the loop carries from one tick to the next: the prediction
//! plant (state and dead-time delay line) and the controllers' state. Starting a *new leg* from a
//! memory resets the steering law's state and keeps the speed controller's, as
//! `ClosedLoop::set_reference` does when the executor switches legs; continuing a leg keeps both.
//! A [`Rollout`] is one leg being simulated: it can be advanced a few ticks at a time and
//! snapshotted in between, which is how the tree stores intermediate nodes.

use super::{ControllerMemory, Leg, PlanState};
use control::{AnyGuidance, ClosedLoop, ControlStep, Guidance, RefPath, SpeedMemory, SpeedProfile};
use vehicle::{Actuation, CarState, Plant, PlantMemory, VehicleParams};

/// The closed loop's memory at one instant (see the module doc): what changes as the loop runs,
/// without the parameters and gains, which the propagator holds once for the whole tree (a tree
/// node is copied whenever the tree is re-rooted, and the whole plant and controllers made it
/// several times larger).
#[derive(Debug, Clone)]
pub struct NodeMemory {
    /// The prediction model's state, with its delay line.
    plant: PlantMemory,
    /// The steering law (a few words; its state, if any, with it).
    guidance: AnyGuidance,
    /// The speed controller's state.
    speed: SpeedMemory,
}

impl NodeMemory {
    /// The car's state.
    pub fn state(&self) -> CarState {
        self.plant.state()
    }
}

/// Whether a tick left the car at rest at the end of its reference: stopped while the
/// reference brakes (or asks for rest). The planner ends a leg there and the executor, once the
/// leg's predicted ticks are driven, holds.
///
/// Stopping inside the braking segment counts: there the profile's feed-forward deceleration
/// outweighs the small remaining reference speed, so a car that has stopped a few decimetres
/// short of the leg's end stays stopped until the integrator winds up; that is the end of the
/// leg, not a pause in it.
#[inline]
pub(crate) fn at_rest(state: &CarState, step: &ControlStep, profile: &SpeedProfile) -> bool {
    state.v <= 0.0 && (step.v_ref <= 0.0 || step.progress.s >= profile.brake_start())
}

/// Turns a command into full braking with the same steering (emergency legs).
#[inline]
pub(crate) fn brake_override(step: &mut ControlStep) {
    step.actuation = Actuation::full_brake(step.actuation.steer);
    step.v_ref = 0.0;
}

/// The closed loop of one agent, ready to simulate legs.
#[derive(Debug, Clone)]
pub struct ClosedLoopPropagator {
    params: VehicleParams,
    prediction_dt: f64,
    control_dt: f64,
    /// The prediction model (its state is never used: memories are resumed on it).
    plant: Plant,
    /// The controllers with their gains (their state likewise).
    template: ControllerMemory,
    a_accel: f64,
    a_decel: f64,
    min_coast_time: f64,
    /// A cap below the car's top speed for new legs (a follower's speed rule), if any.
    speed_limit: Option<f64>,
}

impl ClosedLoopPropagator {
    /// The propagator of a car with `params` and controllers `template` (fresh ones, as built by
    /// [`crate::planner::controllers`]), profiles shaped by [`crate::tracking::profile_limits`].
    pub fn new(
        params: VehicleParams,
        template: ControllerMemory,
        control_dt: f64,
        prediction_dt: f64,
        min_coast_time: f64,
    ) -> Self {
        let (a_accel, a_decel) = crate::tracking::profile_limits(&params);
        let positive = |x: f64, fallback: f64| {
            if x.is_finite() && x > 0.0 {
                x
            } else {
                fallback
            }
        };
        let prediction_dt = positive(prediction_dt, 0.01);
        Self {
            params,
            plant: Plant::new(params, CarState::default(), prediction_dt),
            prediction_dt,
            control_dt: positive(control_dt, 0.04),
            template,
            a_accel,
            a_decel,
            speed_limit: None,
            min_coast_time: if min_coast_time.is_finite() {
                min_coast_time.max(0.0)
            } else {
                0.0
            },
        }
    }

    /// The control period, s.
    pub fn control_dt(&self) -> f64 {
        self.control_dt
    }

    /// The acceleration profiles ramp up with, m/s^2.
    pub fn accel(&self) -> f64 {
        self.a_accel
    }

    /// The vehicle parameters of the prediction model.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The prediction model with the car at `s` (its delay line as if cruising), and how many
    /// of its steps make a control tick.
    pub fn plant_at(&self, s: &CarState) -> (Plant, usize) {
        let steps = control::closed_loop::substeps(self.control_dt, self.prediction_dt);
        (Plant::new(self.params, *s, self.prediction_dt), steps)
    }

    /// The memory of a car at `s` with fresh controllers (they start bumpless from its speed).
    pub fn fresh_memory(&self, s: &PlanState) -> NodeMemory {
        self.memory_with(s, &self.template)
    }

    /// The memory of a car at `s` whose controllers are in state `controllers` (configured as
    /// this propagator's: the memory keeps their state, not their gains). The plant's delay
    /// line is filled as if the car had been cruising (its true past is not known).
    pub fn memory_with(&self, s: &PlanState, controllers: &ControllerMemory) -> NodeMemory {
        NodeMemory {
            plant: Plant::new(self.params, s.car(), self.prediction_dt).memory(),
            guidance: controllers.guidance.clone(),
            speed: controllers.speed.memory(),
        }
    }

    /// Caps the speed of new legs; `None` (or a non-finite or non-positive cap) lifts the cap.
    pub fn set_speed_limit(&mut self, limit: Option<f64>) {
        self.speed_limit = limit.filter(|l| l.is_finite() && *l > 0.0);
    }

    /// The reference speed of a leg of length `d` started at speed `v0`: ramp, coast, brake to
    /// rest at `d` (SPEC 4).
    pub fn profile(&self, d: f64, v0: f64) -> SpeedProfile {
        let limit = self
            .speed_limit
            .map_or(self.params.max_speed, |l| l.min(self.params.max_speed));
        self.profile_up_to(d, v0, limit)
    }

    /// Like [`ClosedLoopPropagator::profile`], coasting at most at `cap` instead of the speed
    /// limit (a non-finite or non-positive cap falls back to it), never above top speed.
    pub fn profile_capped(&self, d: f64, v0: f64, cap: f64) -> SpeedProfile {
        if cap.is_finite() && cap > 0.0 {
            self.profile_up_to(d, v0, cap.min(self.params.max_speed))
        } else {
            self.profile(d, v0)
        }
    }

    fn profile_up_to(&self, d: f64, v0: f64, v_max: f64) -> SpeedProfile {
        SpeedProfile::plan(
            d,
            v0,
            v_max,
            self.a_accel,
            self.a_decel,
            self.min_coast_time,
        )
    }

    /// The leg from `from` to `to` for a car at speed `v0`; `None` for coincident or non-finite
    /// points.
    pub fn leg_to(&self, from: [f64; 2], to: [f64; 2], v0: f64) -> Option<Leg> {
        let path = RefPath::new(vec![from, to]).ok()?;
        let profile = self.profile(path.length(), v0);
        Some(Leg {
            path,
            profile,
            steps: None,
            full_brake: false,
        })
    }

    /// A full-braking leg along `path` (the reference speed is rest throughout).
    pub fn brake_leg(&self, path: RefPath) -> Leg {
        Leg {
            path,
            profile: self.profile(0.0, 0.0),
            steps: None,
            full_brake: true,
        }
    }

    /// The length of a leg that brings a car at speed `v` to rest comfortably: `t_min` of
    /// coasting, then the braking distance of SPEC 4 (the fit of eq. 34, at least the ideal
    /// `v^2 / 2a`), and half a metre.
    pub fn stop_distance(&self, v: f64) -> f64 {
        let v = if v.is_finite() { v.max(0.0) } else { 0.0 };
        v * self.min_coast_time + self.braking_length(v) + 0.5
    }

    /// The braking length of a profile from speed `v`: the fit of eq. 34, at least the ideal
    /// `v^2 / 2a` (what [`SpeedProfile::plan`] brakes over).
    pub fn braking_length(&self, v: f64) -> f64 {
        let v = if v.is_finite() { v.max(0.0) } else { 0.0 };
        control::braking_distance(v, self.a_decel).max(v * v / (2.0 * self.a_decel))
    }

    /// The longest leg (m) whose reference, started from rest, finishes within `horizon`
    /// seconds with a margin for the loop's lag; longer samples are pulled in to it.
    pub fn max_leg_length(&self, horizon: f64) -> f64 {
        // The loop's lag behind the reference (about the PI's 1.5 s time constant).
        const LAG: f64 = 2.0;
        let fits = |d: f64| profile_duration(&self.profile(d, 0.0)) + LAG <= horizon;
        let (mut lo, mut hi) = (0.5, (self.params.max_speed * horizon).max(0.5));
        if !fits(lo) {
            return lo;
        }
        if fits(hi) {
            return hi;
        }
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if fits(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Starts simulating `leg` from `from` (`new_leg`: reset the steering law as a leg switch
    /// does; otherwise continue its state).
    pub fn rollout(&self, from: &NodeMemory, leg: &Leg, new_leg: bool) -> Rollout {
        let mut guidance = from.guidance.clone();
        if new_leg {
            guidance.reset();
        }
        let speed = self.template.speed.resumed(&from.speed);
        // The period was sanitised in new(), so this cannot fail; keeping the controllers on
        // the error side keeps the function total anyway.
        let cl = ClosedLoop::new(
            guidance.clone(),
            speed.clone(),
            leg.path.clone(),
            leg.profile,
            self.control_dt,
        )
        .map_err(|_| ControllerMemory { guidance, speed });
        Rollout {
            cl,
            plant: self.plant.resume(&from.plant),
            full_brake: leg.full_brake,
        }
    }

    /// Simulates `leg` from `from` for up to `ticks` ticks, appending the state after each to
    /// `out` (times from `t0`), and stops at rest; returns the end memory.
    pub fn propagate_into(
        &self,
        from: &NodeMemory,
        leg: &Leg,
        new_leg: bool,
        t0: f64,
        ticks: usize,
        out: &mut Vec<PlanState>,
    ) -> NodeMemory {
        let mut r = self.rollout(from, leg, new_leg);
        let dt = self.control_dt;
        let mut k = 0usize;
        r.run(ticks, |s, step| {
            k += 1;
            out.push(PlanState::from_car(s, t0 + k as f64 * dt));
            !at_rest(s, step, &leg.profile)
        });
        r.memory()
    }
}

/// Duration of a profile's reference from start to rest (ramp + coast + brake), s.
fn profile_duration(p: &SpeedProfile) -> f64 {
    let vc = p.v_coast;
    if vc.is_nan() || vc <= 1e-9 {
        return 0.0;
    }
    // Constant acceleration on the ramp: its mean speed is (v0 + vc) / 2; the same holds for
    // the braking segment, from vc to 0.
    let ramp = 2.0 * p.ramp_end() / (p.v0 + vc);
    let coast = (p.brake_start() - p.ramp_end()).max(0.0) / vc;
    let brake = 2.0 * (p.d - p.brake_start()).max(0.0) / vc;
    ramp + coast + brake
}

/// One leg being simulated (see the module doc).
#[derive(Debug, Clone)]
pub struct Rollout {
    cl: Result<ClosedLoop, ControllerMemory>,
    plant: Plant,
    full_brake: bool,
}

impl Rollout {
    /// Runs up to `ticks` control ticks, calling `visit` after each with the new state and the
    /// command that led to it; stops after a tick for which `visit` returns `false`. Returns the
    /// ticks run.
    #[inline]
    pub fn run<F: FnMut(&CarState, &ControlStep) -> bool>(
        &mut self,
        ticks: usize,
        mut visit: F,
    ) -> usize {
        let Ok(cl) = self.cl.as_mut() else { return 0 };
        if !self.full_brake {
            return control::simulate_with(cl, &mut self.plant, ticks, visit);
        }
        // simulate_with cannot override the throttle: the same loop, with full braking.
        let n = control::closed_loop::substeps(cl.dt_control(), self.plant.dt());
        for k in 0..ticks {
            let mut step = cl.command(&self.plant.state());
            brake_override(&mut step);
            self.plant.step_held(step.actuation, n);
            if !visit(&self.plant.state(), &step) {
                return k + 1;
            }
        }
        ticks
    }

    /// The car's state now.
    pub fn state(&self) -> CarState {
        self.plant.state()
    }

    /// A snapshot of the loop's memory now.
    pub fn memory(&self) -> NodeMemory {
        let (guidance, speed) = match &self.cl {
            Ok(cl) => (cl.guidance(), cl.speed_controller()),
            Err(kept) => (&kept.guidance, &kept.speed),
        };
        NodeMemory {
            plant: self.plant.memory(),
            guidance: guidance.clone(),
            speed: speed.memory(),
        }
    }
}
