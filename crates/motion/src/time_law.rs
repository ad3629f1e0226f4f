//! The quintic (minimum-jerk) time law `s(τ) = 10τ³ - 15τ⁴ + 6τ⁵`, `τ = t / T`.
//!
//! Rest to rest: `s(0) = 0`, `s(1) = 1`, and the first and second derivatives vanish at both
//! ends, so a path parametrised by it is C² in time (the jerk steps at the ends, to `±60/T³`).

/// Peak of `ds/dτ` (at `τ = ½`): the peak speed of a move of length `L` in `T` is
/// `1.875 L / T`.
pub const PEAK_VELOCITY: f64 = 1.875;

/// Peak of `|d²s/dτ²|` (at `τ = ½ ∓ √3/6`), `10/√3`: the peak acceleration of a move of
/// length `L` in `T` is `5.7735 L / T²`.
pub const PEAK_ACCELERATION: f64 = 5.773_502_691_896_258;

/// `s`, `ṡ` (1/s) and `s̈` (1/s²) of the quintic law of duration `duration` (s, positive) at
/// time `t` (s) from its start, clamped to the rest states `s = 0` before the start and `s = 1`
/// after the end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Path parameter `s ∈ [0, 1]`.
    pub s: f64,
    /// `ds/dt`, 1/s.
    pub s_dot: f64,
    /// `d²s/dt²`, 1/s².
    pub s_ddot: f64,
}

impl Progress {
    /// At the start, at rest.
    pub const START: Self = Self {
        s: 0.0,
        s_dot: 0.0,
        s_ddot: 0.0,
    };
    /// At the end, at rest.
    pub const END: Self = Self {
        s: 1.0,
        s_dot: 0.0,
        s_ddot: 0.0,
    };

    /// The law at `t` for a move of `duration` (s). `t ≤ 0` gives [`START`](Self::START) and
    /// `t ≥ duration` gives [`END`](Self::END) exactly (so a zero duration is a jump to the
    /// end).
    #[inline]
    pub fn quintic(t: f64, duration: f64) -> Self {
        if t >= duration {
            return Self::END;
        }
        if t <= 0.0 || t.is_nan() {
            return Self::START;
        }
        let tau = t / duration;
        let u = 1.0 - tau;
        let tau2 = tau * tau;
        Self {
            s: tau2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau)),
            s_dot: 30.0 * tau2 * u * u / duration,
            s_ddot: 60.0 * tau * u * (1.0 - 2.0 * tau) / (duration * duration),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_factors_are_the_maxima_of_the_law() {
        let n = 100_000;
        let (mut v, mut a) = (0.0f64, 0.0f64);
        for k in 0..=n {
            let p = Progress::quintic(k as f64 / n as f64, 1.0);
            v = v.max(p.s_dot);
            a = a.max(p.s_ddot.abs());
        }
        assert!((v - PEAK_VELOCITY).abs() < 1e-9, "{v}");
        assert!((a - PEAK_ACCELERATION).abs() < 1e-6, "{a}");
        assert!((PEAK_ACCELERATION - 10.0 / 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn ends_are_exact_and_at_rest() {
        assert_eq!(Progress::quintic(0.0, 2.0), Progress::START);
        assert_eq!(Progress::quintic(2.0, 2.0), Progress::END);
        assert_eq!(Progress::quintic(-1.0, 2.0), Progress::START);
        assert_eq!(Progress::quintic(5.0, 0.0), Progress::END);
        let near = Progress::quintic(2.0 - 1e-9, 2.0);
        assert!((near.s - 1.0).abs() < 1e-15 && near.s_dot.abs() < 1e-15);
    }
}
