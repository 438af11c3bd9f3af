//! Acceptance: each speed controller in closed loop with the vehicle model answers speed steps
//! (SPEC 3). The plant integrates at 0.01 s, the controller runs at 25 Hz, as in the world.
//!
//! Run with `--nocapture` to see the measured numbers.

use control::metrics::{step_response, StepResponse};
use control::{AnySpeedController, Fuzzy, Pi, SpeedController};
use vehicle::{Actuation, CarState, Plant, VehicleParams};

const CONTROL_DT: f64 = 0.04;
const PHYSICS_DT: f64 = 0.01;

/// Runs `controller` on `plant_params` from steady `v0` with command `v1` for `seconds`;
/// returns the speed every control tick (the first at t = 0).
fn step_trace(
    mut controller: AnySpeedController,
    plant_params: VehicleParams,
    v0: f64,
    v1: f64,
    seconds: f64,
) -> Vec<f64> {
    let mut plant = Plant::new(
        plant_params,
        CarState {
            v: v0,
            ..CarState::default()
        },
        PHYSICS_DT,
    );
    let ticks = (seconds / CONTROL_DT).round() as usize;
    let mut trace = Vec::with_capacity(ticks + 1);
    trace.push(v0);
    for _ in 0..ticks {
        let throttle = controller.throttle(v1, plant.state().v, CONTROL_DT);
        for _ in 0..4 {
            plant.step(Actuation {
                steer: 0.0,
                throttle,
            });
        }
        trace.push(plant.state().v);
    }
    trace
}

fn measure(
    name: &str,
    controller: AnySpeedController,
    plant: VehicleParams,
    v0: f64,
    v1: f64,
) -> StepResponse {
    let trace = step_trace(controller, plant, v0, v1, 40.0);
    let r = step_response(&trace, CONTROL_DT, v0, v1, 0.02);
    eprintln!(
        "{name} {v0} -> {v1} m/s: overshoot {:.2} %, rise (10-90 %) {:?} s, settling (2 %) {:?} s, \
         steady-state error {:.1e} m/s, error sign changes {}",
        100.0 * r.overshoot,
        r.rise_time,
        r.settling_time,
        r.steady_state_error,
        r.error_sign_changes
    );
    r
}

/// Settled within 2 % and stays there to the end of the 40 s run, and the error changed sign
/// at most twice: no sustained oscillation.
fn assert_settles(r: &StepResponse, within: f64) {
    let t = r.settling_time.unwrap_or(f64::INFINITY);
    assert!(t <= within, "settling time {t} s, allowed {within} s");
    assert!(
        r.error_sign_changes <= 2,
        "{} error sign changes",
        r.error_sign_changes
    );
    assert!(
        r.steady_state_error.abs() < 1e-3,
        "steady-state error {}",
        r.steady_state_error
    );
}

#[test]
fn the_pi_controller_settles_speed_steps_up_and_down_with_under_3_percent_overshoot() {
    let p = VehicleParams::default();
    for (v0, v1) in [(0.0, 3.0), (3.0, 1.0)] {
        let r = measure("PI", Pi::with_default_gains(&p).into(), p, v0, v1);
        assert!(r.overshoot < 0.03, "overshoot {}", r.overshoot);
        // The fast pole alone (-0.65) gives 2 % in 6 s; allow some for Kn(v) and the clamp.
        assert_settles(&r, 8.0);
    }
}

#[test]
fn the_literal_eq_14_pi_overshoots_a_step_by_about_6_5_percent() {
    // Why the default set-point weight is 0.8, not 1: the zero at -ki/kp = -0.2 (see pi.rs).
    let p = VehicleParams::default();
    let gains = control::PiGains {
        setpoint_weight: 1.0,
        ..control::PiGains::default()
    };
    let pi = Pi::new(&p, gains).expect("valid gains");
    let r = measure("PI b=1", pi.into(), p, 0.0, 3.0);
    assert!(
        r.overshoot > 0.05 && r.overshoot < 0.08,
        "overshoot {}",
        r.overshoot
    );
    assert_settles(&r, 15.0);
}

#[test]
fn the_fuzzy_controller_settles_speed_steps_up_and_down_with_under_1_percent_overshoot() {
    // Bound: through the inverse speed model the loop is close to v' = a(e), first order, so
    // an exact model leaves only the one-period lag of de and the 25 Hz sampling to overshoot
    // with; 1 % covers that (measured: 0 %).
    let p = VehicleParams::default();
    for (v0, v1) in [(0.0, 3.0), (3.0, 1.0)] {
        let r = measure("fuzzy", Fuzzy::with_default_config(&p).into(), p, v0, v1);
        assert!(r.overshoot < 0.01, "overshoot {}", r.overshoot);
        // The first 2.25 m/s at the 3 m/s^2 clamp, then a = 4 e: about 1.5 s.
        assert_settles(&r, 2.5);
    }
}

#[test]
fn both_controllers_settle_with_a_0_2_s_dead_time() {
    let p = VehicleParams {
        dead_time: 0.2,
        ..VehicleParams::default()
    };
    let pi = measure(
        "PI, T = 0.2 s",
        Pi::with_default_gains(&p).into(),
        p,
        0.0,
        3.0,
    );
    assert!(pi.overshoot < 0.03);
    assert!(pi.settling_time.is_some_and(|t| t < 8.0));
    // The fuzzy loop's gain of 4 /s with 0.2 s of delay has about 44 degrees of phase margin:
    // measured 4.3 % overshoot; it must settle, not ring.
    let fz = measure(
        "fuzzy, T = 0.2 s",
        Fuzzy::with_default_config(&p).into(),
        p,
        0.0,
        3.0,
    );
    assert!(fz.overshoot < 0.08, "overshoot {}", fz.overshoot);
    assert!(
        fz.settling_time.is_some_and(|t| t < 3.0),
        "settling {:?}",
        fz.settling_time
    );
}

#[test]
fn with_a_ten_percent_gain_error_in_the_model_pi_has_no_offset_and_fuzzy_a_small_one() {
    // The controllers believe the default car; the true Kn is 10 % higher.
    let model = VehicleParams::default();
    let [c2, c1, c0] = model.kn;
    let truth = VehicleParams {
        kn: [1.1 * c2, 1.1 * c1, 1.1 * c0],
        ..model
    };
    let pi = measure(
        "PI, Kn +10 %",
        Pi::with_default_gains(&model).into(),
        truth,
        0.0,
        3.0,
    );
    assert!(pi.steady_state_error.abs() < 1e-3);
    assert!(pi.overshoot < 0.03);
    // Fuzzy: no integrator, so an offset of about k v / (4 tau_v) = 0.1 * 3 / 48 = 6 mm/s.
    let fz = measure(
        "fuzzy, Kn +10 %",
        Fuzzy::with_default_config(&model).into(),
        truth,
        0.0,
        3.0,
    );
    assert!(
        fz.steady_state_error.abs() < 0.01,
        "offset {}",
        fz.steady_state_error
    );
    assert!(fz.overshoot < 0.01);
}

/// Neither controller carries the car past its top speed, whatever its state: a PI whose
/// integral wound up while the car was held at rest under a walking-pace reference (as behind
/// a leg's start after a stop), then a reference at the top speed; and both asked for more
/// than the top speed.
#[test]
fn no_controller_state_or_reference_takes_the_car_past_its_top_speed() {
    let p = VehicleParams::default();
    let top_of = |mut c: AnySpeedController, wind_up: bool, v_cmd: f64| {
        if wind_up {
            // Held at rest for 4 s: the integral gathers 0.5 m/s * 4 s.
            for _ in 0..100 {
                c.throttle_with_feedforward(0.5, 0.0, 0.0, CONTROL_DT);
            }
        }
        let mut plant = Plant::new(p, CarState::default(), PHYSICS_DT);
        let mut top: f64 = 0.0;
        for _ in 0..1000 {
            let throttle = c.throttle_with_feedforward(v_cmd, 0.0, plant.state().v, CONTROL_DT);
            for _ in 0..4 {
                plant.step(Actuation {
                    steer: 0.0,
                    throttle,
                });
            }
            top = top.max(plant.state().v);
        }
        (top, plant.state().v)
    };
    let pi = || AnySpeedController::from(Pi::with_default_gains(&p));
    let fuzzy = || AnySpeedController::from(Fuzzy::with_default_config(&p));
    for (name, c, wind_up, v_cmd) in [
        ("wound-up PI", pi(), true, p.max_speed),
        ("PI asked for 6 m/s", pi(), false, 6.0),
        ("fuzzy asked for 6 m/s", fuzzy(), false, 6.0),
    ] {
        let (top, end) = top_of(c, wind_up, v_cmd);
        assert!(top <= p.max_speed, "{name}: {top} m/s");
        // And it does get there.
        assert!(end > p.max_speed - 0.01, "{name}: ends at {end} m/s");
    }
}
