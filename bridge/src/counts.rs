//! What the bridge forwarded, per direction and kind of message: what its log says every few
//! seconds and on exit.

use crate::topics::TopicKind;
use std::collections::BTreeMap;
use std::time::Instant;

/// Out: from this host to Zenoh; in: from Zenoh to this host.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// This host's samples, put to Zenoh.
    Out,
    /// Other hosts' samples, published here.
    In,
}

/// One direction's figures for one kind of message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct Figures {
    /// Messages forwarded.
    pub messages: u64,
    /// Their bytes.
    pub bytes: u64,
    /// Refused by validation.
    pub invalid: u64,
    /// Failed to send.
    pub failed: u64,
    /// In: messages the link lost (gaps in a sender's sequence numbers).
    pub lost: u64,
    /// Out: the bridge's own samples, not sent back.
    pub echoes: u64,
}

/// All the figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Counts {
    /// Per direction and kind.
    pub by_kind: BTreeMap<Direction, BTreeMap<TopicKind, Figures>>,
    #[serde(skip)]
    since: Instant,
    #[serde(skip)]
    at_last_line: [u64; 4],
}

impl Default for Counts {
    fn default() -> Self {
        Self {
            by_kind: BTreeMap::new(),
            since: Instant::now(),
            at_last_line: [0; 4],
        }
    }
}

impl Counts {
    fn entry(&mut self, d: Direction, k: TopicKind) -> &mut Figures {
        self.by_kind.entry(d).or_default().entry(k).or_default()
    }

    /// A message of `bytes` forwarded.
    pub fn sent(&mut self, d: Direction, k: TopicKind, bytes: usize) {
        let f = self.entry(d, k);
        f.messages += 1;
        f.bytes += bytes as u64;
    }

    /// A message refused by validation.
    pub fn invalid(&mut self, d: Direction, k: TopicKind) {
        self.entry(d, k).invalid += 1;
    }

    /// A message that could not be sent.
    pub fn failed(&mut self, d: Direction, k: TopicKind) {
        self.entry(d, k).failed += 1;
    }

    /// `n` messages the link lost on the way in.
    pub fn lost(&mut self, k: TopicKind, n: u64) {
        self.entry(Direction::In, k).lost += n;
    }

    /// One of the bridge's own samples seen on the way out.
    pub fn echo(&mut self, k: TopicKind) {
        self.entry(Direction::Out, k).echoes += 1;
    }

    /// Totals of one direction: messages, bytes, lost, invalid.
    pub fn total(&self, d: Direction) -> Figures {
        let mut t = Figures::default();
        for f in self.by_kind.get(&d).into_iter().flat_map(|m| m.values()) {
            t.messages += f.messages;
            t.bytes += f.bytes;
            t.invalid += f.invalid;
            t.failed += f.failed;
            t.lost += f.lost;
            t.echoes += f.echoes;
        }
        t
    }

    /// One line: messages and kilobytes a second each way since the last line, and what was
    /// lost or refused so far.
    pub fn rates_line(&mut self) -> String {
        let (o, i) = (self.total(Direction::Out), self.total(Direction::In));
        let dt = self.since.elapsed().as_secs_f64().max(1e-9);
        let [om, ob, im, ib] = self.at_last_line;
        let line = format!(
            "out {:.0} msg/s ({:.0} kB/s), in {:.0} msg/s ({:.0} kB/s); lost {}, invalid {}",
            (o.messages - om) as f64 / dt,
            (o.bytes - ob) as f64 / 1e3 / dt,
            (i.messages - im) as f64 / dt,
            (i.bytes - ib) as f64 / 1e3 / dt,
            i.lost,
            o.invalid + i.invalid,
        );
        self.since = Instant::now();
        self.at_last_line = [o.messages, o.bytes, i.messages, i.bytes];
        line
    }

    /// The figures as a table, a row per direction and kind.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<4} {:<11} {:>9} {:>12} {:>6} {:>8} {:>7}\n",
            "dir", "topic", "messages", "bytes", "lost", "invalid", "echoes"
        );
        for (d, kinds) in &self.by_kind {
            for (k, f) in kinds {
                s.push_str(&format!(
                    "{:<4} {:<11} {:>9} {:>12} {:>6} {:>8} {:>7}\n",
                    match d {
                        Direction::Out => "out",
                        Direction::In => "in",
                    },
                    k.name(),
                    f.messages,
                    f.bytes,
                    f.lost,
                    f.invalid,
                    f.echoes
                ));
            }
        }
        s
    }
}
