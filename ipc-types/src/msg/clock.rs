//! `fleet/<run-id>/clock`: the world's tick.
//!
//! Publisher: the world (one). Subscribers: every agent, the monitor. Rate: once per control tick,
//! published before that tick's states. In lockstep the world publishes tick k+1 only after every
//! live agent has commanded tick k (and the monitor acknowledged it). The last message of a run has
//! `phase = Finished` (the run ended: every car done or the duration reached) or `Interrupted`
//! (the world was stopped before that); every process then shuts down.
//!
//! With an external world (`fleet run --world external`) no world publishes here: the launcher
//! publishes one message, the run's end (`Finished` when the monitor wrote a complete report,
//! `Interrupted` otherwise; `sender` 0, `tick` = round(`sim_time` / `control_dt`)), before it
//! stops the agents, and removes the run's files only once the run's other nodes (a robot's
//! driver) have left or 5 s have passed. A driver reads this topic to know when to close its ports.

use super::{finite, Header, MessageError, Validate};
use iceoryx2::prelude::ZeroCopySend;

/// Where the run is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RunPhase {
    /// Ticks are being simulated.
    Running = 1,
    /// The run is over; no further tick follows.
    Finished = 2,
    /// The world was stopped before the run's end; no further tick follows.
    Interrupted = 3,
}

impl RunPhase {
    /// No further tick follows.
    pub fn is_end(self) -> bool {
        matches!(self, RunPhase::Finished | RunPhase::Interrupted)
    }
}

/// One tick of the world clock.
///
/// | offset | field | type | meaning |
/// |---|---|---|---|
/// | 0 | `header` | [`Header`] | `tick` and `sim_time` of this tick |
/// | 32 | `phase` | u32 | 1 running, 2 finished, 3 interrupted |
/// | 36 | `live_agents` | u32 | agents still commanding |
/// | 40 | `control_dt` | f64 | seconds between ticks |
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("fleet::ClockTick")]
#[repr(C)]
pub struct ClockTick {
    /// Tick and time.
    pub header: Header,
    /// [`RunPhase`] as a number.
    pub phase: u32,
    /// Agents still commanding.
    pub live_agents: u32,
    /// Seconds between ticks.
    pub control_dt: f64,
}

impl ClockTick {
    /// The phase, if the number is known.
    pub fn phase(&self) -> Option<RunPhase> {
        match self.phase {
            1 => Some(RunPhase::Running),
            2 => Some(RunPhase::Finished),
            3 => Some(RunPhase::Interrupted),
            _ => None,
        }
    }
}

impl Validate for ClockTick {
    fn validate(&self, known_ids: &[u32]) -> Result<(), MessageError> {
        self.header.validate("ClockTick", known_ids)?;
        finite("ClockTick", "control_dt", self.control_dt)?;
        if self.phase().is_none() {
            return Err(MessageError::Unknown {
                message: "ClockTick",
                field: "phase",
                value: self.phase as u64,
            });
        }
        Ok(())
    }
}

/// Whether control tick `tick` is also a planning tick: the first tick, and every tick at which
/// the planner clock (`plan_hz`) has completed another period since the previous tick. With the
/// defaults (25 Hz control, 10 Hz planning) that is ticks 0, 3, 5, 8, 10, ...: plans at the
/// control tick at or just after each 0.1 s. Perception is published on exactly these ticks, and
/// agents plan on them, so both sides must use this one rule.
pub fn is_plan_tick(tick: u64, control_hz: f64, plan_hz: f64) -> bool {
    if tick == 0 {
        return true;
    }
    let periods = |k: u64| ((k as f64) * plan_hz / control_hz + 1e-9).floor();
    periods(tick) > periods(tick - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_ticks_follow_the_planner_clock() {
        let ticks: Vec<u64> = (0..13).filter(|k| is_plan_tick(*k, 25.0, 10.0)).collect();
        assert_eq!(
            ticks,
            vec![0, 3, 5, 8, 10, 13]
                .into_iter()
                .filter(|k| *k < 13)
                .collect::<Vec<_>>()
        );
        assert!((0..10).all(|k| is_plan_tick(k, 10.0, 10.0)));
        assert_eq!((0..100).filter(|k| is_plan_tick(*k, 25.0, 5.0)).count(), 20);
    }

    #[test]
    fn a_run_ends_finished_or_interrupted_and_other_phases_are_rejected() {
        let tick = |phase: u32| ClockTick {
            phase,
            control_dt: 0.04,
            ..Default::default()
        };
        let ends: Vec<Option<bool>> = (1..=3)
            .map(|p| tick(p).phase().map(RunPhase::is_end))
            .collect();
        assert_eq!(ends, vec![Some(false), Some(true), Some(true)]);
        assert!((1..=3).all(|p| tick(p).validate(&[]).is_ok()));
        assert!(tick(4).validate(&[]).is_err());
        assert!(tick(0).validate(&[]).is_err());
    }
}
