//! Exit codes, mapped in one place.

use std::process::ExitCode;

/// Every agent reached its goal and nothing collided.
pub const SUCCESS: u8 = 0;
/// Bad input (scenario, flags) or a process that failed to start or crashed (world, monitor).
pub const BAD_INPUT: u8 = 2;
/// A collision happened.
pub const COLLISION: u8 = 3;
/// No collision, but an agent did not reach its goal within `duration`.
pub const GOAL_NOT_REACHED: u8 = 4;
/// Interrupted by SIGINT or SIGTERM.
pub const INTERRUPTED: u8 = 130;

/// The exit code for a run's outcome.
pub fn for_outcome(collisions: u32, all_reached: bool) -> ExitCode {
    ExitCode::from(if collisions > 0 {
        COLLISION
    } else if !all_reached {
        GOAL_NOT_REACHED
    } else {
        SUCCESS
    })
}
