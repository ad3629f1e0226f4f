//! When the next measurement should arrive, for the rehearsal that warms the caches just
//! before it ([`super::cycle`]).
//!
//! The KRC sends on its own hardware clock, so arrivals are a fixed period apart plus
//! jitter that only ever delays them (network, scheduling). Predicting from the last arrival
//! alone would carry its delay into the next prediction, and the next, punctual measurement
//! would then come before the rehearsal. So the prediction keeps to the early edge of the
//! jitter: an arrival earlier than predicted is taken at once, a later one moves the
//! prediction only by 1/16 of the difference (which still follows a KRC clock that
//! runs slightly slow, or a phase that really moved).

/// A late arrival moves the prediction by its delay shifted right by this (1/16 of it).
const LATE_GAIN_SHIFT: u32 = 4;

/// Phase of the measurements' arrivals.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct ArrivalPhase {
    period_ns: u64,
    /// Predicted arrival of the next measurement, ns (the receive timestamps' clock).
    next_ns: Option<u64>,
}

impl ArrivalPhase {
    /// No arrival seen yet; measurements come every `period_ns`.
    pub(crate) const fn new(period_ns: u64) -> Self {
        Self {
            period_ns,
            next_ns: None,
        }
    }

    /// A measurement arrived at `rx_ns` (kernel receive timestamp).
    pub(crate) fn observe(&mut self, rx_ns: u64) {
        let phase = match self.next_ns {
            // More than half a period off (the first one, lost measurements, a stall that
            // left the next one queued, a restarted KRC): start again from this one.
            Some(predicted) if rx_ns.abs_diff(predicted) <= self.period_ns / 2 => {
                if rx_ns <= predicted {
                    rx_ns
                } else {
                    predicted + ((rx_ns - predicted) >> LATE_GAIN_SHIFT)
                }
            }
            _ => rx_ns,
        };
        self.next_ns = Some(phase + self.period_ns);
    }

    /// The predicted arrival of the next measurement, ns; `None` before the first.
    pub(crate) const fn next_ns(&self) -> Option<u64> {
        self.next_ns
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    #[test]
    fn a_late_arrival_hardly_moves_the_prediction() {
        let mut a = ArrivalPhase::new(P);
        assert_eq!(a.next_ns(), None);
        a.observe(10 * P);
        assert_eq!(a.next_ns(), Some(11 * P));
        // 160 us late: the prediction moves 10 us, so the next punctual one is not missed.
        a.observe(11 * P + 160_000);
        assert_eq!(a.next_ns(), Some(12 * P + 10_000));
        a.observe(12 * P);
        assert_eq!(a.next_ns(), Some(13 * P));
    }

    #[test]
    fn an_early_arrival_is_followed_at_once() {
        let mut a = ArrivalPhase::new(P);
        a.observe(10 * P);
        a.observe(11 * P - 30_000);
        assert_eq!(a.next_ns(), Some(12 * P - 30_000));
    }

    #[test]
    fn a_phase_that_moved_later_is_followed_within_a_hundred_cycles() {
        let mut a = ArrivalPhase::new(P);
        let shift = 200_000;
        a.observe(0);
        for k in 1..=100 {
            a.observe(k * P + shift);
        }
        let error = (101 * P + shift).abs_diff(a.next_ns().unwrap_or(0));
        assert!(error < 1_000, "{error} ns behind after 100 cycles");
    }

    #[test]
    fn a_gap_restarts_from_the_arrival() {
        let mut a = ArrivalPhase::new(P);
        a.observe(10 * P);
        // Three measurements lost, and the KRC's phase moved meanwhile.
        a.observe(14 * P + 700_000);
        assert_eq!(a.next_ns(), Some(15 * P + 700_000));
    }
}
