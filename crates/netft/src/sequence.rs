//! Sequence tracking over `rdt_sequence` (loss, duplicates, reordering) and `ft_sequence`
//! (device stalls and restarts).
//!
//! Differences are wrapping `u32` read as `i32` (both counters wrap at 2^32): `> 0` is new
//! (`diff - 1` records lost), `== 0` a duplicate, `< 0` backwards. Duplicates and backwards
//! records are dropped. Because a delayed copy of a start command makes the box restart its
//! `rdt_sequence` mid-stream, a run of [`SequenceTracker::RESYNC_RUN`] consecutive, mutually
//! in-order "backwards" records is taken as a restart and adopted (counted in `resyncs`).
//!
//! Before the tracker, [`RdtPlausibility`] screens whole datagrams whose `rdt_sequence` jumps
//! far from the stream (random bytes of the right length from the box's address), except
//! right after a start request, when a restarted sequence is expected and taken at once; a
//! run of [`IMPLAUSIBLE_RESYNC`] of them is a restart too.

use crate::wire::{RdtDatagram, RdtRecord};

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

/// Implausible datagrams in a row after which the stream is taken as restarted anyway (a box
/// restarted by a start request someone else sent).
pub const IMPLAUSIBLE_RESYNC: u32 = 50;

/// Screens datagrams whose `rdt_sequence` jumps further than `window` records from the last
/// plausible one. `Copy`, no heap.
#[derive(Debug, Clone, Copy)]
pub struct RdtPlausibility {
    window: u32,
    last: Option<u32>,
    implausible_in_row: u32,
}

impl RdtPlausibility {
    /// `window`: records either way still taken as the same stream (the daemon uses two
    /// seconds of records, `2 * rdt_rate_hz`).
    #[must_use]
    pub const fn new(window: u32) -> Self {
        Self {
            window,
            last: None,
            implausible_in_row: 0,
        }
    }

    /// A start request was sent: the box restarts `rdt_sequence`, so whatever comes next is
    /// the new stream.
    pub fn reset(&mut self) {
        self.last = None;
        self.implausible_in_row = 0;
    }

    /// Whether to hand `bytes` to the client. Malformed datagrams pass (the client rejects
    /// and counts them); a run of more than [`IMPLAUSIBLE_RESYNC`] implausible ones is taken
    /// as a restart of the stream.
    pub fn check(&mut self, bytes: &[u8]) -> bool {
        let Ok(datagram) = RdtDatagram::new_checked(bytes) else {
            return true;
        };
        let Some(newest) = datagram.records().last().map(|r| r.rdt_sequence) else {
            return true;
        };
        let Some(last) = self.last else {
            self.last = Some(newest);
            return true;
        };
        let w = self.window;
        let plausible = datagram
            .records()
            .all(|r| r.rdt_sequence.wrapping_sub(last).wrapping_add(w / 4) <= w + w / 4);
        if plausible || self.implausible_in_row >= IMPLAUSIBLE_RESYNC {
            self.implausible_in_row = 0;
            if newest.wrapping_sub(last) as i32 > 0 || !plausible {
                self.last = Some(newest);
            }
            return true;
        }
        self.implausible_in_row += 1;
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::record::{RECORD_LEN, emit_datagram};

    fn datagram(seq: u32) -> [u8; RECORD_LEN] {
        let mut out = [0u8; RECORD_LEN];
        let record = RdtRecord {
            rdt_sequence: seq,
            ..RdtRecord::default()
        };
        emit_datagram(&[record], &mut out).unwrap();
        out
    }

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

    #[test]
    fn far_jumps_are_screened_but_a_new_stream_after_a_start_is_taken_at_once() {
        let mut p = RdtPlausibility::new(2000);
        assert!(p.check(&datagram(100_000)));
        assert!(p.check(&datagram(100_001)));
        assert!(!p.check(&datagram(7)), "a far jump without a start");
        assert!(p.check(&datagram(100_002)));
        p.reset();
        assert!(p.check(&datagram(1)), "the box restarted its sequence");
        assert!(p.check(&datagram(2)));
        assert!(!p.check(&datagram(100_003)));
    }

    #[test]
    fn a_run_of_implausible_datagrams_is_a_restart() {
        let mut p = RdtPlausibility::new(2000);
        assert!(p.check(&datagram(1_000_000)));
        for i in 0..IMPLAUSIBLE_RESYNC {
            assert!(!p.check(&datagram(10 + i)));
        }
        assert!(p.check(&datagram(10 + IMPLAUSIBLE_RESYNC)));
        assert!(p.check(&datagram(11 + IMPLAUSIBLE_RESYNC)));
    }

    #[test]
    fn malformed_datagrams_pass_to_the_client() {
        let mut p = RdtPlausibility::new(2000);
        assert!(p.check(&[0u8; 35]));
    }
}
