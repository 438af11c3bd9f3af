//! `fleet/<run-id>/monitor/ack`: the monitor has checked a tick.
//!
//! Publisher: the run's own monitor (one; observers attached with `monitor --run-id` do not
//! publish it). Subscriber: the world, which in lockstep waits for the ack of tick k before it
//! publishes tick k+1, so the monitor sees every tick. Layout: the [`Header`] alone (32 bytes),
//! `tick` the tick checked.

use super::{Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// The monitor has processed `header.tick`.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::MonitorAck")]
#[repr(C)]
pub struct MonitorAck {
    /// Header; `tick` is the tick checked.
    pub header: Header,
}

impl Validate for MonitorAck {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        self.header.validate("MonitorAck", known_ids)
    }
}
