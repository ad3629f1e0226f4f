//! Second-order Butterworth low-pass filter, six independent channels.
//!
//! Design: the analog prototype `H(s) = ωc² / (s² + √2·ωc·s + ωc²)` mapped by the bilinear
//! transform with frequency prewarping (`K = tan(π·fc·dt)`), so the digital filter is exactly
//! −3 dB at the cutoff `fc` and has unit gain at DC. Each channel is a direct-form-II-transposed
//! biquad with two state variables `[s1, s2]`; the state is `[[s1, s2]; 6]` in the axis order
//! `Fx, Fy, Fz, Tx, Ty, Tz`. `Copy`, no heap.

use core::f64::consts::{PI, SQRT_2};

/// Biquad coefficients (`a0` normalised to 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BiquadCoefficients {
    /// Feed-forward `b0, b1, b2`.
    pub b: [f64; 3],
    /// Feedback `a1, a2`.
    pub a: [f64; 2],
}

impl BiquadCoefficients {
    /// Butterworth low-pass for cutoff `cutoff_hz` at sample time `dt` \[s\]. Returns `None`
    /// unless `0 < cutoff_hz·dt < 0.5` (below Nyquist) and both are finite.
    #[must_use]
    pub fn butterworth_low_pass(cutoff_hz: f64, dt: f64) -> Option<Self> {
        let normalised = cutoff_hz * dt;
        if !(normalised.is_finite() && normalised > 0.0 && normalised < 0.5) {
            return None;
        }
        let k = (PI * normalised).tan();
        let k2 = k * k;
        let norm = 1.0 / (1.0 + SQRT_2 * k + k2);
        let b0 = k2 * norm;
        Some(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k2 - 1.0) * norm, (1.0 - SQRT_2 * k + k2) * norm],
        })
    }
}

/// Six-channel second-order low-pass (see module doc for the state layout).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass6 {
    cutoff_hz: f64,
    dt: f64,
    coefficients: BiquadCoefficients,
    state: [[f64; 2]; 6],
}

impl LowPass6 {
    /// A filter for `cutoff_hz` at `dt`, with zero state. `None` if the pair is invalid
    /// (see [`BiquadCoefficients::butterworth_low_pass`]).
    #[must_use]
    pub fn new(cutoff_hz: f64, dt: f64) -> Option<Self> {
        Some(Self {
            cutoff_hz,
            dt,
            coefficients: BiquadCoefficients::butterworth_low_pass(cutoff_hz, dt)?,
            state: [[0.0; 2]; 6],
        })
    }

    /// Cutoff \[Hz\].
    #[must_use]
    pub const fn cutoff_hz(&self) -> f64 {
        self.cutoff_hz
    }

    /// Sample time the coefficients are for \[s\].
    #[must_use]
    pub const fn dt(&self) -> f64 {
        self.dt
    }

    /// The coefficients in use.
    #[must_use]
    pub const fn coefficients(&self) -> BiquadCoefficients {
        self.coefficients
    }

    /// The state `[[s1, s2]; 6]`.
    #[must_use]
    pub const fn state(&self) -> [[f64; 2]; 6] {
        self.state
    }

    /// Recomputes the coefficients if `dt` changed, keeping the state. Returns false (and
    /// changes nothing) if the new pair is invalid.
    #[must_use]
    pub fn set_dt(&mut self, dt: f64) -> bool {
        if dt == self.dt {
            return true;
        }
        match BiquadCoefficients::butterworth_low_pass(self.cutoff_hz, dt) {
            Some(coefficients) => {
                self.coefficients = coefficients;
                self.dt = dt;
                true
            }
            None => false,
        }
    }

    /// Sets the state to the steady state for a constant input `x` (output = `x` at once), so
    /// that start-up and re-tare do not produce a transient.
    pub fn reset_to(&mut self, x: &[f64; 6]) {
        let BiquadCoefficients { b, a } = self.coefficients;
        for (state, &value) in self.state.iter_mut().zip(x) {
            *state = [(1.0 - b[0]) * value, (b[2] - a[1]) * value];
        }
    }

    /// Filters one sample per channel.
    pub fn step(&mut self, x: &[f64; 6]) -> [f64; 6] {
        let BiquadCoefficients { b, a } = self.coefficients;
        let mut y = [0.0; 6];
        for ((state, &input), output) in self.state.iter_mut().zip(x).zip(y.iter_mut()) {
            let out = b[0] * input + state[0];
            state[0] = b[1] * input - a[0] * out + state[1];
            state[1] = b[2] * input - a[1] * out;
            *output = out;
        }
        y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_cutoff_or_dt_is_rejected() {
        assert!(LowPass6::new(10.0, 0.001).is_some());
        assert!(LowPass6::new(500.0, 0.001).is_none()); // at Nyquist
        assert!(LowPass6::new(0.0, 0.001).is_none());
        assert!(LowPass6::new(10.0, f64::NAN).is_none());
        assert!(LowPass6::new(10.0, -0.001).is_none());
    }

    #[test]
    fn dc_gain_is_one_and_reset_is_steady() {
        let mut filter = LowPass6::new(20.0, 0.001).expect("valid");
        let x = [1.0, -2.0, 3.0, 0.1, -0.2, 0.3];
        filter.reset_to(&x);
        for _ in 0..10 {
            let y = filter.step(&x);
            for (yi, xi) in y.iter().zip(&x) {
                assert!((yi - xi).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn step_response_settles_with_butterworth_overshoot() {
        // A 2nd-order Butterworth step response overshoots by about 4.3 %.
        let mut filter = LowPass6::new(10.0, 0.001).expect("valid");
        let mut peak = 0.0f64;
        let mut last = 0.0;
        for _ in 0..2000 {
            last = filter.step(&[1.0; 6])[0];
            peak = peak.max(last);
        }
        assert!((last - 1.0).abs() < 1e-6, "settled at {last}");
        assert!((peak - 1.0432).abs() < 0.003, "overshoot peak {peak}");
    }

    fn gain_at(frequency_hz: f64, cutoff_hz: f64, dt: f64) -> f64 {
        let mut filter = LowPass6::new(cutoff_hz, dt).expect("valid");
        let samples = (20.0 / (frequency_hz * dt)) as usize; // 20 periods
        let mut peak = 0.0f64;
        for n in 0..samples {
            let x = (2.0 * PI * frequency_hz * n as f64 * dt).sin();
            let y = filter.step(&[x; 6])[0];
            if n > samples / 2 {
                peak = peak.max(y.abs());
            }
        }
        peak
    }

    #[test]
    fn minus_3_db_at_cutoff() {
        let gain = gain_at(25.0, 25.0, 0.001);
        assert!(
            (gain - core::f64::consts::FRAC_1_SQRT_2).abs() < 0.005,
            "gain {gain}"
        );
        // -40 dB/decade: a decade above the cutoff is about 1/100.
        let decade = gain_at(250.0, 25.0, 0.001);
        assert!(decade < 0.012, "gain a decade above {decade}");
        assert!(gain_at(2.5, 25.0, 0.001) > 0.999);
    }

    #[test]
    fn set_dt_keeps_state_and_recomputes() {
        let mut filter = LowPass6::new(10.0, 0.001).expect("valid");
        filter.reset_to(&[1.0; 6]);
        let before = filter.coefficients();
        assert!(filter.set_dt(0.002));
        assert_ne!(filter.coefficients(), before);
        assert!(!filter.set_dt(0.1)); // 10 Hz at 10 Hz sampling: above Nyquist
        assert_eq!(filter.dt(), 0.002);
    }
}
