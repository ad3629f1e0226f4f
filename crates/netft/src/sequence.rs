//! Sequence tracking over `rdt_sequence` (loss, duplicates, reordering) and `ft_sequence`
//! (device stalls and restarts).
//!
//! Differences are wrapping `u32` read as `i32` (both counters wrap at 2^32): `> 0` is new
//! (`diff - 1` records lost), `== 0` a duplicate, `< 0` backwards. Duplicates and backwards
//! records are dropped. Because a delayed copy of a start command makes the box restart its
//! `rdt_sequence` mid-stream, a run of [`SequenceTracker::RESYNC_RUN`] consecutive, mutually
//! in-order "backwards" records is taken as a restart and adopted (counted in `resyncs`).

use crate::wire::RdtRecord;

/// What happened to one observed record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SequenceVerdict {
    /// The first record since construction or [`SequenceTracker::reset`]; accepted.
    First,
    /// Newer than the last accepted record; accepted. `lost` records were skipped.
    InOrder {
        /// Records missing between the previous accepted record and this one.
        lost: u32,
    },
    /// The stream restarted (see module doc); accepted as the new reference.
    Resynced,
    /// Same `rdt_sequence` as the last accepted record; dropped.
    Duplicate,
    /// Older than the last accepted record; dropped.
    Backwards,
}

impl SequenceVerdict {
    /// Whether the record should be used.
    #[must_use]
    pub const fn is_accepted(self) -> bool {
        matches!(self, Self::First | Self::InOrder { .. } | Self::Resynced)
    }
}

/// Counters since construction (not cleared by [`SequenceTracker::reset`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SequenceStats {
    /// Records accepted.
    pub accepted: u64,
    /// Records never received (gaps in `rdt_sequence`).
    pub lost: u64,
    /// Duplicates dropped.
    pub duplicates: u64,
    /// Backwards (reordered or stale) records dropped.
    pub backwards: u64,
    /// Stream restarts adopted.
    pub resyncs: u64,
    /// Accepted records whose `ft_sequence` did not advance (device sample stalled).
    pub ft_stalls: u64,
    /// Accepted records whose `ft_sequence` went backwards (device restart).
    pub ft_backwards: u64,
}

/// Tracks `rdt_sequence` and `ft_sequence` of a record stream. `Copy`, no heap.
#[derive(Debug, Clone, Copy, Default)]
pub struct SequenceTracker {
    last_rdt: Option<u32>,
    last_ft: u32,
    backwards_run: u32,
    backwards_run_last: u32,
    stats: SequenceStats,
}

fn signed_diff(newer: u32, older: u32) -> i32 {
    newer.wrapping_sub(older) as i32
}

impl SequenceTracker {
    /// Consecutive in-order backwards records that count as a stream restart.
    pub const RESYNC_RUN: u32 = 3;

    /// A tracker that has seen nothing.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            last_rdt: None,
            last_ft: 0,
            backwards_run: 0,
            backwards_run_last: 0,
            stats: SequenceStats {
                accepted: 0,
                lost: 0,
                duplicates: 0,
                backwards: 0,
                resyncs: 0,
                ft_stalls: 0,
                ft_backwards: 0,
            },
        }
    }

    /// Forgets the last sequence numbers; call when a new start command is sent (the box
    /// restarts `rdt_sequence`). Counters are kept.
    pub fn reset(&mut self) {
        self.last_rdt = None;
        self.backwards_run = 0;
    }

    /// Counters so far.
    #[must_use]
    pub const fn stats(&self) -> SequenceStats {
        self.stats
    }

    /// `rdt_sequence` of the last accepted record.
    #[must_use]
    pub const fn last_rdt_sequence(&self) -> Option<u32> {
        self.last_rdt
    }

    /// Classifies `record`, updating the counters.
    pub fn observe(&mut self, record: &RdtRecord) -> SequenceVerdict {
        let Some(last) = self.last_rdt else {
            self.accept(record, false);
            return SequenceVerdict::First;
        };
        let diff = signed_diff(record.rdt_sequence, last);
        if diff > 0 {
            let lost = diff.unsigned_abs() - 1;
            self.stats.lost += u64::from(lost);
            self.accept(record, true);
            return SequenceVerdict::InOrder { lost };
        }
        if diff == 0 {
            self.stats.duplicates += 1;
            return SequenceVerdict::Duplicate;
        }
        self.stats.backwards += 1;
        let continues_run = self.backwards_run > 0
            && signed_diff(record.rdt_sequence, self.backwards_run_last) == 1;
        self.backwards_run = if continues_run {
            self.backwards_run + 1
        } else {
            1
        };
        self.backwards_run_last = record.rdt_sequence;
        if self.backwards_run >= Self::RESYNC_RUN {
            // The run's records were counted as backwards while it built up; that is the
            // honest count of what was dropped.
            self.stats.resyncs += 1;
            self.accept(record, false);
            return SequenceVerdict::Resynced;
        }
        SequenceVerdict::Backwards
    }

    fn accept(&mut self, record: &RdtRecord, check_ft: bool) {
        if check_ft {
            let ft_diff = signed_diff(record.ft_sequence, self.last_ft);
            if ft_diff == 0 {
                self.stats.ft_stalls += 1;
            } else if ft_diff < 0 {
                self.stats.ft_backwards += 1;
            }
        }
        self.last_rdt = Some(record.rdt_sequence);
        self.last_ft = record.ft_sequence;
        self.backwards_run = 0;
        self.stats.accepted += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(rdt: u32, ft: u32) -> RdtRecord {
        RdtRecord {
            rdt_sequence: rdt,
            ft_sequence: ft,
            ..RdtRecord::default()
        }
    }

    #[test]
    fn loss_duplicates_and_backwards_are_counted() {
        let mut tracker = SequenceTracker::new();
        assert_eq!(tracker.observe(&record(1, 10)), SequenceVerdict::First);
        assert_eq!(
            tracker.observe(&record(2, 11)),
            SequenceVerdict::InOrder { lost: 0 }
        );
        assert_eq!(
            tracker.observe(&record(5, 14)),
            SequenceVerdict::InOrder { lost: 2 }
        );
        assert_eq!(tracker.observe(&record(5, 14)), SequenceVerdict::Duplicate);
        assert_eq!(tracker.observe(&record(4, 13)), SequenceVerdict::Backwards);
        assert_eq!(
            tracker.observe(&record(6, 14)),
            SequenceVerdict::InOrder { lost: 0 }
        );
        assert_eq!(
            tracker.observe(&record(7, 2)),
            SequenceVerdict::InOrder { lost: 0 }
        );
        let stats = tracker.stats();
        assert_eq!(stats.accepted, 5);
        assert_eq!(stats.lost, 2);
        assert_eq!(stats.duplicates, 1);
        assert_eq!(stats.backwards, 1);
        assert_eq!(stats.ft_stalls, 1);
        assert_eq!(stats.ft_backwards, 1);
    }

    #[test]
    fn wrap_around_is_in_order() {
        let mut tracker = SequenceTracker::new();
        tracker.observe(&record(u32::MAX - 1, u32::MAX));
        assert_eq!(
            tracker.observe(&record(1, 1)),
            SequenceVerdict::InOrder { lost: 2 }
        );
        assert_eq!(tracker.stats().ft_backwards, 0);
    }

    #[test]
    fn stream_restart_is_adopted_after_a_run() {
        let mut tracker = SequenceTracker::new();
        tracker.observe(&record(1000, 1000));
        assert_eq!(
            tracker.observe(&record(1, 2000)),
            SequenceVerdict::Backwards
        );
        assert_eq!(
            tracker.observe(&record(2, 2001)),
            SequenceVerdict::Backwards
        );
        assert_eq!(tracker.observe(&record(3, 2002)), SequenceVerdict::Resynced);
        assert_eq!(
            tracker.observe(&record(4, 2003)),
            SequenceVerdict::InOrder { lost: 0 }
        );
        assert_eq!(tracker.stats().resyncs, 1);
    }

    #[test]
    fn scattered_old_records_never_resync() {
        let mut tracker = SequenceTracker::new();
        tracker.observe(&record(1000, 0));
        for old in [10, 500, 20, 900, 30] {
            assert_eq!(tracker.observe(&record(old, 0)), SequenceVerdict::Backwards);
        }
        assert_eq!(tracker.last_rdt_sequence(), Some(1000));
    }

    #[test]
    fn reset_accepts_a_new_stream() {
        let mut tracker = SequenceTracker::new();
        tracker.observe(&record(1000, 0));
        tracker.reset();
        assert_eq!(tracker.observe(&record(1, 0)), SequenceVerdict::First);
    }
}
