//! How fleet's processes run on the operating system, apart from the bus contract.
//!
//! [`sched`]: the scheduling priorities that keep a real-time controller answering on a loaded
//! machine (the control loop first, the planner after everything else).
#![warn(missing_docs)]

pub mod sched;
