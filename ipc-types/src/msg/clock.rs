//! `fleet/<run-id>/clock`: the world's tick.
//!
//! Publisher: the world (one). Subscribers: every agent, the monitor. Rate: once per control tick,
//! published before that tick's states. In lockstep the world publishes tick k+1 only after every
//! live agent has commanded tick k (and the monitor acknowledged it). The last message of a run has
//! `phase = Finished`; every process then shuts down.

use super::{finite, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Where the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RunPhase {
    /// Ticks are being simulated.
    Running = 1,
    /// The run is over; no further tick follows.
    Finished = 2,
}

/// One tick of the world clock.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | `tick` and `sim_time` of this tick |
/// | 32 | `phase` | u32 | 1 running, 2 finished |
/// | 36 | `live_agents` | u32 | agents still commanding |
/// | 40 | `control_dt` | f64 | seconds between ticks |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::ClockTick")]
#[repr(C)]
pub struct ClockTick {
    /// Tick and time.
    pub header: Header,
    /// [`RunPhase`] as a number.
    pub phase: u32,
    /// Agents still commanding.
    pub live_agents: u32,
    /// Seconds between ticks.
    pub control_dt: f64,
}

impl ClockTick {
    /// The phase, if the number is known.
    pub fn phase(&self) -> Option<RunPhase> {
        match self.phase {
            1 => Some(RunPhase::Running),
            2 => Some(RunPhase::Finished),
            _ => None,
        }
    }
}

impl Validate for ClockTick {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        self.header.validate("ClockTick", known_ids)?;
        finite("ClockTick", "control_dt", self.control_dt)?;
        if self.phase().is_none() {
            return Err(MessageError::Unknown { message: "ClockTick", field: "phase", value: self.phase as u64 });
        }
        Ok(())
    }
}
