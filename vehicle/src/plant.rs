//! The plant: state, actuation, the ODE of SPEC 1 and its integration.
//!
//! Modelling choices, all deliberate:
//! - One step is a *split step* (SPEC 1 allows RK4 or a semi-implicit scheme): the actuators
//!   first, then the pose from the actuator states at both ends of the step. The steering lag
//!   with its slew-rate limit is solved exactly for the held command; the speed takes a step of
//!   Heun's method (the explicit trapezoidal rule, exact while the acceleration is clamped);
//!   then heading and position by the trapezoidal rule over the old and new speed, steering
//!   angle and heading. Second order like a midpoint method, it stays within 1 mm of classic
//!   RK4 at the same step over 20 s of hard weaving ([`rk4_step`], kept as the reference), at a
//!   quarter of the cost: [`Plant`] carries the sine, cosine and tangent from step to step, so a
//!   step whose angles move less than 0.02 rad calls no `sin_cos` or `tan` (with RK4 the model
//!   was half of the planner's time).
//! - The clamps (steering angle, slew rate, acceleration, no reversing) hold at every point the
//!   step evaluates; the angle and speed bounds are enforced on the result once more.
//! - The kinematics use `max(v, 0)`: a stage that dips below zero speed does not drive backwards.
//!   At `v <= 0` a negative acceleration is replaced by zero, so a braked car stays at rest.
//! - Only the longitudinal channel has the dead time `T` (eq. 23 of the paper). It is a ring
//!   buffer of `round(T / dt)` throttle commands, allocated once in [`Plant::new`]; a dead time
//!   shorter than half a step is no dead time. Steering is not delayed.
//! - `max_speed` is the planner's and controller's limit, not physics: the plant does not cap
//!   `v`, so a controller overshoot stays visible.
//! - Bad commands do not panic: a NaN steering command holds the current angle, a NaN throttle
//!   brakes fully (the safe reading of garbage). Infinite commands saturate like large ones.
//!
//! The model is one file on purpose (about 640 lines before its tests): the state, the ODE,
//! the integration and the clamps are read together, and the planner, the controllers and the
//! world all step this one model.

use crate::VehicleParams;

/// The throttle of [`Actuation::full_brake`]. Any car with `Kn(v) > 1e-6` and
/// `speed_tau < 1e3 s` turns it into an acceleration below -1000 m/s^2, which the clamp makes
/// exactly `-max_decel`; it is finite so `Kn(v) * u` never becomes `inf * 0 = NaN`.
pub const FULL_BRAKE_THROTTLE: f64 = -1.0e12;

/// The largest dead-time delay line [`Plant::new`] allocates, in physics steps. A longer dead
/// time is truncated to it (100 s at a 0.01 s step: far beyond any real actuator).
pub const MAX_DELAY_STEPS: usize = 10_000;

/// The physics step [`Plant::new`] falls back to when it is given a non-finite or non-positive
/// one (the SPEC's coarsest allowed world step).
const FALLBACK_DT: f64 = 0.01;

/// The car's state: rear-axle centre, heading, speed and steering angle (SI units, radians).
///
/// [`derivative`] reuses this type for the time derivatives of the same five numbers.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CarState {
    /// East position of the rear-axle centre, m.
    pub x: f64,
    /// North position of the rear-axle centre, m.
    pub y: f64,
    /// Heading from +x, counter-clockwise, in (-pi, pi].
    pub theta: f64,
    /// Forward speed, m/s, never negative.
    pub v: f64,
    /// Steering angle, rad, positive turns left.
    pub delta: f64,
}

/// What a controller sends to the car.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Actuation {
    /// Steering command `delta_cmd`, rad; clamped to `max_steer` by the actuator.
    pub steer: f64,
    /// The gas/brake command `u` of V(s)/U(s) = Kn(v) / (tau_v s + 1); negative brakes. Holding
    /// speed `v` takes `u = v / Kn(v)`, so useful values are small (about 0.06 for 3 m/s).
    pub throttle: f64,
}

impl Actuation {
    /// Full braking with the given steering command: the throttle is [`FULL_BRAKE_THROTTLE`],
    /// so negative that the acceleration clamp yields exactly `-max_decel` until the car is at
    /// rest, where it stays.
    pub fn full_brake(steer: f64) -> Self {
        Self {
            steer,
            throttle: FULL_BRAKE_THROTTLE,
        }
    }
}

/// Why [`Plant::try_new`] refused its arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantNewError {
    /// The vehicle parameters do not describe a car.
    #[error("invalid vehicle parameters: {0}")]
    Params(#[from] crate::VehicleParamsError),
    /// The physics step is not a finite positive number.
    #[error("physics step must be a finite positive number, got {0}")]
    Step(f64),
    /// The dead time needs a longer delay line than [`MAX_DELAY_STEPS`].
    #[error("dead time {dead_time} s needs {steps} steps of {dt} s, more than {MAX_DELAY_STEPS}")]
    DeadTimeTooLong {
        /// The requested dead time, s.
        dead_time: f64,
        /// The physics step, s.
        dt: f64,
        /// The steps it would need.
        steps: f64,
    },
}

/// One car being integrated: parameters, state and the dead-time delay line.
///
/// The world owns one per car as the truth; the agent owns another (possibly with different
/// parameters) as its prediction model. [`Plant::step`] does not allocate.
#[derive(Debug, Clone)]
pub struct Plant {
    params: VehicleParams,
    state: CarState,
    /// Throttle commands waiting out the dead time; empty when there is none. `delay[head]` is
    /// the oldest, applied next.
    delay: Vec<f64>,
    head: usize,
    /// The transcendental functions at `state`, carried from step to step.
    trig: Trig,
    /// The step's constants, the physics step `dt` among them.
    constants: StepConstants,
}

/// What changes as a [`Plant`] steps, without what does not (its parameters and step): the
/// state, the transcendental functions carried with it and the dead-time delay line. A planner
/// keeps one per tree node and resumes a plant from it ([`Plant::resume`]), so each node does
/// not hold its own copy of the parameters.
#[derive(Debug, Clone)]
pub struct PlantMemory {
    state: CarState,
    trig: Trig,
    delay: Vec<f64>,
    head: usize,
}

impl PlantMemory {
    /// The state.
    pub fn state(&self) -> CarState {
        self.state
    }
}

impl Plant {
    /// What changes as this plant steps (see [`PlantMemory`]).
    pub fn memory(&self) -> PlantMemory {
        PlantMemory {
            state: self.state,
            trig: self.trig,
            delay: self.delay.clone(),
            head: self.head,
        }
    }

    /// This plant's parameters and step in the state `memory` holds: exactly the plant the
    /// memory was taken from when that one had these parameters and step, its delay line
    /// included (a memory's line keeps its own length).
    pub fn resume(&self, memory: &PlantMemory) -> Self {
        Self {
            params: self.params,
            state: memory.state,
            delay: memory.delay.clone(),
            head: memory.head,
            trig: memory.trig,
            constants: self.constants,
        }
    }

    /// A plant at `state`, integrating with physics step `dt`.
    ///
    /// Meant for inputs that are already validated (see [`Plant::try_new`] for a checked
    /// constructor); bad ones do not panic: a non-finite or non-positive `dt` becomes 0.01 s and
    /// the delay line is capped at [`MAX_DELAY_STEPS`].
    pub fn new(params: VehicleParams, state: CarState, dt: f64) -> Self {
        let dt = if dt.is_finite() && dt > 0.0 {
            dt
        } else {
            FALLBACK_DT
        };
        let steps = delay_steps(params.dead_time, dt).min(MAX_DELAY_STEPS as f64);
        let mut plant = Self {
            params,
            state,
            delay: vec![0.0; steps as usize],
            head: 0,
            trig: Trig::of(&params, &state),
            constants: StepConstants::new(&params, dt),
        };
        plant.fill_delay_line(hold_throttle(&params, state.v));
        plant
    }

    /// Like [`Plant::new`], but refuses invalid parameters, a bad step or an oversized dead time.
    pub fn try_new(params: VehicleParams, state: CarState, dt: f64) -> Result<Self, PlantNewError> {
        params.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(PlantNewError::Step(dt));
        }
        let steps = delay_steps(params.dead_time, dt);
        if steps > MAX_DELAY_STEPS as f64 {
            return Err(PlantNewError::DeadTimeTooLong {
                dead_time: params.dead_time,
                dt,
                steps,
            });
        }
        Ok(Self::new(params, state, dt))
    }

    /// The current state.
    pub fn state(&self) -> CarState {
        self.state
    }

    /// Replaces the state, for example with a measurement before a prediction. The delay line is
    /// refilled with the throttle that holds the new speed, as if the car had been cruising: the
    /// true past commands of another car are not known here (see [`Plant::fill_delay_line`]).
    pub fn set_state(&mut self, s: CarState) {
        self.state = s;
        self.trig = Trig::of(&self.params, &s);
        self.fill_delay_line(hold_throttle(&self.params, s.v));
    }

    /// Sets every throttle command still in the dead-time delay line to `throttle`, for a caller
    /// that knows what was sent during the last `T` seconds.
    pub fn fill_delay_line(&mut self, throttle: f64) {
        self.delay.fill(throttle);
        self.head = 0;
    }

    /// The vehicle parameters.
    pub fn params(&self) -> &VehicleParams {
        &self.params
    }

    /// The physics step, s.
    pub fn dt(&self) -> f64 {
        self.constants.dt
    }

    /// The dead time actually applied: whole physics steps, s.
    pub fn effective_dead_time(&self) -> f64 {
        self.delay.len() as f64 * self.constants.dt
    }

    /// Advances `n` physics steps under the same `cmd`: exactly `n` calls of [`Plant::step`]
    /// (bit for bit), cheaper. A controller holds its command for the physics steps of a control
    /// tick; without a dead time the steps of one run on copies of the state the compiler keeps
    /// in registers, not through the plant in memory, and the parameters' loads are hoisted out
    /// (2% of a planner's instructions).
    pub fn step_held(&mut self, cmd: Actuation, n: usize) {
        if !self.delay.is_empty() {
            // Each step takes its throttle from the delay line.
            for _ in 0..n {
                self.step(cmd);
            }
            return;
        }
        let (mut state, mut trig) = (self.state, self.trig);
        for _ in 0..n {
            (state, trig) = split_step(&self.params, &state, &trig, cmd, &self.constants);
        }
        (self.state, self.trig) = (state, trig);
    }

    /// Advances one physics step `dt` under `cmd`; the throttle reaches the car after the dead
    /// time, the steering at once.
    pub fn step(&mut self, cmd: Actuation) {
        let throttle = match self.delay.get_mut(self.head) {
            Some(slot) => {
                let oldest = std::mem::replace(slot, cmd.throttle);
                // A wrap, not `%`: an integer division every physics step is not free.
                self.head += 1;
                if self.head == self.delay.len() {
                    self.head = 0;
                }
                oldest
            }
            None => cmd.throttle,
        };
        (self.state, self.trig) = split_step(
            &self.params,
            &self.state,
            &self.trig,
            Actuation {
                steer: cmd.steer,
                throttle,
            },
            &self.constants,
        );
    }
}

/// Delay-line length for a dead time, as a float so an absurd ratio can be refused before the
/// cast; rounds to the nearest step.
fn delay_steps(dead_time: f64, dt: f64) -> f64 {
    let steps = (dead_time / dt).round();
    if steps.is_finite() && steps > 0.0 {
        steps
    } else {
        0.0
    }
}

/// `Kn(v)`, kept away from zero so the inverse model never divides by zero on odd coefficients.
fn kn_safe(p: &VehicleParams, v: f64) -> f64 {
    p.kn_at(v).max(1e-9)
}

/// The throttle that holds speed `v` (zero acceleration).
fn hold_throttle(p: &VehicleParams, v: f64) -> f64 {
    throttle_for_accel(p, v.max(0.0), 0.0)
}

/// The inverse of the longitudinal model: the `u` with `(Kn(v) u - v) / tau_v = accel`.
///
/// It ignores the clamp, so it is exact only for `accel` in `[-max_decel, max_accel]`; a value
/// outside just saturates in the plant. `Kn(v)` is floored at 1e-9 to stay finite.
pub fn throttle_for_accel(p: &VehicleParams, v: f64, accel: f64) -> f64 {
    (p.speed_tau * accel + v) / kn_safe(p, v)
}

/// The ODE right-hand side of SPEC 1, with every clamp applied (see the module doc): returns
/// `(x', y', theta', v', delta')` in a [`CarState`].
pub fn derivative(p: &VehicleParams, s: &CarState, cmd: Actuation) -> CarState {
    derivative_with(p, s, &Trig::of(p, s), cmd)
}

/// The largest angle step (rad) [`Trig::moved`] takes by series instead of calling `sin_cos`
/// and `tan` again: a stage of a step at the default rates moves the heading by under 0.01 rad
/// and the steering angle by about 0.01 rad. At 0.02 the series below are exact to well under
/// one unit in the last place.
const SERIES_STEP: f64 = 0.02;

/// The transcendental functions a derivative needs at one state: `sin` and `cos` of the
/// heading, `tan` of the clamped steering angle.
///
/// An RK4 step evaluates them at four stages whose angles differ from the first by tiny
/// amounts; [`Trig::moved`] gets the other three from the first by the angle-addition formulas
/// and short series, a third of the cost of calling `sin_cos` and `tan` each time (together
/// they were most of the model's time, and the model most of the planner's).
#[derive(Debug, Clone, Copy)]
struct Trig {
    theta: f64,
    sin: f64,
    cos: f64,
    /// The clamped steering angle and its tangent.
    delta: f64,
    tan: f64,
}

impl Trig {
    fn of(p: &VehicleParams, s: &CarState) -> Self {
        let delta = s.delta.clamp(-p.max_steer, p.max_steer);
        let (sin, cos) = s.theta.sin_cos();
        Self {
            theta: s.theta,
            sin,
            cos,
            delta,
            tan: delta.tan(),
        }
    }

    /// The same functions at `s`, a state whose angles are near `self`'s.
    fn moved(&self, p: &VehicleParams, s: &CarState) -> Self {
        let (delta, tan) = self.steered(p, s.delta);
        let (sin, cos) = self.turned(s.theta);
        Self {
            theta: s.theta,
            sin,
            cos,
            delta,
            tan,
        }
    }

    /// `sin` and `cos` of a heading `theta` near `self.theta`.
    #[inline(always)]
    fn turned(&self, theta: f64) -> (f64, f64) {
        let a = theta - self.theta;
        if a.abs() <= SERIES_STEP {
            // sin(t + a) = sin t cos a + cos t sin a, with the Taylor series of sin a and cos a
            // to a^7 and a^8 (the next terms are below 1e-20 here).
            let a2 = a * a;
            // Multiplications by the reciprocals: a division takes several times as long.
            let sa = a
                * (1.0 - a2 * (1.0 / 6.0) * (1.0 - a2 * (1.0 / 20.0) * (1.0 - a2 * (1.0 / 42.0))));
            let ca = 1.0
                - a2 * 0.5
                    * (1.0
                        - a2 * (1.0 / 12.0)
                            * (1.0 - a2 * (1.0 / 30.0) * (1.0 - a2 * (1.0 / 56.0))));
            (self.sin * ca + self.cos * sa, self.cos * ca - self.sin * sa)
        } else {
            theta.sin_cos()
        }
    }

    /// A steering angle near `self.delta`, clamped to `max_steer`, and its tangent.
    #[inline(always)]
    fn steered(&self, p: &VehicleParams, delta: f64) -> (f64, f64) {
        let delta = delta.clamp(-p.max_steer, p.max_steer);
        let b = delta - self.delta;
        let tan = if b == 0.0 {
            self.tan
        } else if b.abs() <= SERIES_STEP {
            // tan(d + b) = (tan d + tan b) / (1 - tan d tan b), with the series of tan b to b^9
            // (the next term is below 1e-20 here).
            let b2 = b * b;
            let tb = b
                * (1.0
                    + b2 * (1.0 / 3.0
                        + b2 * (2.0 / 15.0 + b2 * (17.0 / 315.0 + b2 * (62.0 / 2835.0)))));
            (self.tan + tb) / (1.0 - self.tan * tb)
        } else {
            delta.tan()
        };
        (delta, tan)
    }
}

/// The steering angle the actuator moves toward: the command within the limit; a NaN command
/// holds the current angle `delta` (fail safe, see the module doc).
#[inline(always)]
fn steer_target(p: &VehicleParams, delta: f64, cmd: Actuation) -> f64 {
    if cmd.steer.is_nan() {
        delta
    } else {
        cmd.steer.clamp(-p.max_steer, p.max_steer)
    }
}

/// The throttle the speed channel sees: a NaN command brakes fully (fail safe).
#[inline(always)]
fn applied_throttle(cmd: Actuation) -> f64 {
    if cmd.throttle.is_nan() {
        FULL_BRAKE_THROTTLE
    } else {
        cmd.throttle
    }
}

/// [`derivative`] with the transcendental functions of `s` already computed.
// Always inlined: an RK4 step calls it four times, and the call costs as much as the body.
#[inline(always)]
fn derivative_with(p: &VehicleParams, s: &CarState, trig: &Trig, cmd: Actuation) -> CarState {
    let v = s.v.max(0.0);
    let delta = trig.delta;

    let target = steer_target(p, delta, cmd);
    let delta_rate = ((target - delta) / p.steer_tau).clamp(-p.steer_rate, p.steer_rate);
    let accel = longitudinal_accel(p, v, applied_throttle(cmd), 1.0 / p.speed_tau);
    CarState {
        x: v * trig.cos,
        y: v * trig.sin,
        theta: v / p.wheelbase * trig.tan,
        v: accel,
        delta: delta_rate,
    }
}

/// One step of length `dt` of the plant's integrator (see the module doc), without dead time.
///
/// The memoryless form of [`Plant::step`]: the sine, cosine and tangent at `s` come from libm
/// here, from the plant's last step there, so the two agree to a few units in the last place.
pub fn step(p: &VehicleParams, s: &CarState, cmd: Actuation, dt: f64) -> CarState {
    split_step(p, s, &Trig::of(p, s), cmd, &StepConstants::new(p, dt)).0
}

/// What a step of the split integrator needs of the parameters and the step length, computed
/// once per plant rather than every step (a division costs as much as ten multiplications).
#[derive(Debug, Clone, Copy)]
struct StepConstants {
    dt: f64,
    /// `dt / 2`.
    half_dt: f64,
    /// `exp(-dt / tau_delta)`: the share of the gap to its command that the steering lag leaves
    /// after one step.
    steer_decay: f64,
    /// The slew-rate limit over one step, rad.
    max_steer_move: f64,
    /// `1 / tau_v`.
    inv_speed_tau: f64,
    /// `dt / (2 L)`.
    half_dt_per_wheelbase: f64,
}

impl StepConstants {
    fn new(p: &VehicleParams, dt: f64) -> Self {
        Self {
            dt,
            half_dt: 0.5 * dt,
            steer_decay: (-dt / p.steer_tau).exp(),
            max_steer_move: p.steer_rate * dt,
            inv_speed_tau: 1.0 / p.speed_tau,
            half_dt_per_wheelbase: 0.5 * dt / p.wheelbase,
        }
    }
}

/// The split step: the actuators first, then the pose over the old and new actuator states.
///
/// `trig` holds the transcendental functions at `s`; the step returns them at the new state
/// too, so a plant stepping on pays for no `sin_cos` or `tan` call while its angles move by
/// less than [`SERIES_STEP`] a step.
#[inline(always)]
fn split_step(
    p: &VehicleParams,
    s: &CarState,
    trig: &Trig,
    cmd: Actuation,
    k: &StepConstants,
) -> (CarState, Trig) {
    let v = s.v.max(0.0);
    let delta = trig.delta;

    // Steering: the first-order lag toward the command with the slew-rate limit, solved exactly
    // over the step (the command is held).
    let target = steer_target(p, delta, cmd);
    let (delta_next, tan_next) = trig.steered(p, steer_lag(p, delta, target, k));

    // Speed: Heun's method (the explicit trapezoidal rule), second order like the pose below;
    // a saturated acceleration is integrated exactly.
    let throttle = applied_throttle(cmd);
    let accel = longitudinal_accel(p, v, throttle, k.inv_speed_tau);
    let predicted = (v + k.dt * accel).max(0.0);
    let accel_next = longitudinal_accel(p, predicted, throttle, k.inv_speed_tau);
    let v_next = (v + k.half_dt * (accel + accel_next)).max(0.0);

    // The pose: the trapezoidal rule over the step's two ends, the heading first (its rate at
    // both ends is known now), then the position with both headings.
    let theta_next = s.theta + k.half_dt_per_wheelbase * (v * trig.tan + v_next * tan_next);
    let (sin_next, cos_next) = trig.turned(theta_next);
    let next = CarState {
        x: s.x + k.half_dt * (v * trig.cos + v_next * cos_next),
        y: s.y + k.half_dt * (v * trig.sin + v_next * sin_next),
        theta: wrap_angle(theta_next),
        v: v_next,
        delta: delta_next,
    };
    let trig_next = Trig {
        // Wrapping moves the angle by whole turns: sine and cosine stay.
        theta: next.theta,
        sin: sin_next,
        cos: cos_next,
        delta: delta_next,
        tan: tan_next,
    };
    (next, trig_next)
}

/// `v' = (Kn(v) u - v) / tau_v` at speed `v >= 0`, clamped, and never braking a car at rest.
#[inline(always)]
fn longitudinal_accel(p: &VehicleParams, v: f64, throttle: f64, inv_speed_tau: f64) -> f64 {
    let accel = ((p.kn_at(v) * throttle - v) * inv_speed_tau).clamp(-p.max_decel, p.max_accel);
    if v <= 0.0 && accel < 0.0 {
        // No reversing: brakes hold a stopped car.
        0.0
    } else {
        accel
    }
}

/// The steering angle one step after `delta` under a held command `target` (within the
/// limits): `delta' = clamp((target - delta) / tau, -rate, rate)` solved exactly. While the gap
/// exceeds `rate * tau` the angle moves at the slew rate; then it closes the gap exponentially.
#[inline(always)]
fn steer_lag(p: &VehicleParams, delta: f64, target: f64, k: &StepConstants) -> f64 {
    let gap = target - delta;
    let slew_gap = p.steer_rate * p.steer_tau;
    if gap.abs() <= slew_gap {
        return target - gap * k.steer_decay;
    }
    // Slewing for the whole step unless the gap comes down to `slew_gap` within it (compared
    // as distances: the time it takes needs a division, and most slewing steps slew throughout).
    if gap.abs() - slew_gap >= k.max_steer_move {
        delta + gap.signum() * k.max_steer_move
    } else {
        // Time at the slew rate before the gap is down to `slew_gap`.
        let slewing = (gap.abs() - slew_gap) / p.steer_rate;
        target - gap.signum() * slew_gap * (-(k.dt - slewing) / p.steer_tau).exp()
    }
}

/// One classic RK4 step of the ODE ([`derivative`], with its clamps), the reference the plant's
/// integrator is measured against; it costs about four times as much.
pub fn rk4_step(p: &VehicleParams, s: &CarState, cmd: Actuation, dt: f64) -> CarState {
    let trig = Trig::of(p, s);
    let stage = |k: &CarState, h: f64| {
        let at = axpy(s, k, h);
        derivative_with(p, &at, &trig.moved(p, &at), cmd)
    };
    let k1 = derivative_with(p, s, &trig, cmd);
    let k2 = stage(&k1, 0.5 * dt);
    let k3 = stage(&k2, 0.5 * dt);
    let k4 = stage(&k3, dt);
    rk4_combine(p, s, [k1, k2, k3, k4], dt)
}

/// The RK4 weighted sum of the four stage derivatives, with the bounds enforced once more.
fn rk4_combine(p: &VehicleParams, s: &CarState, k: [CarState; 4], dt: f64) -> CarState {
    let w = dt / 6.0;
    let comb = |a: f64, f: fn(&CarState) -> f64| {
        a + w * (f(&k[0]) + 2.0 * f(&k[1]) + 2.0 * f(&k[2]) + f(&k[3]))
    };
    CarState {
        x: comb(s.x, |c| c.x),
        y: comb(s.y, |c| c.y),
        theta: wrap_angle(comb(s.theta, |c| c.theta)),
        v: comb(s.v, |c| c.v).max(0.0),
        delta: comb(s.delta, |c| c.delta).clamp(-p.max_steer, p.max_steer),
    }
}

/// `s + h k`, one RK4 stage; theta is left unwrapped inside a step.
fn axpy(s: &CarState, k: &CarState, h: f64) -> CarState {
    CarState {
        x: s.x + h * k.x,
        y: s.y + h * k.y,
        theta: s.theta + h * k.theta,
        v: s.v + h * k.v,
        delta: s.delta + h * k.delta,
    }
}

/// An angle wrapped into (-pi, pi]. NaN stays NaN; no loops, so any input is cheap.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        // The common case, returned bit for bit: rewrapping would add rounding every step.
        return a;
    }
    // pi - ((pi - a) mod 2pi) lies in (-pi, pi]; the guard catches rem_euclid rounding up to 2pi.
    let r = PI - (PI - a).rem_euclid(TAU);
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    const DT: f64 = 0.01;

    /// Parameters with a constant Kn, where the speed channel is exactly first order.
    fn linear_speed_params() -> VehicleParams {
        VehicleParams {
            kn: [0.0, 0.0, 49.1208],
            ..VehicleParams::default()
        }
    }

    /// A steering command `steer` with no throttle.
    fn steering(steer: f64) -> Actuation {
        Actuation {
            steer,
            throttle: 0.0,
        }
    }

    fn run(p: &VehicleParams, mut s: CarState, cmd: Actuation, steps: usize) -> CarState {
        for _ in 0..steps {
            s = step(p, &s, cmd, DT);
        }
        s
    }

    #[test]
    fn a_straight_line_at_constant_speed_covers_v_t() {
        let p = VehicleParams::default();
        let v = 2.0;
        let s0 = CarState {
            theta: 0.3,
            v,
            ..CarState::default()
        };
        let cmd = Actuation {
            steer: 0.0,
            throttle: throttle_for_accel(&p, v, 0.0),
        };
        let s = run(&p, s0, cmd, 1000);
        let t = 10.0;
        assert!((s.v - v).abs() < 1e-9, "speed drifted to {}", s.v);
        assert!((s.x - v * t * 0.3f64.cos()).abs() < 1e-6);
        assert!((s.y - v * t * 0.3f64.sin()).abs() < 1e-6);
        assert_eq!(s.theta, 0.3);
    }

    #[test]
    fn a_constant_steer_drives_a_circle_of_radius_wheelbase_over_tan_delta() {
        let p = VehicleParams::default();
        let (v, delta) = (3.0, 0.4f64);
        let radius = p.wheelbase / delta.tan();
        let cmd = Actuation {
            steer: delta,
            throttle: throttle_for_accel(&p, v, 0.0),
        };
        let mut s = CarState {
            v,
            delta,
            ..CarState::default()
        };
        // Turning left from the origin heading east: the centre is (0, R).
        let lap_steps = (2.0 * PI * radius / v / DT).round() as usize;
        let mut worst = 0.0f64;
        for _ in 0..lap_steps {
            s = step(&p, &s, cmd, DT);
            let r = s.x.hypot(s.y - radius);
            worst = worst.max((r - radius).abs() / radius);
        }
        assert!(worst < 1e-3, "radius off by {worst} relative");
        // After one lap the car is back near the start, heading east again.
        assert!(
            s.x.hypot(s.y) < 2.0 * v * DT,
            "lap ends at ({}, {})",
            s.x,
            s.y
        );
        assert!(wrap_angle(s.theta).abs() < 2.0 * v * DT / radius);
    }

    #[test]
    fn a_small_throttle_step_gives_the_first_order_response_and_steady_state_kn_u() {
        let p = linear_speed_params();
        let u = 0.01;
        let v_ss = p.kn[2] * u;
        // Initial acceleration v_ss / tau = 0.04 m/s^2, far from the 3 m/s^2 clamp.
        assert!(v_ss / p.speed_tau < p.max_accel);
        let cmd = Actuation {
            steer: 0.0,
            throttle: u,
        };
        let mut s = CarState::default();
        for k in 1..=6000 {
            s = step(&p, &s, cmd, DT);
            let t = k as f64 * DT;
            // Heun's method shrinks the gap to the steady state by 1 - h + h^2 / 2 a step
            // (h = dt / tau) where the exact solution has e^-h, h^3 / 6 less: after k steps
            // v_ss e^-(k h) k h^3 / 6 off, at most v_ss e^-1 h^2 / 6 = 2.1e-8 m/s (at t = tau).
            let expected = v_ss * (1.0 - (-t / p.speed_tau).exp());
            assert!(
                (s.v - expected).abs() < 3e-8,
                "t = {t}: v = {} vs {expected}",
                s.v
            );
        }
        // 60 s = 5 tau: within 1 % of the steady state Kn u.
        assert!((s.v - v_ss).abs() < 0.01 * v_ss);
    }

    #[test]
    fn the_speed_dependent_gain_sets_the_steady_state_where_v_equals_kn_of_v_times_u() {
        let p = VehicleParams::default();
        let u = 0.02;
        let s = run(
            &p,
            CarState::default(),
            Actuation {
                steer: 0.0,
                throttle: u,
            },
            30_000,
        );
        assert!(
            (s.v - p.kn_at(s.v) * u).abs() < 1e-6,
            "v = {}, Kn(v) u = {}",
            s.v,
            p.kn_at(s.v) * u
        );
    }

    #[test]
    fn acceleration_is_clamped_at_max_accel_and_braking_at_max_decel() {
        let p = VehicleParams::default();
        let s = run(
            &p,
            CarState::default(),
            Actuation {
                steer: 0.0,
                throttle: 10.0,
            },
            50,
        );
        assert!(
            (s.v - p.max_accel * 0.5).abs() < 1e-9,
            "v after 0.5 s = {}",
            s.v
        );
        let fast = CarState {
            v: 4.0,
            ..CarState::default()
        };
        let s = run(&p, fast, Actuation::full_brake(0.0), 40);
        assert!(
            (s.v - (4.0 - p.max_decel * 0.4)).abs() < 1e-9,
            "v after 0.4 s = {}",
            s.v
        );
        // Full braking from 4 m/s stops in 0.8 s after 1.6 m, and the car stays there.
        let s = run(&p, fast, Actuation::full_brake(0.0), 300);
        assert_eq!(s.v, 0.0);
        assert!(
            (s.x - 4.0 * 4.0 / (2.0 * p.max_decel)).abs() < 1e-3,
            "stopped at {}",
            s.x
        );
    }

    #[test]
    fn a_nan_throttle_brakes_and_a_nan_steer_holds_the_angle() {
        let p = VehicleParams::default();
        let s0 = CarState {
            v: 2.0,
            delta: 0.1,
            ..CarState::default()
        };
        let s = step(
            &p,
            &s0,
            Actuation {
                steer: f64::NAN,
                throttle: f64::NAN,
            },
            DT,
        );
        assert!((s.v - (2.0 - p.max_decel * DT)).abs() < 1e-12);
        assert_eq!(s.delta, 0.1);
    }

    #[test]
    fn a_steering_step_follows_the_first_order_lag_when_the_slew_limit_is_idle() {
        let p = VehicleParams::default();
        let target = 0.05; // initial rate 0.5 rad/s, below the 1.2 rad/s limit
        let mut s = CarState::default();
        for k in 1..=50 {
            s = step(&p, &s, steering(target), DT);
            let expected = target * (1.0 - (-(k as f64) * DT / p.steer_tau).exp());
            assert!(
                (s.delta - expected).abs() < 1e-6,
                "k = {k}: {} vs {expected}",
                s.delta
            );
        }
    }

    #[test]
    fn a_large_steering_step_is_slew_limited_then_clamped_at_max_steer() {
        let p = VehicleParams::default();
        // Lag rate would be 0.5 / 0.1 = 5 rad/s; the limit 1.2 rad/s holds while
        // (0.5 - delta) / tau > 1.2, i.e. up to delta = 0.38 at t = 0.317 s.
        let s = run(&p, CarState::default(), steering(0.5), 20);
        assert!(
            (s.delta - 1.2 * 0.2).abs() < 1e-9,
            "delta(0.2 s) = {}",
            s.delta
        );
        // Then the lag takes over where the gap is rate * tau = 0.12 (t1 = 0.38 / 1.2 s): the
        // exact solution, also across the step in which it switches.
        let t1 = 0.38 / 1.2;
        let mut s = CarState::default();
        for k in 1..=100 {
            s = step(&p, &s, steering(0.5), DT);
            let t = k as f64 * DT;
            let exact = if t <= t1 {
                1.2 * t
            } else {
                0.5 - 0.12 * (-(t - t1) / p.steer_tau).exp()
            };
            assert!((s.delta - exact).abs() < 1e-12, "t = {t}: {}", s.delta);
        }
        // A command beyond the limit is clamped: the angle approaches max_steer, never passes it.
        let s = run(&p, CarState::default(), steering(5.0), 200);
        assert!(
            s.delta <= p.max_steer && p.max_steer - s.delta < 1e-6,
            "delta = {}",
            s.delta
        );
    }

    #[test]
    fn dead_time_delays_the_speed_response_by_exactly_t() {
        let dead_time = 0.3;
        let p = VehicleParams {
            dead_time,
            ..VehicleParams::default()
        };
        let mut delayed = Plant::new(p, CarState::default(), DT);
        let mut direct = Plant::new(
            VehicleParams {
                dead_time: 0.0,
                ..p
            },
            CarState::default(),
            DT,
        );
        assert!((delayed.effective_dead_time() - dead_time).abs() < 1e-12);
        let cmd = Actuation {
            steer: 0.0,
            throttle: 0.05,
        };
        let n = 30;
        let mut direct_trace = Vec::new();
        for _ in 0..200 {
            delayed.step(cmd);
            direct.step(cmd);
            direct_trace.push(direct.state().v);
            if direct_trace.len() <= n {
                assert_eq!(delayed.state().v, 0.0, "the delayed car moved early");
            } else {
                assert_eq!(delayed.state().v, direct_trace[direct_trace.len() - 1 - n]);
            }
        }
    }

    #[test]
    fn a_plant_started_at_speed_cruises_through_its_dead_time() {
        let p = VehicleParams {
            dead_time: 0.2,
            ..VehicleParams::default()
        };
        let mut plant = Plant::new(
            p,
            CarState {
                v: 3.0,
                ..CarState::default()
            },
            DT,
        );
        for _ in 0..20 {
            plant.step(Actuation::full_brake(0.0));
        }
        assert!(
            (plant.state().v - 3.0).abs() < 1e-9,
            "v = {}",
            plant.state().v
        );
        plant.step(Actuation::full_brake(0.0));
        assert!(plant.state().v < 3.0);
    }

    #[test]
    fn a_plant_resumed_from_a_memory_steps_on_bit_for_bit() {
        let p = VehicleParams {
            dead_time: 0.2,
            ..VehicleParams::default()
        };
        let cmd = |k: usize| Actuation {
            steer: 0.3 * (k as f64 * 0.05).sin(),
            throttle: if k % 70 < 50 { 0.08 } else { -0.1 },
        };
        let mut original = Plant::new(p, CarState::default(), DT);
        // Midway through its dead time and with its angles moving: every part of the memory
        // matters.
        for k in 0..137 {
            original.step(cmd(k));
        }
        let memory = original.memory();
        assert_eq!(memory.state(), original.state());
        // Resumed on a plant elsewhere, with other commands in its delay line.
        let mut elsewhere = Plant::new(
            p,
            CarState {
                x: 40.0,
                v: 5.0,
                ..CarState::default()
            },
            DT,
        );
        elsewhere.step(cmd(3));
        let mut resumed = elsewhere.resume(&memory);
        for k in 137..400 {
            original.step(cmd(k));
            resumed.step(cmd(k));
            assert_eq!(resumed.state(), original.state(), "step {k}");
        }
    }

    #[test]
    fn try_new_refuses_a_bad_step_and_new_does_not_panic_on_it() {
        let p = VehicleParams::default();
        assert_eq!(
            Plant::try_new(p, CarState::default(), 0.0).err(),
            Some(PlantNewError::Step(0.0))
        );
        let huge = VehicleParams {
            dead_time: 1e9,
            ..p
        };
        assert!(matches!(
            Plant::try_new(huge, CarState::default(), DT),
            Err(PlantNewError::DeadTimeTooLong { .. })
        ));
        let plant = Plant::new(huge, CarState::default(), f64::NAN);
        assert_eq!(plant.dt(), FALLBACK_DT);
        assert!(plant.effective_dead_time() <= MAX_DELAY_STEPS as f64 * FALLBACK_DT);
    }

    #[test]
    fn wrap_angle_maps_into_minus_pi_exclusive_to_pi_inclusive() {
        assert_eq!(wrap_angle(0.0), 0.0);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_angle(-2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_angle(-PI + 1e-9) - (-PI + 1e-9)).abs() < 1e-12);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    proptest! {
        #[test]
        fn the_speed_never_goes_negative_whatever_the_throttle(
            v0 in 0.0f64..6.0,
            throttles in proptest::collection::vec(-1e3f64..1e3, 1..200),
        ) {
            let p = VehicleParams::default();
            let mut s = CarState { v: v0, ..CarState::default() };
            for u in throttles {
                s = step(&p, &s, Actuation { steer: 0.2, throttle: u }, DT);
                prop_assert!(s.v >= 0.0);
            }
        }

        #[test]
        fn a_held_command_for_n_steps_is_n_steps_bit_for_bit(
            v0 in 0.0f64..6.0,
            delta0 in -0.7f64..0.7,
            dead_time in prop_oneof![Just(0.0), 0.0f64..0.3],
            commands in proptest::collection::vec(
                (prop_oneof![-1.0f64..1.0, Just(f64::NAN)],
                 prop_oneof![-1.0f64..1.0, Just(f64::NAN), Just(FULL_BRAKE_THROTTLE)],
                 1usize..6),
                1..40),
        ) {
            let p = VehicleParams { dead_time, ..VehicleParams::default() };
            let start = CarState { x: 1.0, y: -2.0, theta: 3.0, v: v0, delta: delta0 };
            let (mut held, mut stepped) = (Plant::new(p, start, DT), Plant::new(p, start, DT));
            for (steer, throttle, n) in commands {
                let cmd = Actuation { steer, throttle };
                held.step_held(cmd, n);
                for _ in 0..n {
                    stepped.step(cmd);
                }
                let bits = |s: CarState| [s.x, s.y, s.theta, s.v, s.delta].map(f64::to_bits);
                prop_assert_eq!(bits(held.state()), bits(stepped.state()));
            }
        }

        #[test]
        fn wrapped_angles_stay_in_range_and_equal_the_input_modulo_two_pi(a in -1e4f64..1e4) {
            let w = wrap_angle(a);
            prop_assert!(w > -PI && w <= PI);
            prop_assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                || (1.0 - ((a - w) / (2.0 * PI)).fract().abs()) < 1e-9);
        }
    }

    /// RK4 as textbook, every stage through [`derivative`] (libm's `sin_cos` and `tan`).
    fn textbook_step(p: &VehicleParams, s: &CarState, cmd: Actuation, dt: f64) -> CarState {
        let k1 = derivative(p, s, cmd);
        let k2 = derivative(p, &axpy(s, &k1, 0.5 * dt), cmd);
        let k3 = derivative(p, &axpy(s, &k2, 0.5 * dt), cmd);
        let k4 = derivative(p, &axpy(s, &k3, dt), cmd);
        rk4_combine(p, s, [k1, k2, k3, k4], dt)
    }

    proptest! {
        #[test]
        fn moved_trig_matches_libm(
            theta in -PI..PI,
            delta in -0.6f64..0.6,
            a in -0.03f64..0.03,
            b in -0.03f64..0.03,
        ) {
            let p = VehicleParams::default();
            let s = CarState { theta, delta, ..CarState::default() };
            let moved = CarState { theta: theta + a, delta: delta + b, ..s };
            let t = Trig::of(&p, &s).moved(&p, &moved);
            let exact = Trig::of(&p, &moved);
            // A few units in the last place, inside and outside the series' range.
            prop_assert!((t.sin - exact.sin).abs() <= 4e-16, "sin {} vs {}", t.sin, exact.sin);
            prop_assert!((t.cos - exact.cos).abs() <= 4e-16, "cos {} vs {}", t.cos, exact.cos);
            prop_assert!((t.tan - exact.tan).abs() <= 8e-16, "tan {} vs {}", t.tan, exact.tan);
        }
    }

    /// 20 s of weaving at the default rates, hard steering both ways and speed changes: the
    /// command at step `k`.
    fn weaving(p: &VehicleParams, k: usize) -> Actuation {
        let t = k as f64 * DT;
        Actuation {
            steer: 0.6 * (0.7 * t).sin().signum(),
            throttle: throttle_for_accel(p, 2.0 + (0.3 * t).sin(), 1.0),
        }
    }

    fn pose_gap(a: &CarState, b: &CarState) -> f64 {
        (a.x - b.x)
            .abs()
            .max((a.y - b.y).abs())
            .max(wrap_angle(a.theta - b.theta).abs())
    }

    #[test]
    fn the_plant_steps_like_the_memoryless_step_over_a_weaving_drive() {
        // The plant carries its sines and tangents from step to step; the free step calls libm.
        let p = VehicleParams::default();
        let start = CarState {
            v: 1.0,
            ..CarState::default()
        };
        let mut plant = Plant::new(p, start, DT);
        let mut free = start;
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            plant.step(weaving(&p, k));
            free = step(&p, &free, weaving(&p, k), DT);
            worst = worst.max(pose_gap(&plant.state(), &free));
        }
        assert!(worst < 1e-9, "{worst}");
        let end = plant.state();
        assert!(end.v > 1.0 && end.x.hypot(end.y) > 5.0, "it drove: {end:?}");
    }

    #[test]
    fn the_split_step_stays_within_two_millimetres_of_rk4_over_a_weaving_drive() {
        // The reference: classic RK4 at the same step, textbook, every stage through libm.
        let p = VehicleParams::default();
        let mut split = CarState {
            v: 1.0,
            ..CarState::default()
        };
        let mut rk4 = split;
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            split = step(&p, &split, weaving(&p, k), DT);
            rk4 = textbook_step(&p, &rk4, weaving(&p, k), DT);
            worst = worst.max(pose_gap(&split, &rk4));
        }
        assert!(worst < 2e-3, "{worst}");
        // The fast RK4 agrees with the textbook one.
        let mut fast = CarState {
            v: 1.0,
            ..CarState::default()
        };
        let mut textbook = fast;
        for k in 0..2000 {
            fast = rk4_step(&p, &fast, weaving(&p, k), DT);
            textbook = textbook_step(&p, &textbook, weaving(&p, k), DT);
            assert!(pose_gap(&fast, &textbook) < 1e-9);
        }
    }
}
