//! Real time: how soon each robot's command answered its state, measured where both meet.
//!
//! The world knows when it published each robot's state of tick k and when a command stamped
//! with tick k came back, so it measures the whole state-to-command path: bus both ways, the
//! agent's wake-up and its controller. A command is *on time* when it arrives before the world
//! publishes tick k+1's state (the world then steps the car with it for the whole period),
//! *late* when it arrives after; a state no command ever answers counts as *unanswered* (a
//! real-time agent answers only the newest of several queued states).

use serde::Serialize;
use std::collections::VecDeque;
use std::time::Instant;

/// How many ticks back a late command can still be matched to its state's publication.
const REMEMBERED_TICKS: usize = 256;

/// One robot's figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotTiming {
    /// Robot id.
    pub id: u32,
    /// States published while its car was driven.
    pub states: u64,
    /// Commands that arrived before the next state.
    pub on_time: u64,
    /// Commands that arrived after the next state.
    pub late: u64,
    /// States no command answered.
    pub unanswered: u64,
    /// State-to-command latency, ms: median, 99th percentile, largest (on-time and late ones).
    pub latency_ms: Percentiles,
}

/// Latency percentiles, ms (0 with no command).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

impl Percentiles {
    fn of(samples: &mut [f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| samples[((samples.len() - 1) as f64 * q).round() as usize];
        Self {
            p50: at(0.5),
            p99: at(0.99),
            max: samples[samples.len() - 1],
        }
    }
}

/// The whole run's figures, as `realtime.json` holds them.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimingReport {
    /// States published, all robots.
    pub states: u64,
    /// Commands on time, all robots.
    pub on_time: u64,
    /// Commands late, all robots.
    pub late: u64,
    /// States no command answered, all robots.
    pub unanswered: u64,
    /// Latency over all robots' commands, ms.
    pub latency_ms: Percentiles,
    /// Per robot.
    pub robots: Vec<RobotTiming>,
}

#[derive(Debug)]
struct Robot {
    id: u32,
    states: u64,
    on_time: u64,
    late: u64,
    /// The newest tick a command answered (commands of one robot arrive in order).
    answered: Option<u64>,
    latencies_ms: Vec<f64>,
}

/// Accumulates the figures (module doc).
#[derive(Debug)]
pub struct CommandTiming {
    robots: Vec<Robot>,
    /// The newest ticks' publication instants, oldest first.
    published: VecDeque<(u64, Instant)>,
}

impl CommandTiming {
    /// Figures for robots `ids`.
    pub fn new(ids: &[u32]) -> Self {
        Self {
            robots: ids
                .iter()
                .map(|&id| Robot {
                    id,
                    states: 0,
                    on_time: 0,
                    late: 0,
                    answered: None,
                    latencies_ms: Vec::new(),
                })
                .collect(),
            published: VecDeque::with_capacity(REMEMBERED_TICKS),
        }
    }

    /// The states of `tick` went out at `at`, to the robots at indices `driven`.
    pub fn published(&mut self, tick: u64, at: Instant, driven: impl Iterator<Item = usize>) {
        if self.published.len() == REMEMBERED_TICKS {
            self.published.pop_front();
        }
        self.published.push_back((tick, at));
        for i in driven {
            if let Some(r) = self.robots.get_mut(i) {
                r.states += 1;
            }
        }
    }

    /// A command of robot index `i` stamped with `tick` arrived at `at`.
    pub fn command(&mut self, i: usize, tick: u64, at: Instant) {
        let Some(r) = self.robots.get_mut(i) else {
            return;
        };
        if r.answered.is_some_and(|a| a >= tick) {
            return;
        }
        let Some(&(_, sent)) = self.published.iter().find(|(t, _)| *t == tick) else {
            return;
        };
        r.answered = Some(tick);
        let newest = self.published.back().map(|(t, _)| *t);
        if newest == Some(tick) {
            r.on_time += 1;
        } else {
            r.late += 1;
        }
        r.latencies_ms
            .push(at.saturating_duration_since(sent).as_secs_f64() * 1e3);
    }

    /// The figures so far.
    pub fn report(&self) -> TimingReport {
        let mut all = Vec::new();
        let robots: Vec<RobotTiming> = self
            .robots
            .iter()
            .map(|r| {
                all.extend_from_slice(&r.latencies_ms);
                let mut own = r.latencies_ms.clone();
                RobotTiming {
                    id: r.id,
                    states: r.states,
                    on_time: r.on_time,
                    late: r.late,
                    unanswered: r.states.saturating_sub(r.on_time + r.late),
                    latency_ms: Percentiles::of(&mut own),
                }
            })
            .collect();
        TimingReport {
            states: robots.iter().map(|r| r.states).sum(),
            on_time: robots.iter().map(|r| r.on_time).sum(),
            late: robots.iter().map(|r| r.late).sum(),
            unanswered: robots.iter().map(|r| r.unanswered).sum(),
            latency_ms: Percentiles::of(&mut all),
            robots,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn commands_are_on_time_late_or_missing_by_when_they_come() {
        let t0 = Instant::now();
        let ms = |n: u64| t0 + Duration::from_millis(n);
        let mut timing = CommandTiming::new(&[1, 2]);
        timing.published(0, ms(0), [0, 1].into_iter());
        timing.command(0, 0, ms(2)); // robot 1 on time
        timing.command(0, 0, ms(3)); // a repeat of tick 0 counts once
        timing.published(1, ms(40), [0, 1].into_iter());
        timing.command(1, 0, ms(45)); // robot 2 answers tick 0 after tick 1 went out: late
        timing.command(0, 1, ms(41));
        timing.published(2, ms(80), [0].into_iter()); // robot 2 no longer driven
        timing.command(0, 7, ms(81)); // a tick never published is no answer
        let r = timing.report();
        assert_eq!((r.states, r.on_time, r.late, r.unanswered), (5, 2, 1, 2));
        assert_eq!(r.robots[0].unanswered, 1);
        assert_eq!(r.robots[1].unanswered, 1);
        assert_eq!(r.robots[1].latency_ms.max, 45.0);
        assert_eq!(r.robots[0].latency_ms.p50, 2.0);
        assert_eq!(r.latency_ms.max, 45.0);
    }
}
