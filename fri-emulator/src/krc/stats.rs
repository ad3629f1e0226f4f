//! Answer statistics over the last 100 measurements and the quality level derived from them
//! (the 100-packet window is KUKA's, from `friComm.h`; the thresholds are ours, since no KUKA
//! source gives them, see [`QualityConfig`]).

use fri::{FriQuality, InterfaceStatistics};

use crate::config::QualityConfig;

/// Measurements the statistics average over ("the last 100 packets", friComm.h).
pub const WINDOW: usize = 100;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Entry {
    answered: bool,
    latency_s: f64,
}

/// Fixed-size ring of the last [`WINDOW`] evaluated measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnswerWindow {
    entries: [Entry; WINDOW],
    len: usize,
    next: usize,
    miss_counter: u32,
}

impl Default for AnswerWindow {
    fn default() -> Self {
        Self {
            entries: [Entry::default(); WINDOW],
            len: 0,
            next: 0,
            miss_counter: 0,
        }
    }
}

/// Averages of the window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WindowStats {
    /// Evaluated measurements in the window.
    pub packets: usize,
    /// Answered in time / packets.
    pub answer_rate: f64,
    /// 1 - answer rate.
    pub miss_rate: f64,
    /// Mean latency of the answered ones, s.
    pub latency_s: f64,
    /// Mean absolute deviation of their latency from that mean, s.
    pub jitter_s: f64,
    /// Missing answers since start (absolute).
    pub miss_counter: u32,
}

impl AnswerWindow {
    /// Records the outcome of one measurement: answered in time (with its latency, s) or not.
    pub fn push(&mut self, answered: bool, latency_s: f64) {
        self.entries[self.next] = Entry {
            answered,
            latency_s: if answered { latency_s } else { 0.0 },
        };
        self.next = (self.next + 1) % WINDOW;
        self.len = (self.len + 1).min(WINDOW);
        if !answered {
            self.miss_counter = self.miss_counter.wrapping_add(1);
        }
    }

    /// The averages.
    pub fn stats(&self) -> WindowStats {
        let live = &self.entries[..self.len];
        let answered = live.iter().filter(|e| e.answered).count();
        let (answer_rate, latency_s) = if answered == 0 {
            (0.0, 0.0)
        } else {
            let sum: f64 = live
                .iter()
                .filter(|e| e.answered)
                .map(|e| e.latency_s)
                .sum();
            (answered as f64 / self.len as f64, sum / answered as f64)
        };
        let jitter_s = if answered == 0 {
            0.0
        } else {
            live.iter()
                .filter(|e| e.answered)
                .map(|e| (e.latency_s - latency_s).abs())
                .sum::<f64>()
                / answered as f64
        };
        WindowStats {
            packets: self.len,
            answer_rate,
            miss_rate: if self.len == 0 {
                0.0
            } else {
                1.0 - answer_rate
            },
            latency_s,
            jitter_s,
            miss_counter: self.miss_counter,
        }
    }
}

impl WindowStats {
    /// As the measurement carries them.
    pub fn to_wire(&self) -> InterfaceStatistics {
        InterfaceStatistics {
            answer_rate: self.answer_rate as f32,
            latency: self.latency_s as f32,
            jitter: self.jitter_s as f32,
            miss_rate: self.miss_rate as f32,
            miss_counter: self.miss_counter,
        }
    }

    /// The highest level whose thresholds all hold (latency and jitter as fractions of
    /// `sample_time_s`); UNACCEPTABLE before `min_packets` measurements were evaluated.
    pub fn quality(&self, q: &QualityConfig, sample_time_s: f64) -> FriQuality {
        if self.packets < q.min_packets as usize {
            return FriQuality::Unacceptable;
        }
        let meets = |miss: f64, latency: f64, jitter: f64| {
            self.miss_rate <= miss + 1e-12
                && self.latency_s <= latency * sample_time_s
                && self.jitter_s <= jitter * sample_time_s
        };
        if meets(q.perfect_miss_rate, q.perfect_latency, q.perfect_jitter) {
            FriQuality::Perfect
        } else if meets(q.ok_miss_rate, q.ok_latency, q.ok_jitter) {
            FriQuality::Ok
        } else if meets(q.bad_miss_rate, q.bad_latency, q.bad_jitter) {
            FriQuality::Bad
        } else {
            FriQuality::Unacceptable
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_latency_over_the_last_100() {
        let mut w = AnswerWindow::default();
        for k in 0..250 {
            w.push(k % 10 != 0, 0.001);
        }
        let s = w.stats();
        assert_eq!(s.packets, 100);
        assert!((s.miss_rate - 0.1).abs() < 1e-12);
        assert_eq!(s.miss_counter, 25);
        assert!((s.latency_s - 0.001).abs() < 1e-15);
        assert!(s.jitter_s < 1e-15);
    }

    #[test]
    fn quality_levels() {
        let q = QualityConfig::default();
        let mut w = AnswerWindow::default();
        assert_eq!(w.stats().quality(&q, 0.005), FriQuality::Unacceptable);
        for _ in 0..100 {
            w.push(true, 0.0005);
        }
        assert_eq!(w.stats().quality(&q, 0.005), FriQuality::Perfect);
        for _ in 0..4 {
            w.push(false, 0.0);
        }
        assert_eq!(w.stats().quality(&q, 0.005), FriQuality::Ok);
        for _ in 0..6 {
            w.push(false, 0.0);
        }
        assert_eq!(w.stats().quality(&q, 0.005), FriQuality::Bad);
        for _ in 0..10 {
            w.push(false, 0.0);
        }
        assert_eq!(w.stats().quality(&q, 0.005), FriQuality::Unacceptable);
        let mut slow = AnswerWindow::default();
        for _ in 0..100 {
            slow.push(true, 0.0025);
        }
        assert_eq!(slow.stats().quality(&q, 0.005), FriQuality::Ok);
    }
}
