//! How fleet's processes run on the operating system, apart from the bus contract.
//!
//! [`sched`]: the scheduling priorities that keep a real-time controller answering on a loaded
//! machine (the control loop first, the planner after everything else). [`registration`]: which
//! launcher process a run belongs to, and whether it still lives. [`logging`]: every process's
//! log set-up. [`command_line`]: a child's arguments written from its parsed-arguments struct.
#![warn(missing_docs)]

pub mod command_line;
pub mod logging;
pub mod registration;
pub mod sched;
