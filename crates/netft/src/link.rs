//! The sensor link over time: when to (re)send the RDT start request, and which datagrams
//! from the box's address are plausible. Sans-IO: the caller passes its clock (`now_ns`, any
//! monotonic nanoseconds) and says when a valid record arrived.
//!
//! [`SensorLink`] re-sends the start request from startup and whenever the stream stops: a
//! box that boots after the PC, a lost start datagram, a box that reboots (it then streams
//! only after a new start, with `rdt_sequence` starting over), a cable pulled and put back.
//! While no valid record has arrived for `restart_after`, it asks for a start at once, then
//! again after `restart_after`, doubling each time up to [`MAX_BACKOFF_NS`] (or
//! `restart_after` itself, if that is longer): a box that is down for long gets one datagram
//! every two seconds, one that lost a single datagram is back within two intervals. A start
//! request resets [`RdtPlausibility`](crate::RdtPlausibility) (the restarted sequence is
//! taken at once).

use crate::error::{Error, Result};

/// Longest interval between two start requests while the box stays silent, ns (2 s).
pub const MAX_BACKOFF_NS: u64 = 2_000_000_000;

/// Whether records are arriving.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// A valid record arrived within `restart_after`.
    Streaming,
    /// No valid record since `since_ns` (the last record, or the first poll at startup).
    Waiting {
        /// Caller's clock, ns.
        since_ns: u64,
    },
}

/// Counters of the link since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Start requests asked for.
    pub start_requests: u64,
    /// Times the stream came back after it had stopped (not counting the first start).
    pub stream_restarts: u64,
}

/// When to send the start request. `Copy`, no heap.
#[derive(Debug, Clone, Copy)]
pub struct SensorLink {
    restart_after_ns: u64,
    state: LinkState,
    started: bool,
    ever_streamed: bool,
    last_record_ns: Option<u64>,
    next_send_ns: u64,
    backoff_ns: u64,
    stats: LinkStats,
}

impl SensorLink {
    /// A link that has seen nothing; the first [`Self::poll`] asks for a start.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] unless `restart_after_s` is finite and in (0, 10] s.
    pub fn new(restart_after_s: f64) -> Result<Self> {
        if !(restart_after_s.is_finite() && restart_after_s > 0.0 && restart_after_s <= 10.0) {
            return Err(Error::InvalidConfig {
                field: "restart_after_s",
                reason: "must be finite and in (0, 10] s",
            });
        }
        let restart_after_ns = ((restart_after_s * 1e9) as u64).max(1);
        Ok(Self {
            restart_after_ns,
            state: LinkState::Waiting { since_ns: 0 },
            started: false,
            ever_streamed: false,
            last_record_ns: None,
            next_send_ns: 0,
            backoff_ns: restart_after_ns,
            stats: LinkStats::default(),
        })
    }

    /// A valid record arrived at `now_ns`.
    pub fn on_record(&mut self, now_ns: u64) {
        self.last_record_ns = Some(now_ns);
        if matches!(self.state, LinkState::Waiting { .. }) {
            if self.ever_streamed {
                self.stats.stream_restarts += 1;
            }
            self.ever_streamed = true;
            self.state = LinkState::Streaming;
        }
    }

    /// Call at every wake-up; true when a start request should be sent now (count it as sent).
    pub fn poll(&mut self, now_ns: u64) -> bool {
        if !self.started {
            self.started = true;
            self.state = LinkState::Waiting { since_ns: now_ns };
            return self.ask(now_ns, self.restart_after_ns);
        }
        match self.state {
            LinkState::Streaming => {
                let last = self.last_record_ns.unwrap_or(now_ns);
                if now_ns.saturating_sub(last) < self.restart_after_ns {
                    return false;
                }
                self.state = LinkState::Waiting { since_ns: last };
                self.ask(now_ns, self.restart_after_ns)
            }
            LinkState::Waiting { .. } => {
                if now_ns < self.next_send_ns {
                    return false;
                }
                let cap = MAX_BACKOFF_NS.max(self.restart_after_ns);
                let next = self.backoff_ns.saturating_mul(2).min(cap);
                self.ask(now_ns, next)
            }
        }
    }

    fn ask(&mut self, now_ns: u64, backoff_ns: u64) -> bool {
        self.backoff_ns = backoff_ns;
        self.next_send_ns = now_ns.saturating_add(backoff_ns);
        self.stats.start_requests += 1;
        true
    }

    /// Streaming or waiting (and since when).
    #[must_use]
    pub const fn state(&self) -> LinkState {
        self.state
    }

    /// When the last valid record arrived (caller's clock), if one has.
    #[must_use]
    pub const fn last_record_ns(&self) -> Option<u64> {
        self.last_record_ns
    }

    /// Interval until the next start request while waiting, ns.
    #[must_use]
    pub const fn backoff_ns(&self) -> u64 {
        self.backoff_ns
    }

    /// Counters.
    #[must_use]
    pub const fn stats(&self) -> LinkStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    #[test]
    fn restart_after_is_validated() {
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 10.5] {
            assert!(SensorLink::new(bad).is_err(), "{bad}");
        }
        assert!(SensorLink::new(10.0).is_ok());
    }

    #[test]
    fn a_box_that_boots_late_gets_requests_with_a_bounded_backoff() {
        let mut link = SensorLink::new(0.1).unwrap();
        let t0 = 1_000 * MS;
        assert!(link.poll(t0), "the first poll starts");
        let mut sent = vec![0u64];
        for ms in 1..=10_000u64 {
            if link.poll(t0 + ms * MS) {
                sent.push(ms);
            }
        }
        // 0, 0.1, 0.3, 0.7, 1.5, 3.1 s, then every 2 s.
        assert_eq!(sent, [0, 100, 300, 700, 1500, 3100, 5100, 7100, 9100]);
        assert_eq!(link.stats().start_requests, 9);
        assert_eq!(link.state(), LinkState::Waiting { since_ns: t0 });
        link.on_record(t0 + 9_200 * MS);
        assert_eq!(link.state(), LinkState::Streaming);
        assert_eq!(
            link.stats().stream_restarts,
            0,
            "the first start is no restart"
        );
    }

    #[test]
    fn a_stream_that_stops_is_restarted_and_counted() {
        let mut link = SensorLink::new(0.1).unwrap();
        assert!(link.poll(0));
        for ms in 1..=500u64 {
            link.on_record(ms * MS);
            assert!(!link.poll(ms * MS));
        }
        // Silent from 500 ms: nothing until 100 ms have passed, then a request at once.
        assert!(!link.poll(599 * MS));
        assert!(link.poll(600 * MS));
        assert_eq!(link.state(), LinkState::Waiting { since_ns: 500 * MS });
        assert!(!link.poll(650 * MS));
        assert!(link.poll(700 * MS));
        assert!(link.poll(900 * MS));
        link.on_record(950 * MS);
        assert_eq!(link.state(), LinkState::Streaming);
        assert_eq!(link.stats().stream_restarts, 1);
        assert_eq!(link.stats().start_requests, 4);
        // The backoff starts over after the next stop.
        assert!(link.poll(1050 * MS));
        assert!(!link.poll(1100 * MS));
        assert!(link.poll(1150 * MS));
    }

    #[test]
    fn a_long_restart_after_is_its_own_cap() {
        let mut link = SensorLink::new(5.0).unwrap();
        assert!(link.poll(0));
        assert_eq!(link.backoff_ns(), 5_000 * MS);
        assert!(link.poll(5_000 * MS));
        assert_eq!(link.backoff_ns(), 5_000 * MS);
    }
}
