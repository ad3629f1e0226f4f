//! A fixed latency histogram: 1 µs bins up to 10 ms plus an overflow bin. Recording is one
//! array increment (no heap); percentiles walk the bins.

/// Bins of 1 µs; the last one holds everything at or beyond 10 ms.
pub const BINS: usize = 10_001;

/// Latency distribution in µs.
#[derive(Debug, Clone)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    total: u64,
    max_ns: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Self::new()
    }
}

impl Histogram {
    /// Empty (allocated once, before the loop).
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
}
