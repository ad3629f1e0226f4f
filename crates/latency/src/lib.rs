//! A fixed latency histogram: 1 µs bins up to 10 ms plus an overflow bin. Recording is one
//! array increment (no heap, no lock: safe on an RT thread); percentiles walk the bins.
//!
//! Used by the daemon's RT loop (response time), the emulator (round trip of a real-time
//! run) and the bare UDP echo of the latency benchmark, so all three report the same
//! quantiles the same way ([`Summary`]).

use serde::Serialize;

/// Bins of 1 µs; the last one holds everything at or beyond 10 ms.
pub const BINS: usize = 10_001;

/// Latency distribution in µs.
#[derive(Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    total: u64,
    max_ns: u64,
}

impl std::fmt::Debug for Histogram {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Histogram")
            .field("total", &self.total)
            .field("max_ns", &self.max_ns)
            .finish_non_exhaustive()
    }
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

/// The quantiles every latency figure of the project is given in. Percentiles are the upper
/// edge of their 1 µs bin (so "p99 40" means 99 % of the samples were below 40 µs); `max`
/// is exact.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Summary {
    /// Median, µs.
    pub p50: u64,
    /// 99th percentile, µs.
    pub p99: u64,
    /// 99.9th percentile, µs.
    pub p99_9: u64,
    /// Largest sample, µs.
    pub max: f64,
    /// Samples.
    pub count: u64,
}

impl Histogram {
    /// Empty (allocates its bins once: build it before the loop).
    pub fn new() -> Self {
        Self {
            counts: Box::new([0; BINS]),
            total: 0,
            max_ns: 0,
        }
    }

    /// Adds one sample (ns).
    pub fn record(&mut self, ns: u64) {
        let bin = usize::try_from(ns / 1000).unwrap_or(BINS - 1).min(BINS - 1);
        self.counts[bin] += 1;
        self.total += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// Samples recorded.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Largest sample, ns.
    pub fn max_ns(&self) -> u64 {
        self.max_ns
    }

    /// Upper edge of the bin holding quantile `p` (0..=1), µs; 0 when empty.
    pub fn percentile_us(&self, p: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        let rank = ((p.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).max(1);
        let mut seen = 0;
        for (bin, count) in self.counts.iter().enumerate() {
            seen += count;
            if seen >= rank {
                return bin as u64 + 1;
            }
        }
        BINS as u64
    }

    /// p50, p99, p99.9, max and count (walks the bins three times: not for the RT path).
    pub fn summary(&self) -> Summary {
        Summary {
            p50: self.percentile_us(0.5),
            p99: self.percentile_us(0.99),
            p99_9: self.percentile_us(0.999),
            max: self.max_ns as f64 / 1000.0,
            count: self.total,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = Histogram::new();
        for us in 1..=100u64 {
            h.record(us * 1000 - 500);
        }
        assert_eq!(h.percentile_us(0.5), 50);
        assert_eq!(h.percentile_us(0.99), 99);
        assert_eq!(h.max_ns(), 99_500);
        h.record(50_000_000);
        assert_eq!(h.percentile_us(1.0), BINS as u64);
    }

    #[test]
    fn summary_of_an_empty_and_a_filled_histogram() {
        assert_eq!(Histogram::new().summary(), Summary::default());
        let mut h = Histogram::new();
        for us in 0..1000u64 {
            h.record(us * 1000 + 200);
        }
        let s = h.summary();
        assert_eq!((s.p50, s.p99, s.p99_9, s.count), (500, 990, 999, 1000));
        assert!((s.max - 999.2).abs() < 1e-9, "{}", s.max);
    }
}
