//! Every message on the bus, one module per service, each module's doc the contract of its topic.
//!
//! All messages start with a [`Header`] and are `#[repr(C)]` with explicit padding fields, so the
//! layout (documented with byte offsets on each type and checked by the tests below) is the same
//! for any language that reproduces it.

mod ack;
mod clock;
mod command;
mod event;
mod perception;
mod state;
mod stats;
mod trajectory;
mod truth;

pub use ack::MonitorAck;
pub use clock::{is_plan_tick, ClockTick, RunPhase};
pub use command::{Command, WATCHDOG_TIMEOUT};
pub use event::{AgentEvent, EventKind, StopReason, EVENT_TEXT_LEN};
pub use perception::{ObstacleKind, ObstacleMsg, Perception, MAX_OBSTACLES, MAX_POLYGON_VERTICES};
pub use state::{RobotState, StateFlags};
pub use stats::{PlanStats, PlanStatus};
pub use trajectory::{Trajectory, TrajectoryPoint, TRAJECTORY_CAPACITY};
pub use truth::{Truth, TruthCar};

use iceoryx2::prelude::ZeroCopySend;

/// Highest robot id a run may use; ids are 1..=MAX_AGENTS.
pub const MAX_AGENTS: usize = 64;

/// The first 32 bytes of every message.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `sender` | u32 | robot id of the sender; 0 for world, monitor, launcher |
/// | 4 | `_pad` | u32 | zero |
/// | 8 | `seq` | u64 | per-publisher sequence number, from 0 |
/// | 16 | `sim_time` | f64 | simulated time of the content, s |
/// | 24 | `tick` | u64 | control tick the content belongs to |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
pub struct Header {
    /// Robot id of the sender; 0 for world, monitor and launcher.
    pub sender: u32,
    /// Zero.
    pub _pad: u32,
    /// Per-publisher sequence number, from 0.
    pub seq: u64,
    /// Simulated time of the content, seconds.
    pub sim_time: f64,
    /// Control tick the content belongs to.
    pub tick: u64,
}

/// Why a received message was rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MessageError {
    /// A number that must be finite is NaN or infinite.
    #[error("{message}: field {field} is not finite ({value})")]
    NotFinite {
        /// The message type.
        message: &'static str,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A count exceeds the message's fixed capacity.
    #[error("{message}: {field} = {value} exceeds the capacity {capacity}")]
    OverCapacity {
        /// The message type.
        message: &'static str,
        /// The count field.
        field: &'static str,
        /// Its value.
        value: u64,
        /// The capacity.
        capacity: u64,
    },
    /// An id or enumeration value that is not known.
    #[error("{message}: {field} = {value} is not known")]
    Unknown {
        /// The message type.
        message: &'static str,
        /// The field.
        field: &'static str,
        /// Its value.
        value: u64,
    },
    /// A message on one agent's topic in another agent's name.
    #[error("{message}: agent = {value} is not the topic's agent {topic}")]
    ForeignAgent {
        /// The message type.
        message: &'static str,
        /// The agent it names.
        value: u32,
        /// The agent whose topic it came on.
        topic: u32,
    },
    /// A value outside its allowed range.
    #[error("{message}: {field} = {value} is out of range")]
    OutOfRange {
        /// The message type.
        message: &'static str,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// A message that can be checked after it was received. `known_ids` are the robot ids of the run.
pub trait Validate {
    /// Checks finite numbers, counts within capacity and ids among `known_ids`.
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError>;
}

/// Every message type: fixed size, plain data, with a header and a check.
pub trait Message: ZeroCopySend + Copy + core::fmt::Debug + Validate + 'static {
    /// The header.
    fn header(&self) -> &Header;
    /// The header, to fill in before sending.
    fn header_mut(&mut self) -> &mut Header;
}

/// A message published on its agent's own topic (`agent/<id>/...`) that names that agent: a
/// reader takes it only from the topic of the agent it names ([`crate::bus::Inbox::next_valid_of`]).
pub trait AgentTopic: Message {
    /// The message type, as errors name it.
    const NAME: &'static str;
    /// The agent it names.
    fn agent(&self) -> u32;
}

macro_rules! impl_agent_topic {
    ($($t:ty),*) => {$(
        impl AgentTopic for $t {
            const NAME: &'static str = stringify!($t);
            fn agent(&self) -> u32 { self.agent }
        }
    )*};
}
impl_agent_topic!(AgentEvent, Trajectory, PlanStats);

macro_rules! impl_message {
    ($($t:ty),*) => {$(
        impl Message for $t {
            fn header(&self) -> &Header { &self.header }
            fn header_mut(&mut self) -> &mut Header { &mut self.header }
        }
    )*};
}
impl_message!(
    ClockTick, RobotState, Perception, Command, Trajectory, AgentEvent, Truth, MonitorAck,
    PlanStats
);

pub(crate) fn finite(
    message: &'static str,
    field: &'static str,
    value: f64,
) -> Result<(), MessageError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(MessageError::NotFinite {
            message,
            field,
            value,
        })
    }
}

pub(crate) fn known(
    message: &'static str,
    field: &'static str,
    id: u32,
    known_ids: &[u32],
) -> Result<(), MessageError> {
    if known_ids.contains(&id) {
        Ok(())
    } else {
        Err(MessageError::Unknown {
            message,
            field,
            value: id as u64,
        })
    }
}

pub(crate) fn within(
    message: &'static str,
    field: &'static str,
    value: usize,
    capacity: usize,
) -> Result<(), MessageError> {
    if value <= capacity {
        Ok(())
    } else {
        Err(MessageError::OverCapacity {
            message,
            field,
            value: value as u64,
            capacity: capacity as u64,
        })
    }
}

impl Header {
    pub(crate) fn validate(
        &self,
        message: &'static str,
        known_ids: &[u32],
    ) -> Result<(), MessageError> {
        finite(message, "header.sim_time", self.sim_time)?;
        if self.sender != 0 {
            known(message, "header.sender", self.sender, known_ids)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod layout_tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn header_layout_is_as_documented() {
        assert_eq!(size_of::<Header>(), 32);
        assert_eq!(offset_of!(Header, seq), 8);
        assert_eq!(offset_of!(Header, sim_time), 16);
        assert_eq!(offset_of!(Header, tick), 24);
    }

    #[test]
    fn message_sizes_are_as_documented() {
        assert_eq!(size_of::<ClockTick>(), 48);
        assert_eq!(size_of::<RobotState>(), 80);
        assert_eq!(size_of::<Command>(), 64);
        assert_eq!(size_of::<TrajectoryPoint>(), 40);
        assert_eq!(size_of::<Trajectory>(), 72 + 40 * TRAJECTORY_CAPACITY);
        assert_eq!(size_of::<ObstacleMsg>(), 80 + 16 * MAX_POLYGON_VERTICES);
        assert_eq!(
            size_of::<Perception>(),
            48 + size_of::<ObstacleMsg>() * MAX_OBSTACLES
        );
        assert_eq!(size_of::<AgentEvent>(), 104 + EVENT_TEXT_LEN);
        assert_eq!(size_of::<TruthCar>(), 48);
        assert_eq!(
            size_of::<Truth>(),
            40 + 48 * MAX_AGENTS + 16 * MAX_OBSTACLES
        );
        assert_eq!(size_of::<MonitorAck>(), 32);
        assert_eq!(size_of::<PlanStats>(), 104);
        assert_eq!(offset_of!(PlanStats, skipped), 88);
        assert_eq!(offset_of!(PlanStats, budget), 96);
        assert_eq!(offset_of!(PlanStats, steps_simulated), 56);
        assert_eq!(offset_of!(PlanStats, cycle_time), 72);
        for a in [
            align_of::<Trajectory>(),
            align_of::<Perception>(),
            align_of::<Truth>(),
        ] {
            assert_eq!(a, 8);
        }
    }

    #[test]
    fn type_names_are_the_documented_ones() {
        use iceoryx2::prelude::ZeroCopySend;
        unsafe {
            assert_eq!(RobotState::type_name(), "fleet::RobotState");
            assert_eq!(Trajectory::type_name(), "fleet::Trajectory");
            assert_eq!(Perception::type_name(), "fleet::Perception");
            assert_eq!(Command::type_name(), "fleet::Command");
            assert_eq!(AgentEvent::type_name(), "fleet::AgentEvent");
            assert_eq!(ClockTick::type_name(), "fleet::ClockTick");
            assert_eq!(Truth::type_name(), "fleet::Truth");
            assert_eq!(MonitorAck::type_name(), "fleet::MonitorAck");
        }
    }
}
