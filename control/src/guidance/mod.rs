//! Guidance: the steering laws of SPEC 2 behind one trait.
//!
//! Both laws turn the car toward a point on the reference path: [`PurePursuit`] aims from a
//! forward anchor at a point a speed-dependent distance ahead along the path (Kuwata et al.'s
//! CL-RRT law, eq. 6, 7, 13); [`Los`] aims at where a circle about the car cuts the current
//! waypoint segment (eq. 1-4). The hot path uses [`AnyGuidance`], an enum that dispatches by
//! `match`, so a simulated step has no virtual call.
//!
//! Sign convention for both: theta and every angle to a target are counter-clockwise positive,
//! and a positive steering angle turns left (theta' = v / L tan(delta)), so a target on the left
//! gives a positive command. A target behind the car (more than 90 degrees off the heading)
//! gets full lock toward its side: the geometric laws would give almost no steering there.

mod los;
mod pure_pursuit;

pub use los::{circle_segment_intersection, Los, LosConfig};
pub use pure_pursuit::{lookahead_distance, pure_pursuit_linear_poles, PurePursuit};

use crate::path::{Projection, RefPath};
use vehicle::CarState;

/// A steering law.
pub trait Guidance {
    /// The steering command for `state` following `path`, where `progress` is the rear axle's
    /// projection onto the path this control step and `v_cmd` the reference speed.
    fn steer(
        &mut self,
        state: &CarState,
        path: &RefPath,
        progress: &Projection,
        v_cmd: f64,
    ) -> SteerOutput;
    /// Forgets per-path state (LOS's waypoint index); call it when the path changes.
    fn reset(&mut self);
}

/// What a steering law decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteerOutput {
    /// Steering command, rad, already clamped to `max_steer`.
    pub steer: f64,
    /// The point aimed at (lookahead point or LOS target), for plots and debugging.
    pub lookahead_point: [f64; 2],
    /// Set when the law's stability margin is violated this step.
    pub margin: Option<MarginViolation>,
}

/// The pure-pursuit stability margin (eq. 12) `L_fw > v tau - l_fw` did not hold; the numbers
/// that broke it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginViolation {
    /// Lookahead `L_fw`, m.
    pub lookahead: f64,
    /// Speed `v`, m/s.
    pub v: f64,
    /// Steering time constant `tau`, s.
    pub tau: f64,
    /// Anchor distance `l_fw`, m.
    pub anchor: f64,
}

/// Either steering law, dispatched by `match` (no trait object on the hot path).
#[derive(Debug, Clone, PartialEq)]
pub enum AnyGuidance {
    /// Pure pursuit with a forward anchor.
    PurePursuit(PurePursuit),
    /// Line of sight.
    Los(Los),
}

impl Guidance for AnyGuidance {
    fn steer(
        &mut self,
        state: &CarState,
        path: &RefPath,
        progress: &Projection,
        v_cmd: f64,
    ) -> SteerOutput {
        match self {
            Self::PurePursuit(g) => g.steer(state, path, progress, v_cmd),
            Self::Los(g) => g.steer(state, path, progress, v_cmd),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::PurePursuit(g) => g.reset(),
            Self::Los(g) => g.reset(),
        }
    }
}

impl From<PurePursuit> for AnyGuidance {
    fn from(g: PurePursuit) -> Self {
        Self::PurePursuit(g)
    }
}

impl From<Los> for AnyGuidance {
    fn from(g: Los) -> Self {
        Self::Los(g)
    }
}

/// The angle from the heading `theta` at `from` to `to`, counter-clockwise, in (-pi, pi].
fn bearing(from: [f64; 2], theta: f64, to: [f64; 2]) -> f64 {
    vehicle::wrap_angle((to[1] - from[1]).atan2(to[0] - from[0]) - theta)
}

/// `delta` clamped to `max_steer`, or full lock toward the target when it is behind the car
/// (`cos(angle) < 0`), where the geometric laws would barely steer (see the module doc).
fn finish_steer(delta: f64, angle: f64, max_steer: f64) -> f64 {
    finish_steer_toward(
        delta,
        if angle < 0.0 { -1.0 } else { 1.0 },
        angle.cos(),
        max_steer,
    )
}

/// [`finish_steer`] for a target whose bearing has sine `sin` and cosine `cos`: only their
/// signs matter (behind the car, and on which side).
fn finish_steer_toward(delta: f64, sin: f64, cos: f64, max_steer: f64) -> f64 {
    if cos < 0.0 {
        if sin < 0.0 {
            -max_steer
        } else {
            max_steer
        }
    } else if delta.is_nan() {
        0.0
    } else {
        delta.clamp(-max_steer, max_steer)
    }
}
