//! The bus contract of fleet: every message that crosses a process boundary, its service name,
//! its QoS, and the small helpers that open, publish and receive on iceoryx2.
//!
//! # The contract in one page
//! * Every run has a run id (`[A-Za-z0-9-]`, 1 to 32 characters). All shared-memory files of the
//!   run carry the iceoryx2 prefix `fleet_<run-id>_` ([`bus::config_for_run`]) and every service
//!   name starts with `fleet/<run-id>/` ([`names`]). Two runs with different ids never see each
//!   other.
//! * Every publish-subscribe service is paired with an event service of the same name; a
//!   publisher calls `notify()` after `send()`, so a subscriber can sleep in a `WaitSet`.
//! * Every message is `#[repr(C)]`, fixed-size, starts with a [`Header`], and carries an explicit
//!   iceoryx2 `type_name` (`fleet::<Name>`); the service type is matched by name, size and
//!   alignment, so a program in another language must reproduce the layout documented on each
//!   message exactly. All numbers are little-endian as the machine stores them; `f64` is IEEE 754.
//! * Limits (publishers, subscribers, nodes, buffers, history) come from [`qos::Qos`], sized from
//!   the number of agents; the first creator of a service fixes them.
//! * Receivers validate every message ([`Validate`]) before use: finite numbers, counts within
//!   capacity, known ids. They count the gaps in each sender's `Header::seq` as messages lost
//!   ([`gaps`], [`Inbox::lost`]).
//! * The run's clock is one of two [`ClockMode`]s, lockstep or real time; every process is told
//!   it (`--clock`) and the report names it.
//!
//! | service (after `fleet/<run-id>/`) | message | publisher | subscribers | rate |
//! |---|---|---|---|---|
//! | `clock` | [`ClockTick`] | world | agents, monitor | control rate |
//! | `robot/<id>/state` | [`RobotState`] | world or robot driver | agent, monitor, followers | control rate |
//! | `robot/<id>/perception` | [`Perception`] | world or robot driver | agent | planner rate |
//! | `robot/<id>/command` | [`Command`] | agent | world or robot driver | control rate |
//! | `agent/<id>/trajectory` | [`Trajectory`] | agent | other agents, monitor | planner rate |
//! | `agent/<id>/event` | [`AgentEvent`] | agent | monitor, world | when they happen |
//! | `agent/<id>/stats` | [`PlanStats`] | planning agent | monitor | planner rate |
//! | `world/truth` | [`Truth`] | world | monitor | control rate |
//! | `monitor/ack` | [`MonitorAck`] | monitor | world | control rate, lockstep only |
#![warn(missing_docs)]

pub mod bus;
pub mod clock_mode;
pub mod gaps;
pub mod msg;
pub mod names;
pub mod qos;
pub mod relay;
pub mod wire;

pub use bus::{BusError, Inbox, Outbox, WaitOutcome};
pub use clock_mode::ClockMode;
pub use msg::*;
pub use qos::Qos;
