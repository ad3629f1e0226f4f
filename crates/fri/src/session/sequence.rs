//! Classification of the KRC's `sendSeqCount`: in order (with the measurements lost in a
//! small gap), stale (duplicate or reordered), or a far jump in either direction.
//!
//! A far jump is held back, unanswered, until the next measurement decides what it was: one
//! that continues from it (within [`MAX_COUNTED_GAP`] + 1 counts ahead) confirms a resync of
//! the KRC's counter (after a silence, or a KRC restart), counted once in
//! [`SequenceCounters::resyncs`]; one that continues the old stream instead shows it was a
//! stray datagram (a copy re-sent late, or a counter that jumped once), counted once in
//! [`SequenceCounters::strays`]. Either way it is never counted as lost measurements.

use super::REORDER_WINDOW;

/// Largest gap in `sendSeqCount` counted as measurements lost in transit. A longer one is a
/// resync: more than 16 measurements in a row do not vanish on a working link (the KRC itself
/// leaves command mode after a handful of missing answers), so counting them one by one as
/// lost (and as deadline misses) would overstate the loss; the time they span shows as robot
/// silence instead. 16 is also [`REORDER_WINDOW`], so the window is symmetric.
pub const MAX_COUNTED_GAP: u16 = 16;

/// What the session made of one measurement's `sendSeqCount`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum SeqVerdict {
    /// The first measurement of the session.
    First,
    /// Newer than the last one, `lost` measurements missing in between.
    InOrder {
        /// Measurements lost (gap in `sendSeqCount`, at most [`MAX_COUNTED_GAP`]).
        lost: u16,
    },
    /// A duplicate or a reordered one: ignored.
    Stale,
    /// A far jump, held back until the next measurement tells whether it was a stray.
    HeldBack,
    /// The next measurement continued from a held-back jump: the counter resynced.
    Resynced {
        /// Measurements lost between the held-back one and this one.
        lost: u16,
    },
}

/// Counters of the KRC's `sendSeqCount` since the session started.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SequenceCounters {
    /// Measurements lost in small gaps (at most [`MAX_COUNTED_GAP`] each).
    pub lost: u64,
    /// Duplicated or reordered measurements (not answered).
    pub stale: u64,
    /// Single datagrams far off the stream (re-sent late, or a lone jump), each counted once.
    pub strays: u64,
    /// Far jumps the stream continued from (silence, KRC restart), each counted once.
    pub resyncs: u64,
}

/// The tracker: `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct SeqTracker {
    last: Option<u16>,
    candidate: Option<u16>,
    counters: SequenceCounters,
}

/// Whether `seq` continues `from` closely enough (1..=MAX_COUNTED_GAP + 1 counts ahead).
fn continues(seq: u16, from: u16) -> Option<u16> {
    let ahead = seq.wrapping_sub(from);
    (1..=MAX_COUNTED_GAP + 1)
        .contains(&ahead)
        .then(|| ahead - 1)
}

impl SeqTracker {
    pub(crate) fn counters(&self) -> SequenceCounters {
        self.counters
    }

    pub(crate) fn observe(&mut self, seq: u16) -> SeqVerdict {
        let Some(last) = self.last else {
            self.last = Some(seq);
            return SeqVerdict::First;
        };
        if seq == last || last.wrapping_sub(seq) <= REORDER_WINDOW {
            self.counters.stale += 1;
            return SeqVerdict::Stale;
        }
        if let Some(lost) = continues(seq, last) {
            if self.candidate.take().is_some() {
                self.counters.strays += 1;
            }
            self.counters.lost += u64::from(lost);
            self.last = Some(seq);
            return SeqVerdict::InOrder { lost };
        }
        if let Some(candidate) = self.candidate {
            if seq == candidate {
                self.counters.stale += 1;
                return SeqVerdict::Stale;
            }
            if let Some(lost) = continues(seq, candidate) {
                self.candidate = None;
                self.counters.resyncs += 1;
                self.counters.lost += u64::from(lost);
                self.last = Some(seq);
                return SeqVerdict::Resynced { lost };
            }
            // Replaced by another far one: the first was a stray.
            self.counters.strays += 1;
        }
        self.candidate = Some(seq);
        SeqVerdict::HeldBack
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tracker_at(seq: u16) -> SeqTracker {
        let mut t = SeqTracker::default();
        assert_eq!(t.observe(seq), SeqVerdict::First);
        t
    }

    #[test]
    fn small_gaps_are_lost_measurements() {
        let mut t = tracker_at(10);
        assert_eq!(t.observe(11), SeqVerdict::InOrder { lost: 0 });
        assert_eq!(t.observe(14), SeqVerdict::InOrder { lost: 2 });
        assert_eq!(
            t.observe(14 + MAX_COUNTED_GAP + 1),
            SeqVerdict::InOrder {
                lost: MAX_COUNTED_GAP
            }
        );
        assert_eq!(t.counters().lost, 2 + u64::from(MAX_COUNTED_GAP));
        assert_eq!(t.counters().resyncs + t.counters().strays, 0);
    }

    #[test]
    fn a_late_copy_is_one_stray_and_no_loss() {
        // At 5 ms a copy re-sent 1 s late is 200 counts behind.
        let mut t = tracker_at(1000);
        assert_eq!(t.observe(800), SeqVerdict::HeldBack);
        assert_eq!(t.observe(1001), SeqVerdict::InOrder { lost: 0 });
        assert_eq!(t.observe(1002), SeqVerdict::InOrder { lost: 0 });
        let c = t.counters();
        assert_eq!((c.strays, c.resyncs, c.lost, c.stale), (1, 0, 0, 0));
    }

    #[test]
    fn a_jump_the_stream_continues_from_is_one_resync() {
        let mut t = tracker_at(5);
        assert_eq!(t.observe(1005), SeqVerdict::HeldBack);
        assert_eq!(t.observe(1006), SeqVerdict::Resynced { lost: 0 });
        assert_eq!(t.observe(1007), SeqVerdict::InOrder { lost: 0 });
        let c = t.counters();
        assert_eq!((c.strays, c.resyncs, c.lost), (0, 1, 0));
    }

    #[test]
    fn a_lone_forward_jump_is_one_stray() {
        let mut t = tracker_at(5);
        assert_eq!(t.observe(1005), SeqVerdict::HeldBack);
        assert_eq!(t.observe(6), SeqVerdict::InOrder { lost: 0 });
        assert_eq!(t.counters().strays, 1);
        assert_eq!(t.counters().lost, 0);
    }

    #[test]
    fn a_counter_restart_far_below_is_one_resync_across_the_wrap() {
        let mut t = tracker_at(40_000);
        assert_eq!(t.observe(65_535), SeqVerdict::HeldBack);
        assert_eq!(t.observe(1), SeqVerdict::Resynced { lost: 1 });
        assert_eq!(t.counters().resyncs, 1);
        assert_eq!(t.counters().lost, 1);
    }

    #[test]
    fn two_strays_in_a_row_are_two_strays() {
        let mut t = tracker_at(100);
        assert_eq!(t.observe(5000), SeqVerdict::HeldBack);
        assert_eq!(t.observe(9000), SeqVerdict::HeldBack);
        assert_eq!(t.observe(9000), SeqVerdict::Stale);
        assert_eq!(t.observe(101), SeqVerdict::InOrder { lost: 0 });
        assert_eq!(t.counters().strays, 2);
        assert_eq!(t.counters().stale, 1);
    }

    #[test]
    fn duplicates_and_reordering_are_stale() {
        let mut t = tracker_at(100);
        assert_eq!(t.observe(100), SeqVerdict::Stale);
        assert_eq!(t.observe(100 - REORDER_WINDOW), SeqVerdict::Stale);
        assert_eq!(t.counters().stale, 2);
        assert_eq!(t.counters().lost, 0);
    }
}
