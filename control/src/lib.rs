//! Control of one car (SPEC 2-4): the reference path, two steering laws, two speed
//! controllers, the speed profile of a branch, and the closed loop that joins them.
//!
//! Layout: [`path`] (polyline and projection), [`guidance`] (trait, pure pursuit, LOS),
//! [`speed`] (trait, PI, fuzzy), [`profile`] (ramp -> coast -> brake reference speed),
//! [`closed_loop`] (one control tick; simulation against a [`vehicle::Plant`]), [`metrics`]
//! (step-response numbers). The inner loop uses enums ([`AnyGuidance`], [`AnySpeedController`])
//! rather than trait objects and allocates nothing per step.
//!
//! ```
//! use control::{ClosedLoop, Pi, PurePursuit, RefPath, SpeedProfile};
//! use vehicle::{CarState, Plant, VehicleParams};
//!
//! let params = VehicleParams::default();
//! let path = RefPath::new(vec![[0.0, 0.0], [20.0, 0.0]]).expect("two distinct points");
//! let profile = SpeedProfile::plan(path.length(), 0.0, 3.0, 1.5, 3.0, 0.5);
//! let mut cl = ClosedLoop::new(
//!     PurePursuit::with_default_anchor(&params),
//!     Pi::with_default_gains(&params),
//!     path,
//!     profile,
//!     0.04,
//! )
//! .expect("positive control period");
//! let mut car = Plant::new(params, CarState::default(), 0.01);
//! let mut states = Vec::new();
//! control::simulate(&mut cl, &mut car, 750, &mut states); // 30 s
//! assert_eq!(car.state().v, 0.0); // every branch ends at rest
//! ```
#![warn(missing_docs)]

pub mod closed_loop;
mod error;
pub mod guidance;
pub mod metrics;
pub mod path;
pub mod profile;
pub mod speed;

pub use closed_loop::{simulate, simulate_with, ClosedLoop, ControlStep};
pub use error::ConfigError;
pub use guidance::{
    circle_segment_intersection, lookahead_distance, AnyGuidance, Guidance, Los, LosConfig,
    MarginViolation, PurePursuit, SteerOutput,
};
pub use path::{PathError, Projection, RefPath};
pub use profile::{braking_distance, SpeedProfile};
pub use speed::{
    pi_closed_loop_poles, AnySpeedController, Fuzzy, FuzzyConfig, FuzzyMemory, FuzzyRules, Pi,
    PiGains, PiMemory, SpeedController, SpeedMemory, GOVERNOR_GAIN,
};
