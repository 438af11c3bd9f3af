//! Acceptance: both steering laws, in closed loop with the PI speed controller, the speed
//! profile and the vehicle model, converge onto a straight line from offsets and heading errors
//! and follow a circle (SPEC 2).
//!
//! Run with `--nocapture` to see the measured errors.

use control::{
    simulate_with, AnyGuidance, ClosedLoop, Los, LosConfig, Pi, PurePursuit, RefPath, SpeedProfile,
};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_3};
use vehicle::{CarState, Plant, VehicleParams};

const CONTROL_DT: f64 = 0.04;
const PHYSICS_DT: f64 = 0.01;

#[derive(Debug, Clone, Copy)]
enum Law {
    PurePursuit,
    Los,
}

fn guidance(law: Law, p: &VehicleParams) -> AnyGuidance {
    match law {
        Law::PurePursuit => PurePursuit::with_default_anchor(p).into(),
        Law::Los => Los::new(p, LosConfig::default())
            .expect("valid LOS config")
            .into(),
    }
}

/// Drives `path` from `start` (profile from the start speed up to 3 m/s) for `metres` of
/// travel and returns, every control tick, the distance driven and `error(state)`.
fn drive(
    law: Law,
    path: RefPath,
    start: CarState,
    metres: f64,
    error: impl Fn(&CarState) -> f64,
) -> Vec<(f64, f64)> {
    let p = VehicleParams::default();
    let profile = SpeedProfile::plan(path.length(), start.v, 3.0, 1.5, 3.0, 0.5);
    let mut cl = ClosedLoop::new(
        guidance(law, &p),
        Pi::with_default_gains(&p),
        path,
        profile,
        CONTROL_DT,
    )
    .expect("valid closed loop");
    let mut plant = Plant::new(p, start, PHYSICS_DT);
    let mut driven = 0.0;
    let mut last = [start.x, start.y];
    let mut trace = Vec::new();
    simulate_with(&mut cl, &mut plant, 100_000, |s, _| {
        driven += (s.x - last[0]).hypot(s.y - last[1]);
        last = [s.x, s.y];
        trace.push((driven, error(s)));
        driven < metres
    });
    trace
}

/// Largest |error| once `after` metres have been driven.
fn worst_after(trace: &[(f64, f64)], after: f64) -> f64 {
    trace
        .iter()
        .filter(|(d, _)| *d >= after)
        .map(|(_, e)| e.abs())
        .fold(0.0, f64::max)
}

/// An eastbound line y = 0, 300 m long; the car starts 5 m along it.
fn straight_line_error(law: Law, offset: f64, heading: f64) -> (f64, f64) {
    let path = RefPath::new(vec![[0.0, 0.0], [300.0, 0.0]]).expect("valid path");
    let start = CarState {
        x: 5.0,
        y: offset,
        theta: heading,
        v: 2.0,
        delta: 0.0,
    };
    let trace = drive(law, path, start, 60.0, |s| s.y);
    (
        worst_after(&trace, 40.0),
        trace.iter().map(|(_, e)| e.abs()).fold(0.0, f64::max),
    )
}

#[test]
fn both_laws_converge_onto_a_straight_line_from_3_m_off_and_60_degrees_off_either_side() {
    for law in [Law::PurePursuit, Law::Los] {
        for offset in [3.0, -3.0] {
            for heading in [FRAC_PI_3, -FRAC_PI_3] {
                let (after_40, worst) = straight_line_error(law, offset, heading);
                eprintln!(
                    "{law:?} offset {offset:+} m, heading {heading:+.3}: |lateral| <= {after_40:.4} m \
                     after 40 m (worst {worst:.2} m)"
                );
                assert!(
                    after_40 < 0.2,
                    "{law:?} from ({offset}, {heading}): {after_40} m after 40 m"
                );
            }
        }
    }
}

/// A counter-clockwise circle of radius 15 m about the origin as a polyline of 0.25 m chords,
/// one and a quarter laps from (15, 0).
fn circle() -> RefPath {
    let r = 15.0;
    let n = (2.0 * std::f64::consts::PI * r / 0.25).round() as usize;
    let points = (0..=n + n / 4)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
            [r * a.cos(), r * a.sin()]
        })
        .collect();
    RefPath::new(points).expect("valid path")
}

#[test]
fn both_laws_follow_a_15_m_circle_within_half_a_metre_after_the_transient() {
    for law in [Law::PurePursuit, Law::Los] {
        let start = CarState {
            x: 15.0,
            y: 0.0,
            theta: FRAC_PI_2,
            v: 2.0,
            delta: 0.0,
        };
        let lap = 2.0 * std::f64::consts::PI * 15.0;
        let trace = drive(law, circle(), start, lap, |s| 15.0 - s.x.hypot(s.y));
        let worst = worst_after(&trace, 15.0);
        let inside_bias = trace
            .iter()
            .filter(|(d, _)| *d >= 15.0)
            .map(|(_, e)| *e)
            .fold(f64::INFINITY, f64::min);
        eprintln!("{law:?} on the 15 m circle: |radial error| <= {worst:.3} m after 15 m (min {inside_bias:.3} m)");
        assert!(worst < 0.5, "{law:?}: {worst} m");
    }
}

#[test]
fn los_switches_waypoints_round_the_corners_of_a_square_and_stops_at_the_last() {
    // Four 30 m sides: sparse waypoints, as LOS is meant for.
    let corners = vec![
        [0.0, 0.0],
        [30.0, 0.0],
        [30.0, 30.0],
        [0.0, 30.0],
        [0.0, 0.0],
    ];
    let path = RefPath::new(corners.clone()).expect("valid path");
    let p = VehicleParams::default();
    let profile = SpeedProfile::plan(path.length(), 2.0, 3.0, 1.5, 3.0, 0.5);
    let los = Los::new(&p, LosConfig::default()).expect("valid LOS config");
    let mut cl = ClosedLoop::new(
        los,
        Pi::with_default_gains(&p),
        path.clone(),
        profile,
        CONTROL_DT,
    )
    .expect("valid loop");
    let mut plant = Plant::new(
        p,
        CarState {
            v: 2.0,
            ..CarState::default()
        },
        PHYSICS_DT,
    );
    let mut worst_mid_side: f64 = 0.0;
    simulate_with(&mut cl, &mut plant, 100_000, |s, step| {
        // 20 m after each corner (before braking for the next) the car must be back on the line.
        let along = step.progress.s % 30.0;
        if (19.0..21.0).contains(&along) {
            worst_mid_side = worst_mid_side.max(path.distance_to(s.x, s.y));
        }
        s.v > 0.0 || step.v_ref > 0.0
    });
    let end = plant.state();
    eprintln!("LOS square: worst distance 20 m after a corner {worst_mid_side:.3} m, stopped at ({:.2}, {:.2})", end.x, end.y);
    assert!(
        worst_mid_side < 0.2,
        "{worst_mid_side} m off 20 m after a corner"
    );
    assert!(
        end.x.hypot(end.y) < 1.0,
        "stopped at ({}, {})",
        end.x,
        end.y
    );
    match cl.guidance() {
        AnyGuidance::Los(los) => assert_eq!(los.target_index(), corners.len() - 1),
        other => panic!("not LOS: {other:?}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn pure_pursuit_converges_from_any_start_within_3_m_and_60_degrees(
        offset in -3.0f64..=3.0, heading in -FRAC_PI_3..=FRAC_PI_3,
    ) {
        let (after_40, _) = straight_line_error(Law::PurePursuit, offset, heading);
        prop_assert!(after_40 < 0.2, "{} m after 40 m", after_40);
    }

    #[test]
    fn los_converges_from_any_start_within_3_m_and_60_degrees(
        offset in -3.0f64..=3.0, heading in -FRAC_PI_3..=FRAC_PI_3,
    ) {
        let (after_40, _) = straight_line_error(Law::Los, offset, heading);
        prop_assert!(after_40 < 0.2, "{} m after 40 m", after_40);
    }
}
