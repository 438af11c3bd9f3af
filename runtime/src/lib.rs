//! How fleet's processes run on the operating system, apart from the bus contract.
//!
//! [`sched`]: the scheduling priorities that keep a real-time controller answering on a loaded
//! machine (the control loop first, the planner after everything else). [`registration`]: which
//! launcher process a run belongs to, and whether it still lives. [`logging`]: every process's
//! log set-up.
#![warn(missing_docs)]

pub mod logging;
pub mod registration;
pub mod sched;
