//! Seeded, indexed random numbers: draw `k` of stream `s` is a pure function of
//! `(seed, s, k)`, so a noise sample or a fault decision does not depend on how many other
//! draws happened before it (e.g. on when the remote started the RDT stream). ChaCha8 with
//! the stream id as ChaCha stream and the index as word position.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

/// Independent random processes of the emulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Encoder noise on msrJntPos, per FRI cycle.
    Encoder = 1,
    /// Noise on the KRC's external torque estimate, per FRI cycle.
    JointTorque = 2,
    /// Transducer noise, per internal sensor sample (7000 Hz grid).
    Sensor = 3,
    /// FRI fault decisions, per measurement.
    FriFaults = 4,
    /// Net F/T fault decisions, per datagram (indexed by sensor sample).
    NetftFaults = 5,
    /// Garbage payloads.
    Garbage = 6,
}

/// Words (u32) reserved per index: room for 8 u64 draws.
const WORDS_PER_INDEX: u128 = 16;

/// A generator positioned at draw `index` of `stream`.
#[derive(Debug, Clone)]
pub struct Draw {
    rng: ChaCha8Rng,
}

impl Draw {
    /// Positions the generator.
    pub fn at(seed: u64, stream: Stream, index: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream as u64);
        rng.set_word_pos(u128::from(index) * WORDS_PER_INDEX);
        Self { rng }
    }

    /// Uniform in [0, 1). Each index has room for 8 draws (of any kind) before its values
    /// overlap the next index's.
    pub fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Bernoulli with probability `p` (exactly never for 0, always for 1).
    pub fn chance(&mut self, p: f64) -> bool {
        let u = self.uniform();
        p > 0.0 && u < p
    }

    /// A u64 (one draw).
    pub fn next_u64(&mut self) -> u64 {
        self.rng.next_u64()
    }
}

/// `N` standard normal values for draw `index` of `stream` (Box-Muller, N <= 8).
pub fn normals<const N: usize>(seed: u64, stream: Stream, index: u64) -> [f64; N] {
    let mut draw = Draw::at(seed, stream, index);
    let mut out = [0.0; N];
    let mut i = 0;
    while i < N {
        let u1 = 1.0 - draw.uniform(); // (0, 1]: ln is finite
        let u2 = draw.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * u2).sin_cos();
        out[i] = r * c;
        if i + 1 < N {
            out[i + 1] = r * s;
        }
        i += 2;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_index_same_value_independent_of_order() {
        let a: [f64; 6] = normals(7, Stream::Sensor, 1000);
        let _ = normals::<6>(7, Stream::Sensor, 999);
        let b: [f64; 6] = normals(7, Stream::Sensor, 1000);
        assert_eq!(a, b);
        let c: [f64; 6] = normals(8, Stream::Sensor, 1000);
        assert_ne!(a, c);
        let d: [f64; 6] = normals(7, Stream::Encoder, 1000);
        assert_ne!(a, d);
    }

    #[test]
    fn normal_moments() {
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for k in 0..n {
            for v in normals::<6>(3, Stream::Sensor, k) {
                sum += v;
                sq += v * v;
            }
        }
        let count = (6 * n) as f64;
        let mean = sum / count;
        let var = sq / count - mean * mean;
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((var - 1.0).abs() < 0.03, "{var}");
    }

    #[test]
    fn chance_rate() {
        let hits = (0..50_000)
            .filter(|&k| Draw::at(1, Stream::FriFaults, k).chance(0.1))
            .count();
        assert!((4600..5400).contains(&hits), "{hits}");
        assert!(!(0..1000).any(|k| Draw::at(1, Stream::FriFaults, k).chance(0.0)));
        assert!((0..1000).all(|k| Draw::at(1, Stream::FriFaults, k).chance(1.0)));
    }
}
