//! An injected one-way delay for what arrives from other hosts (`--inject-delay MS[,JITTER]`),
//! to measure how the coordination rules hold up when trajectories arrive late.
//!
//! Each delayed sample is held for the base delay plus a uniform extra in `[0, JITTER]`, and
//! never released before one that arrived earlier: a slow link, not a reordering one (Zenoh's
//! links are ordered, and the coordination rules' age checks should be measured against late
//! messages, not against shuffled ones). The jitter is drawn from a fixed seed, so two runs
//! with the same flags see the same delays.

use crate::topics::TopicKind;
use rand::rngs::ChaCha12Rng;
use rand::{RngExt, SeedableRng};
use std::collections::VecDeque;
use std::str::FromStr;
use std::time::{Duration, Instant};

/// The longest delay accepted: far beyond any link a fleet could be coordinated over, and
/// beyond the agents' dead timeouts.
const MAX_MS: f64 = 10_000.0;

/// How much to delay, and what.
#[derive(Debug, Clone, PartialEq)]
pub struct InjectedDelay {
    /// The one-way delay every delayed sample gets.
    pub base: Duration,
    /// The most a sample's delay may exceed `base` by.
    pub jitter: Duration,
    /// The topics it applies to; `None`: every topic.
    pub topics: Option<Vec<TopicKind>>,
}

/// Why `--inject-delay` or `--delay-topics` was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DelayError {
    /// Not `MS` or `MS,JITTER` with finite milliseconds in range.
    #[error(
        "--inject-delay {0:?}: give MS or MS,JITTER in milliseconds, each from 0 to {MAX_MS}, \
         e.g. 100 or 100,20"
    )]
    Spec(String),
    /// A topic name the contract does not have.
    #[error("--delay-topics: no topic {0:?}; the topics are {1}")]
    Topic(String, String),
}

/// `MS[,JITTER]`, the delay of `--inject-delay` (every topic; see [`InjectedDelay::only`]).
impl FromStr for InjectedDelay {
    type Err = DelayError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let ms = |part: &str| -> Result<Duration, DelayError> {
            let v: f64 = part
                .trim()
                .parse()
                .map_err(|_| DelayError::Spec(s.to_string()))?;
            if !(0.0..=MAX_MS).contains(&v) {
                return Err(DelayError::Spec(s.to_string()));
            }
            Ok(Duration::from_secs_f64(v / 1000.0))
        };
        let (base, jitter) = match s.split_once(',') {
            Some((b, j)) => (ms(b)?, ms(j)?),
            None => (ms(s)?, Duration::ZERO),
        };
        Ok(Self {
            base,
            jitter,
            topics: None,
        })
    }
}

impl InjectedDelay {
    /// The same delay for the named topics only (`trajectory,event`: what robots tell each
    /// other, while each robot's state and commands stay on its own computer).
    pub fn only(mut self, names: &[String]) -> Result<Self, DelayError> {
        if names.is_empty() {
            return Ok(self);
        }
        let mut kinds = Vec::with_capacity(names.len());
        for name in names {
            let kind = TopicKind::ALL
                .iter()
                .copied()
                .find(|k| k.name() == name.trim())
                .ok_or_else(|| {
                    let all: Vec<&str> = TopicKind::ALL.iter().map(|k| k.name()).collect();
                    DelayError::Topic(name.clone(), all.join(", "))
                })?;
            kinds.push(kind);
        }
        self.topics = Some(kinds);
        Ok(self)
    }

    /// Whether samples of `kind` are delayed.
    pub fn applies_to(&self, kind: TopicKind) -> bool {
        self.topics.as_ref().is_none_or(|k| k.contains(&kind))
    }
}

/// Samples held back until their release time, in arrival order.
#[derive(Debug)]
pub struct DelayLine<T> {
    delay: InjectedDelay,
    rng: ChaCha12Rng,
    queue: VecDeque<(Instant, T)>,
}

impl<T> DelayLine<T> {
    /// An empty line with its jitter from a fixed seed.
    pub fn new(delay: InjectedDelay) -> Self {
        Self {
            delay,
            rng: ChaCha12Rng::seed_from_u64(0x0fee_d1a7),
            queue: VecDeque::new(),
        }
    }

    /// What it delays.
    pub fn delay(&self) -> &InjectedDelay {
        &self.delay
    }

    /// Holds `item`, which arrived at `now`.
    pub fn push(&mut self, now: Instant, item: T) {
        let extra = if self.delay.jitter.is_zero() {
            Duration::ZERO
        } else {
            self.delay.jitter.mul_f64(self.rng.random_range(0.0..=1.0))
        };
        let mut release = now + self.delay.base + extra;
        if let Some((last, _)) = self.queue.back() {
            release = release.max(*last);
        }
        self.queue.push_back((release, item));
    }

    /// The oldest item due by `now`.
    pub fn pop_due(&mut self, now: Instant) -> Option<T> {
        match self.queue.front() {
            Some((release, _)) if *release <= now => self.queue.pop_front().map(|(_, t)| t),
            _ => None,
        }
    }

    /// When the next item is due.
    pub fn next_due(&self) -> Option<Instant> {
        self.queue.front().map(|(t, _)| *t)
    }

    /// How many it holds.
    pub fn len(&self) -> usize {
        self.queue.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.queue.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_parse_with_and_without_jitter_and_bad_ones_say_why() {
        let d: InjectedDelay = "100".parse().unwrap();
        assert_eq!(
            (d.base, d.jitter),
            (Duration::from_millis(100), Duration::ZERO)
        );
        let d: InjectedDelay = "50,20".parse().unwrap();
        assert_eq!(
            (d.base, d.jitter),
            (Duration::from_millis(50), Duration::from_millis(20))
        );
        for bad in ["", "-5", "fast", "100,", "1e9", "NaN", "10,20,30"] {
            let e = bad.parse::<InjectedDelay>().unwrap_err();
            assert!(e.to_string().contains("MS,JITTER"), "{bad:?}: {e}");
        }
    }

    #[test]
    fn topics_are_named_as_in_the_contract() {
        let d = InjectedDelay::from_str("100")
            .unwrap()
            .only(&["trajectory".into(), "event".into()])
            .unwrap();
        assert!(d.applies_to(TopicKind::Trajectory) && d.applies_to(TopicKind::Event));
        assert!(!d.applies_to(TopicKind::State) && !d.applies_to(TopicKind::Command));
        let e = InjectedDelay::from_str("100")
            .unwrap()
            .only(&["trajectories".into()])
            .unwrap_err();
        assert!(e.to_string().contains("trajectory, event"), "{e}");
        assert!(InjectedDelay::from_str("1")
            .unwrap()
            .applies_to(TopicKind::Clock));
    }

    #[test]
    fn a_sample_is_held_for_the_delay_and_released_in_arrival_order() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut line = DelayLine::new("100,50".parse().unwrap());
        for i in 0..200u32 {
            line.push(t0 + ms(u64::from(i)), i);
        }
        assert_eq!(
            line.pop_due(t0 + ms(99)),
            None,
            "nothing before the base delay"
        );
        let mut out = Vec::new();
        let mut now = t0;
        while !line.is_empty() {
            let due = line.next_due().unwrap();
            assert!(due >= now);
            now = due;
            while let Some(i) = line.pop_due(now) {
                // Held at least the base delay, at most base plus jitter after the one before
                // it was released (order kept).
                assert!(now >= t0 + ms(u64::from(i)) + ms(100), "{i} released early");
                out.push(i);
            }
        }
        assert_eq!(out, (0..200).collect::<Vec<_>>(), "arrival order kept");
        assert!(
            now <= t0 + ms(199 + 150),
            "no sample held past base + jitter of the last"
        );
    }

    #[test]
    fn the_jitter_repeats_from_run_to_run() {
        let t0 = Instant::now();
        let releases = || {
            let mut line = DelayLine::new("0,30".parse().unwrap());
            (0..20)
                .map(|i| {
                    line.push(t0 + Duration::from_secs(i), ());
                    line.queue.back().unwrap().0
                })
                .collect::<Vec<_>>()
        };
        let a = releases();
        assert_eq!(a, releases());
        assert!(a
            .iter()
            .enumerate()
            .any(|(i, t)| *t > t0 + Duration::from_secs(i as u64)));
    }
}
