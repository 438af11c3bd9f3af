//! The monitor process: the run's independent observer.
//!
//! It reads the truth (or, with no simulated world, the robots' own state topics), every agent's
//! trajectory and events; checks every footprint against every other footprint, every obstacle
//! (moving ones where they are at that tick) and the walls at every control tick; tracks the
//! minimum separation; records emergency stops and warnings; streams collisions as JSON lines on
//! stdout; and writes `report.json`, `recording.bin` and the run's plots.
//!
//! Every figure compares cars at one and the same time. The truth has that already; robot
//! states do not (each driver stamps and publishes its own, one robot after another), so with
//! `--source states` each robot's pose is interpolated to the common instant from its own
//! `sim_time` stamps before anything is measured ([`align`]); pairing newest states instead
//! would report up to speed x control period of error that is not there.
//!
//! [`check`] is the geometry of one tick, [`align`] the states brought to common ticks,
//! [`report`] the accumulated record, [`recording`] the file of everything seen, [`plot`] the
//! SVG plots drawn from it with the figure toolkit of [`figure`], [`stuck`] the spells a car stood frozen, [`run`] the bus loop,
//! [`cli`] the command line.
#![warn(missing_docs)]

pub mod align;
pub mod check;
pub mod cli;
pub mod figure;
pub mod formation;
pub mod plot;
pub mod png;
pub mod recording;
pub mod report;
pub mod run;
pub mod stuck;
