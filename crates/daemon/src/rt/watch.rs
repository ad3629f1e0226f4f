//! Watches of the RT shell over its own schedule and the robot's pacing, pure (times in, a
//! verdict out): [`ArrivalWatch`] checks that measurements arrive at the sample time they
//! announce, [`StallWatch`] that the RT thread itself ran on schedule.
//!
//! Both work on the session clock (`rt_sys::session_ns`): monotonic, so a step of the wall
//! clock never looks like a fast robot or a stall.

/// Arrivals in the window [`ArrivalWatch`] compares: 200 ms of sample times, at least 40
/// (200 ms at 5 ms) and at most [`ARRIVAL_WINDOW_MAX`] (200 at 1 ms): long enough that a
/// hiccup of a few sample times on the way is small against it.
pub(crate) const ARRIVAL_WINDOW_S: f64 = 0.2;
/// Fewest arrivals in the window.
pub(crate) const ARRIVAL_WINDOW_MIN: usize = 40;
/// Most arrivals in the window (the ring's size).
pub(crate) const ARRIVAL_WINDOW_MAX: usize = 200;
/// The window's measurements may arrive this much faster than announced before the rate is a
/// fault (relative), plus [`ARRIVAL_SLACK_NS`]: the window's span is measured end to end, so
/// receive jitter counts once, not per arrival.
pub(crate) const ARRIVAL_FAST_TOLERANCE: f64 = 0.1;
/// Slower than announced by this factor (plus the slack) is a fault too: the KRC's own
/// sequence count says no measurement was lost, so the robot runs slower than it says.
pub(crate) const ARRIVAL_SLOW_FACTOR: f64 = 1.5;
/// Absolute slack on the window's span, ns (one late-delivered measurement at an end).
pub(crate) const ARRIVAL_SLACK_NS: u64 = 10_000_000;
/// A `sendSeqCount` step up to this is loss within one stream (the FRI session's own bound
/// for counting losses); a larger one starts the window again.
pub(crate) const MAX_SEQUENCE_STEP: u16 = 16;

/// A window of arrivals at another rate than announced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RateViolation {
    /// Mean time between the window's measurements, s.
    pub(crate) mean_period_s: f64,
    /// The sample time they announce, s.
    pub(crate) announced_s: f64,
}

/// Whether measurements arrive one per announced sample time.
///
/// Each fresh measurement adds its receive time and the sample times the KRC counts for it:
/// the step of its `sendSeqCount` from the one before (1, or more over lost measurements). A
/// step of more than [`MAX_SEQUENCE_STEP`] (the KRC restarted or resynced its counter, a
/// backlog was skipped over a long gap) starts the window again: what came before is not
/// the same stream's pace. Single early or late arrivals (less than half, more than one and
/// a half sample times after the one before) are counted; a whole window of
/// [`ArrivalWatch::window`] arrivals faster or slower than announced is a [`RateViolation`],
/// after which the window starts again.
#[derive(Debug, Clone)]
pub(crate) struct ArrivalWatch {
    /// `(receive time ns, sample times counted up to it)`, a ring.
    ring: [(u64, u64); ARRIVAL_WINDOW_MAX],
    /// Arrivals compared ([`ARRIVAL_WINDOW_S`] of sample times, within the bounds).
    window: usize,
    len: usize,
    next: usize,
    counted: u64,
    /// Receive time and `sendSeqCount` of the last arrival.
    last: Option<(u64, u16)>,
    /// Arrivals less than half a sample time after the one before.
    pub(crate) early: u64,
    /// Arrivals more than 1.5 sample times (of those counted) after the one before.
    pub(crate) late: u64,
}

impl ArrivalWatch {
    /// For the configured sample time `sample_time_s` (s).
    pub(crate) fn new(sample_time_s: f64) -> Self {
        let window = (ARRIVAL_WINDOW_S / sample_time_s).ceil();
        let window = if window.is_finite() {
            (window as usize).clamp(ARRIVAL_WINDOW_MIN, ARRIVAL_WINDOW_MAX)
        } else {
            ARRIVAL_WINDOW_MIN
        };
        Self {
            ring: [(0, 0); ARRIVAL_WINDOW_MAX],
            window,
            len: 0,
            next: 0,
            counted: 0,
            last: None,
            early: 0,
            late: 0,
        }
    }

    /// Forgets the window (after a silence, a stall, a new session, a violation): what
    /// follows is not compared with what came before.
    pub(crate) fn restart(&mut self) {
        self.len = 0;
        self.next = 0;
        self.last = None;
    }

    /// A fresh measurement received at `rx_ns` with `sendSeqCount` `seq`, announcing
    /// `announced_s` (s, > 0).
    pub(crate) fn observe(
        &mut self,
        rx_ns: u64,
        seq: u16,
        announced_s: f64,
    ) -> Option<RateViolation> {
        if !(announced_s.is_finite() && announced_s > 0.0) {
            return None;
        }
        let announced_ns = announced_s * 1e9;
        let steps = match self.last {
            Some((_, last_seq)) => seq.wrapping_sub(last_seq),
            None => 1,
        };
        if steps == 0 || steps > MAX_SEQUENCE_STEP {
            // Not the stream before: start over from this arrival.
            self.restart();
        }
        let steps = if self.last.is_none() {
            1
        } else {
            u64::from(steps)
        };
        if let Some((last_rx, _)) = self.last {
            let interval = rx_ns.saturating_sub(last_rx) as f64;
            if interval < 0.5 * announced_ns {
                self.early += 1;
            } else if interval > 1.5 * announced_ns * steps as f64 {
                self.late += 1;
            }
        }
        self.last = Some((rx_ns, seq));
        self.counted += steps;
        // Full before this arrival: `oldest` (overwritten now) is `window` arrivals ago.
        let full = self.len == self.window;
        let oldest = self.ring[self.next];
        self.ring[self.next] = (rx_ns, self.counted);
        self.next = (self.next + 1) % self.window;
        self.len = (self.len + 1).min(self.window);
        if !full {
            return None;
        }
        let span = rx_ns.saturating_sub(oldest.0) as f64;
        let sample_times = self.counted - oldest.1;
        let expected = sample_times as f64 * announced_ns;
        let slack = ARRIVAL_SLACK_NS as f64;
        let fast = span < expected * (1.0 - ARRIVAL_FAST_TOLERANCE) - slack;
        let slow = span > expected * ARRIVAL_SLOW_FACTOR + slack;
        if !(fast || slow) {
            return None;
        }
        self.restart();
        Some(RateViolation {
            mean_period_s: span / sample_times as f64 * 1e-9,
            announced_s,
        })
    }
}

/// A gap in the RT thread's own schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Stall {
    /// Time between the two wake-ups, ns.
    pub(crate) gap_ns: u64,
    /// Sample times in the gap beyond the longest wait the loop makes on its own.
    pub(crate) missed_cycles: u32,
}

/// Whether the RT thread wakes up as often as its waits allow: it never waits longer than
/// the receive timeout plus a rehearsal wait, so a longer gap between two wake-ups means the
/// thread did not run (a SIGSTOP, a machine that froze, a higher-priority hog).
#[derive(Debug, Clone, Copy)]
pub(crate) struct StallWatch {
    period_ns: u64,
    bound_ns: u64,
    last_wake_ns: Option<u64>,
}

impl StallWatch {
    /// For sample time `period_ns` and receive timeout `timeout_ns`: a gap longer than the
    /// timeout plus two sample times (and at least 20 ms) is a stall.
    pub(crate) fn new(period_ns: u64, timeout_ns: u64) -> Self {
        Self {
            period_ns: period_ns.max(1),
            bound_ns: (timeout_ns + 2 * period_ns).max(20_000_000),
            last_wake_ns: None,
        }
    }

    /// The longest gap between wake-ups that is not a stall, ns.
    #[cfg(test)]
    pub(crate) fn bound_ns(&self) -> u64 {
        self.bound_ns
    }

    /// The thread woke up at `now_ns`.
    pub(crate) fn wake(&mut self, now_ns: u64) -> Option<Stall> {
        let last = self.last_wake_ns.replace(now_ns)?;
        let gap_ns = now_ns.saturating_sub(last);
        if gap_ns <= self.bound_ns {
            return None;
        }
        let missed = gap_ns / self.period_ns - 1;
        Some(Stall {
            gap_ns,
            missed_cycles: u32::try_from(missed).unwrap_or(u32::MAX),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn feed(w: &mut ArrivalWatch, every_ns: u64, n: usize, start: u64) -> Option<RateViolation> {
        let mut found = None;
        for i in 0..n {
            found = found.or(w.observe(start + i as u64 * every_ns, i as u16, 0.005));
        }
        found
    }

    #[test]
    fn arrivals_at_the_sample_time_pass_with_jitter() {
        let mut w = ArrivalWatch::new(0.005);
        for i in 0..1000u64 {
            // ±0.4 ms of jitter.
            let jitter = (i * 7919 % 9) * 100_000;
            assert_eq!(
                w.observe(i * 5 * MS + jitter, 0, 0.005),
                None,
                "arrival {i}"
            );
        }
        assert_eq!((w.early, w.late), (0, 0));
    }

    #[test]
    fn arrivals_twice_as_fast_as_announced_are_a_violation_within_one_window() {
        let mut w = ArrivalWatch::new(0.005);
        let v = feed(&mut w, 2_500_000, ARRIVAL_WINDOW_MIN + 1, 0).expect("a violation");
        assert!((v.mean_period_s - 0.0025).abs() < 1e-9, "{v:?}");
        assert_eq!(v.announced_s, 0.005);
        assert_eq!(w.early, 0, "2.5 ms is not less than half of 5 ms");
        // 6 % fast stays inside the tolerance.
        let mut w = ArrivalWatch::new(0.005);
        assert_eq!(feed(&mut w, 4_700_000, 500, 0), None);
    }

    #[test]
    fn lost_measurements_are_not_slow_arrivals_but_an_unannounced_slow_rate_is() {
        let mut w = ArrivalWatch::new(0.005);
        for i in 0..200u64 {
            // Every other measurement lost on the way: 10 ms apart, 2 sample times each.
            assert_eq!(w.observe(i * 10 * MS, (2 * i) as u16, 0.005), None);
        }
        let mut w = ArrivalWatch::new(0.005);
        let v = feed(&mut w, 10 * MS, 200, 0).expect("a violation");
        assert!((v.mean_period_s - 0.010).abs() < 1e-9, "{v:?}");
        assert!(w.late > 0);
    }

    #[test]
    fn a_backlog_read_after_a_late_start_and_a_resynced_counter_are_no_rate() {
        // The KRC sent for 3 s before the loop ran: the oldest queued measurement, then the
        // newest 600 sequence numbers later (the backlog skipped), then on at 5 ms.
        let mut w = ArrivalWatch::new(0.005);
        assert_eq!(w.observe(0, 100, 0.005), None);
        for i in 0..200u64 {
            let seq = 700u16.wrapping_add(i as u16);
            assert_eq!(w.observe(3_000 * MS + i * 5 * MS, seq, 0.005), None, "{i}");
        }
        // A KRC restarted with a new counter, on at its pace.
        for i in 0..200u64 {
            assert_eq!(
                w.observe(5_000 * MS + i * 5 * MS, 40_000 + i as u16, 0.005),
                None
            );
        }
        // A counter that wraps is one stream.
        let mut w = ArrivalWatch::new(0.005);
        for i in 0..200u64 {
            let seq = u16::MAX.wrapping_sub(50).wrapping_add(i as u16);
            assert_eq!(w.observe(i * 5 * MS, seq, 0.005), None, "{i}");
        }
    }

    #[test]
    fn the_window_is_200_ms_of_sample_times_within_its_bounds() {
        assert_eq!(ArrivalWatch::new(0.005).window, 40);
        assert_eq!(ArrivalWatch::new(0.001).window, 200);
        assert_eq!(ArrivalWatch::new(0.0005).window, ARRIVAL_WINDOW_MAX);
        assert_eq!(ArrivalWatch::new(0.02).window, ARRIVAL_WINDOW_MIN);
        // At 1 ms a hiccup of 30 ms on the way (then the measurements at once) is no fault.
        let mut w = ArrivalWatch::new(0.001);
        let mut t = 0;
        for i in 0..1000u64 {
            t = if (500..530).contains(&i) {
                530 * MS
            } else {
                t.max(i * MS)
            };
            assert_eq!(w.observe(t, i as u16, 0.001), None, "{i}");
        }
    }

    #[test]
    fn a_restart_forgets_the_window() {
        let mut w = ArrivalWatch::new(0.005);
        assert_eq!(feed(&mut w, 5 * MS, 30, 0), None);
        w.restart();
        // A burst after a silence: compared only with what follows it.
        assert_eq!(feed(&mut w, 5 * MS, 100, 10_000 * MS), None);
    }

    #[test]
    fn a_gap_longer_than_the_bound_is_a_stall_with_its_missed_cycles() {
        let mut s = StallWatch::new(5 * MS, 20 * MS);
        assert_eq!(s.bound_ns(), 30 * MS);
        assert_eq!(s.wake(1_000 * MS), None);
        assert_eq!(s.wake(1_030 * MS), None, "the bound itself is no stall");
        let stall = s.wake(4_030 * MS).expect("3 s stall");
        assert_eq!(stall.gap_ns, 3_000 * MS);
        assert_eq!(stall.missed_cycles, 599);
        let short = s.wake(4_230 * MS).expect("0.2 s stall");
        assert_eq!(short.missed_cycles, 39);
        // At 1 ms the bound is at least 20 ms.
        assert_eq!(StallWatch::new(MS, 4 * MS).bound_ns(), 20 * MS);
    }
}
