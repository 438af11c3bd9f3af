//! The car of SPEC section 1, shared by the world's plant and the agent's prediction model.
//!
//! State is the rear-axle centre `(x, y)`, heading `theta`, speed `v` and steering angle `delta`.
//! Kinematics are the bicycle of the paper's eq. 5; the steering actuator is a first-order lag
//! with a slew-rate limit; the longitudinal channel is `v' = (Kn(v) u - v) / tau_v` (eq. 15, 29)
//! with an optional dead time and the acceleration clamp.
//!
//! The free functions ([`derivative`], [`step`], and [`rk4_step`], the reference integrator) are
//! the model without memory; [`Plant`] adds the dead-time delay line and the trigonometry
//! carried between steps, and is what the world and the agent's prediction own.
//!
//! ```
//! use vehicle::{Actuation, CarState, Plant, VehicleParams};
//!
//! let params = VehicleParams::default();
//! let mut plant = Plant::new(params, CarState::default(), 0.01);
//! // A throttle that asks for 1 m/s^2 from rest, held for one second.
//! let u = vehicle::throttle_for_accel(&params, 0.0, 1.0);
//! for _ in 0..100 {
//!     plant.step(Actuation { steer: 0.0, throttle: u });
//! }
//! assert!(plant.state().v > 0.9 && plant.state().v < 1.0);
//! ```
#![warn(missing_docs)]

mod params;
mod plant;

pub use params::{VehicleParams, VehicleParamsError};
pub use plant::{
    derivative, rk4_step, step, throttle_for_accel, wrap_angle, Actuation, CarState, Plant,
    PlantMemory, PlantNewError, FULL_BRAKE_THROTTLE, MAX_DELAY_STEPS,
};
