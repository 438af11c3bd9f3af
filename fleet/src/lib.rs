//! The launcher: what a user types.
//!
//! `fleet run SCENARIO` starts the world, the monitor and one agent process per robot (each a
//! separate OS process: the `fleet` executable itself, called as `fleet world`, `fleet monitor`,
//! `fleet agent`), shows progress, waits, prints the summary and exits with a status that says
//! how the run went ([`exit`]). `fleet check SCENARIO` only validates. `fleet plot DIR` redraws a
//! run's plots from its recording (`monitor::plot`); `fleet experiment tracking` runs the paper's
//! PI-versus-fuzzy comparison and writes its Table 4 and Figs 8 to 10 ([`experiment`]), `fleet
//! experiment paper` every experiment the paper shows, with an index beside the paper ([`paper`]). `fleet
//! generate` writes a random multi-agent scenario; `fleet sweep` runs one over many seeds
//! ([`sweep`]).
#![warn(missing_docs)]

pub mod bench;
pub mod bench_bridge;
pub mod bench_delay;
pub mod bench_planner;
pub mod bench_realtime;
pub mod cli;
pub mod exit;
pub mod experiment;
pub mod explain;
pub mod launcher;
pub mod paper;
pub mod summary;
pub mod sweep;
pub mod table;
