//! Messages lost on the way, told from the sequence number every publisher stamps.
//!
//! Every [`crate::Outbox`] numbers what it sends from 0 (`Header::seq`), per sender. A receiver
//! that sees sender 3's numbers go 7, 8, 12 knows three messages never reached it: a buffer that
//! overflowed (safe overflow drops the oldest sample rather than block the publisher), or a link
//! between hosts that dropped them. A number at or below the last one is a publisher that
//! started again (a restarted process numbers from 0), not a loss.

use std::cell::{Cell, RefCell};
use std::collections::BTreeMap;

/// A run of messages that never arrived: `next` came right after `after`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Gap {
    /// The sender (`Header::sender`).
    pub sender: u32,
    /// The last number received before the gap (`None`: the sender's first message was
    /// expected to be number 0).
    pub after: Option<u64>,
    /// The number received after the gap.
    pub next: u64,
}

impl Gap {
    /// How many messages are missing.
    pub fn missing(&self) -> u64 {
        match self.after {
            Some(after) => self.next - after - 1,
            None => self.next,
        }
    }
}

/// The sequence numbers seen so far on one subscription, per sender.
#[derive(Debug, Default)]
pub struct SequenceGaps {
    last: RefCell<BTreeMap<u32, u64>>,
    lost: Cell<u64>,
    /// Whether a sender's first message must be number 0: the subscriber existed before the
    /// publisher sent anything (a run's own monitor), so anything before the first one seen
    /// was lost too. An observer that joins a running run sees the middle of each stream.
    from_start: bool,
}

impl SequenceGaps {
    /// Gaps counted from each sender's first message seen on.
    pub fn new() -> Self {
        Self::default()
    }

    /// Gaps counted from number 0 of every sender.
    pub fn from_start() -> Self {
        Self {
            from_start: true,
            ..Self::default()
        }
    }

    /// Notes message number `seq` of `sender` (its header's); the gap before it, if there is
    /// one.
    pub fn observe(&self, sender: u32, seq: u64) -> Option<Gap> {
        let previous = self.last.borrow_mut().insert(sender, seq);
        let gap = match previous {
            Some(after) if seq > after + 1 => Gap {
                sender,
                after: Some(after),
                next: seq,
            },
            None if self.from_start && seq > 0 => Gap {
                sender,
                after: None,
                next: seq,
            },
            _ => return None,
        };
        self.lost.set(self.lost.get() + gap.missing());
        Some(gap)
    }

    /// Whether number `seq` of `sender`, or a later one, has been seen already (a message sent
    /// again).
    pub fn seen(&self, sender: u32, seq: u64) -> bool {
        self.last
            .borrow()
            .get(&sender)
            .is_some_and(|&last| last >= seq)
    }

    /// Messages missing so far, over every sender.
    pub fn lost(&self) -> u64 {
        self.lost.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consecutive_numbers_lose_nothing_and_a_jump_loses_what_it_skips() {
        let gaps = SequenceGaps::new();
        for seq in [4, 5, 6] {
            assert_eq!(gaps.observe(1, seq), None);
        }
        let gap = gaps.observe(1, 10).expect("7, 8 and 9 are missing");
        assert_eq!((gap.after, gap.next, gap.missing()), (Some(6), 10, 3));
        assert_eq!(gaps.lost(), 3);
    }

    #[test]
    fn each_sender_is_numbered_apart() {
        let gaps = SequenceGaps::new();
        for (sender, seq) in [(1, 0), (2, 0), (1, 1), (2, 1), (1, 2)] {
            assert_eq!(gaps.observe(sender, seq), None);
        }
        assert_eq!(gaps.lost(), 0);
    }

    #[test]
    fn a_publisher_that_starts_again_is_not_a_loss() {
        let gaps = SequenceGaps::new();
        for seq in [0, 1, 2, 0, 1] {
            assert_eq!(gaps.observe(3, seq), None);
        }
        assert_eq!(gaps.lost(), 0);
    }

    #[test]
    fn from_the_start_the_first_message_must_be_number_zero() {
        let late = SequenceGaps::new();
        assert_eq!(late.observe(2, 9), None);
        let own = SequenceGaps::from_start();
        let gap = own.observe(2, 9).expect("0 to 8 are missing");
        assert_eq!((gap.after, gap.missing()), (None, 9));
        assert_eq!(own.observe(5, 0), None);
        assert_eq!(own.lost(), 9);
    }
}
