//! One robot: an agent process.
//!
//! Its inputs are its own state, its perception and the other agents' trajectories; its outputs
//! are commands (every control tick), its committed trajectory (every planning tick) and events.
//! It never reads the world's truth, so a real robot's driver publishing the same topics
//! replaces the world without the agent noticing.
//!
//! [`tracking`] follows a route with the car's closed loop (guidance + speed control + speed
//! profile, SPEC 2-4); [`node`] is the agent's lifecycle in copper's shape (start, process one
//! tick, stop) with no bus in it; [`run`] joins it to the bus; [`cli`] is the command line.
#![warn(missing_docs)]

pub mod budget;
pub mod cli;
pub mod coordination;
pub mod cycle;
pub(crate) mod delay_check;
pub mod executor;
pub mod formation;
pub mod node;
pub mod perception;
pub mod planner;
pub mod planner_thread;
pub mod run;
pub mod tracking;
