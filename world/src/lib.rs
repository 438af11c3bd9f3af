//! The world process: it owns the truth.
//!
//! It integrates every car (SPEC 1) from its latest command, moves the moving obstacles,
//! publishes each robot's state at the control rate and what each robot can sense at the planner
//! rate, and the ground truth for the monitor. In lockstep it advances only when every live agent
//! has commanded the tick; in real time it keeps wall-clock pace, and its watchdog brakes any car
//! whose commands stopped arriving.
//!
//! [`sim`] is the simulation without the bus (unit-tested); [`run`] joins it to the bus; [`timing`]
//! measures, in real time, how soon each command answered its state; [`cli`] is the command line.
#![warn(missing_docs)]

pub mod cli;
pub mod run;
pub mod sim;
pub mod timing;
