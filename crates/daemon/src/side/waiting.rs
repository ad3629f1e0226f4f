//! Waiting for the Net F/T box before the session starts: a box often boots after the PC, so
//! its calibration page is asked for again with a bounded backoff (0.25 s doubling to 5 s)
//! until it answers, never an exit. Meanwhile the daemon is up: the control socket answers
//! (`status` says what it waits for; `tare` and `clear-fault` are refused), systemd has READY
//! and a `STATUS=` line saying the same, and the watchdog is fed by the side thread.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use super::liveness::CalibrationReader;

/// First pause between two attempts.
pub const BACKOFF_MIN: Duration = Duration::from_millis(250);
/// Longest pause between two attempts.
pub const BACKOFF_MAX: Duration = Duration::from_secs(5);
/// A reason already warned of is warned again at most this often (with the attempts so far).
pub const WARN_AGAIN_AFTER: Duration = Duration::from_secs(60);

/// What the daemon waits for, as `status` shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct Waiting {
    /// The box's web server (`network.sensor_http`).
    pub address: SocketAddr,
    /// When the wait began, epoch ns (the RT clock).
    pub since_ns: u64,
    /// Attempts that failed so far.
    pub attempts: u64,
    /// Why the last attempt failed.
    pub last_error: Option<String>,
}

impl Waiting {
    /// `waiting for the Net F/T box at ADDR (network.sensor_http) for 12.3 s: ERROR; N attempts`.
    pub fn text(&self) -> String {
        let now = crate::rt::sys::session_ns();
        let for_s = now.saturating_sub(self.since_ns) as f64 * 1e-9;
        let mut text = format!(
            "waiting for the Net F/T box at {} (network.sensor_http) for {for_s:.1} s",
            self.address
        );
        if let Some(e) = &self.last_error {
            text.push_str(&format!(": {e}; {} attempts", self.attempts));
        }
        text
    }

    /// The `waiting` object of `status --json`.
    pub fn to_json(&self) -> serde_json::Value {
        let now = crate::rt::sys::session_ns();
        serde_json::json!({
            "for": "netft_calibration",
            "key": "network.sensor_http",
            "address": self.address.to_string(),
            "for_s": (now.saturating_sub(self.since_ns) as f64 * 1e-6).round() * 1e-3,
            "attempts": self.attempts,
            "last_error": self.last_error,
            "text": self.text(),
        })
    }
}

/// The retry loop's state (driven by the side thread's tick).
#[derive(Debug)]
pub(super) struct CalibrationWait {
    status: Waiting,
    pause: Duration,
    next_at: Instant,
    pending: bool,
    /// The last reason warned of (digits removed: a byte count that differs per attempt is
    /// the same reason) and when.
    warned: Option<(String, Instant)>,
}

impl CalibrationWait {
    /// Waiting for the box at `address`, the first attempt at once.
    pub(super) fn new(address: SocketAddr) -> Self {
        Self {
            status: Waiting {
                address,
                since_ns: crate::rt::sys::session_ns(),
                attempts: 0,
                last_error: None,
            },
            pause: BACKOFF_MIN,
            next_at: Instant::now(),
            pending: false,
            warned: None,
        }
    }

    /// What `status` shows.
    pub(super) fn status(&self) -> &Waiting {
        &self.status
    }

    /// One look: the calibration once the box has answered, else starts an attempt when one
    /// is due (on the reader's thread: the HTTP read blocks for up to seconds).
    pub(super) fn poll(&mut self, reader: &CalibrationReader) -> Option<netft::Calibration> {
        if self.pending {
            match reader.try_result()? {
                Ok(calibration) => return Some(calibration),
                Err(e) => {
                    self.pending = false;
                    self.status.attempts += 1;
                    let text = format!("{e:#}");
                    if self.warn_due(&text) {
                        // Rate-limited: a box that stays off does not fill the journal.
                        tracing::warn!(
                            attempts = self.status.attempts,
                            "waiting for the Net F/T box: {text}; retrying every {} s at most",
                            BACKOFF_MAX.as_secs()
                        );
                    }
                    self.status.last_error = Some(text);
                    self.next_at = Instant::now() + self.pause;
                    self.pause = (self.pause * 2).min(BACKOFF_MAX);
                }
            }
        }
        if !self.pending && Instant::now() >= self.next_at {
            self.pending = reader.request();
        }
        None
    }

    /// Whether a failed attempt for `reason` is warned of: a new reason at once, the same
    /// one again after [`WARN_AGAIN_AFTER`].
    fn warn_due(&mut self, reason: &str) -> bool {
        let key: String = reason.chars().filter(|c| !c.is_ascii_digit()).collect();
        let due = match &self.warned {
            Some((last, at)) => *last != key || at.elapsed() >= WARN_AGAIN_AFTER,
            None => true,
        };
        if due {
            self.warned = Some((key, Instant::now()));
        }
        due
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_text_names_the_box_the_key_and_the_reason() {
        let w = Waiting {
            address: "192.168.1.1:80".parse().unwrap(),
            since_ns: crate::rt::sys::session_ns(),
            attempts: 3,
            last_error: Some("Connection refused".into()),
        };
        let text = w.text();
        assert!(
            text.starts_with(
                "waiting for the Net F/T box at 192.168.1.1:80 (network.sensor_http) for "
            ),
            "{text}"
        );
        assert!(text.ends_with(": Connection refused; 3 attempts"), "{text}");
        assert_eq!(w.to_json()["attempts"], 3);
    }

    #[test]
    fn a_reason_is_warned_once_whatever_its_byte_count() {
        let mut wait = CalibrationWait::new("127.0.0.1:80".parse().unwrap());
        assert!(wait.warn_due("did not arrive within 5 s (312 bytes so far)"));
        assert!(!wait.warn_due("did not arrive within 5 s (313 bytes so far)"));
        assert!(wait.warn_due("connection refused"));
        assert!(wait.warn_due("did not arrive within 5 s (9 bytes so far)"));
        assert!(!wait.warn_due("did not arrive within 5 s (10 bytes so far)"));
    }
}
