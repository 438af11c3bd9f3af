//! `fleet/<run-id>/robot/<id>/state`: a robot's measured state.
//!
//! Publisher: the world, or a real robot's driver in its place (one). Subscribers: the robot's
//! agent, the monitor, formation followers. Rate: control rate (25 Hz by default). Frame: world,
//! x east, y north, theta from +x counter-clockwise in (-pi, pi]; the position is the rear-axle
//! centre. In lockstep the state of tick k is the state the agent commands for tick k. A driver in
//! the world's place puts `sender` 0 in the header, as the world does. A car that left on arrival
//! needs at least one state without [`StateFlags::ACTIVE`]: until one comes, the monitor keeps the
//! car's last state as a car in its collision checks.

use super::{finite, known, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Bits of [`RobotState::flags`].
pub struct StateFlags;

impl StateFlags {
    /// The car takes part in the run (cleared once it has left on arrival).
    pub const ACTIVE: u32 = 1;
    /// The world's watchdog is braking the car: its commands stopped arriving.
    pub const WATCHDOG: u32 = 2;
    /// The car's agent was declared dead (lockstep timeout); the car is braked to rest.
    pub const DEAD: u32 = 4;
}

/// A robot's state.
///
/// | offset | field | type | unit |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | |
/// | 32 | `id` | u32 | robot id |
/// | 36 | `flags` | u32 | [`StateFlags`] |
/// | 40 | `x` | f64 | m |
/// | 48 | `y` | f64 | m |
/// | 56 | `theta` | f64 | rad |
/// | 64 | `v` | f64 | m/s, >= 0 |
/// | 72 | `delta` | f64 | rad, steering angle |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::RobotState")]
#[repr(C)]
pub struct RobotState {
    /// Header; `sender` is 0 when the world publishes.
    pub header: Header,
    /// Robot id.
    pub id: u32,
    /// [`StateFlags`] bits.
    pub flags: u32,
    /// Rear-axle x, m.
    pub x: f64,
    /// Rear-axle y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
    /// Speed, m/s.
    pub v: f64,
    /// Steering angle, rad.
    pub delta: f64,
}

impl Validate for RobotState {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "RobotState";
        self.header.validate(M, known_ids)?;
        known(M, "id", self.id, known_ids)?;
        for (field, value) in [
            ("x", self.x),
            ("y", self.y),
            ("theta", self.theta),
            ("v", self.v),
            ("delta", self.delta),
        ] {
            finite(M, field, value)?;
        }
        if self.v < -1e-9 {
            return Err(MessageError::OutOfRange {
                message: M,
                field: "v",
                value: self.v,
            });
        }
        Ok(())
    }
}
