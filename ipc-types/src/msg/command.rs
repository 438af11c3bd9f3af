//! `fleet/<run-id>/robot/<id>/command`: what an agent tells its car.
//!
//! Publisher: the robot's agent (one). Subscriber: the world or the robot's driver. Rate: once per
//! control tick, answering that tick's state (`header.tick` = the state's tick). A command older
//! than [`WATCHDOG_TIMEOUT`] (0.2 s) makes the world brake the car to rest. Before its first
//! command an agent sends one with [`Command::HELLO`] set, so the lockstep world knows it is
//! listening. A robot's driver must not wait for it: sent once, it reaches only the subscribers
//! that exist then (a later subscriber gets the publisher's history at its next send, the first
//! real command, which answers a state). The world applies a command from the tick it answers
//! (lockstep exactly; real time: the newest one that arrived by the end of that control period,
//! for the whole period), and only one whose `tick` is at most the current tick.

use super::{finite, known, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Seconds without a fresh command after which the world (or a robot's driver) brakes the car to
/// rest. Part of the contract: other agents rely on it to bound where a silent agent's car stops.
pub const WATCHDOG_TIMEOUT: f64 = 0.2;

/// One actuation command.
///
/// | offset | field | type | unit |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | `tick`: the state this answers |
/// | 32 | `robot` | u32 | robot id |
/// | 36 | `flags` | u32 | [`Command::HELLO`], [`Command::DONE`] |
/// | 40 | `steer` | f64 | rad, steering-angle command delta_cmd |
/// | 48 | `throttle` | f64 | gas/brake command u of V(s)/U(s) = Kn(v)/(tau_v s + 1) |
/// | 56 | `v_ref` | f64 | m/s, the reference speed the controller tracks (for plots) |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::Command")]
#[repr(C)]
pub struct Command {
    /// Header.
    pub header: Header,
    /// Robot id.
    pub robot: u32,
    /// Flag bits.
    pub flags: u32,
    /// Steering-angle command, rad.
    pub steer: f64,
    /// Gas/brake command u.
    pub throttle: f64,
    /// Reference speed tracked, m/s.
    pub v_ref: f64,
}

impl Command {
    /// The agent is up and subscribed; carries no actuation.
    pub const HELLO: u32 = 1;
    /// The agent has finished (goal reached); it will send no further command.
    pub const DONE: u32 = 2;
}

impl Validate for Command {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        const M: &str = "Command";
        self.header.validate(M, known_ids)?;
        known(M, "robot", self.robot, known_ids)?;
        for (field, value) in [
            ("steer", self.steer),
            ("throttle", self.throttle),
            ("v_ref", self.v_ref),
        ] {
            finite(M, field, value)?;
        }
        Ok(())
    }
}
