//! Scalar helpers shared by the log/exp maps and their Jacobians.
//!
//! They exist for accuracy at the edges: tiny vectors whose squared norm would underflow, and
//! `sin(h)/h` and its derivative near `h = 0`, where the direct formulas divide by zero or
//! cancel catastrophically.

/// Below this squared norm the components are rescaled first, because squaring them would
/// lose precision to subnormals (components below about 1e-154).
const TINY_NORM_SQUARED: f64 = 1e-290;

/// Euclidean norm of `(x, y, z)`, accurate even when the squares would underflow.
#[inline]
pub(crate) fn norm3(x: f64, y: f64, z: f64) -> f64 {
    let s2 = x * x + y * y + z * z;
    if s2 >= TINY_NORM_SQUARED {
        return s2.sqrt();
    }
    scaled_norm3(x, y, z)
}

/// The rarely taken branch of [`norm3`], kept out of line so the common path stays small.
#[cold]
#[inline(never)]
fn scaled_norm3(x: f64, y: f64, z: f64) -> f64 {
    let m = x.abs().max(y.abs()).max(z.abs());
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    let (a, b, c) = (x / m, y / m, z / m);
    m * (a * a + b * b + c * c).sqrt()
}

/// Below this `|h|`, [`sinc`] uses its series.
pub(crate) const SINC_SERIES_BELOW: f64 = 1e-4;

/// `sin(h) / h`, with the limit 1 at `h = 0` (a two-term series below 1e-4, where its
/// truncation error is below 1e-25).
#[inline]
pub(crate) fn sinc(h: f64) -> f64 {
    if h.abs() < SINC_SERIES_BELOW {
        let h2 = h * h;
        1.0 - h2 * (1.0 / 6.0) * (1.0 - h2 * (1.0 / 20.0))
    } else {
        h.sin() / h
    }
}

/// `d/dh (sin(h)/h) = (h cos h - sin h) / h²`, which also equals `(cos h - sin(h)/h) / h`.
///
/// The direct formula loses `~3 eps / h²` relative accuracy to cancellation, so below
/// `h = 0.5` the Maclaurin series `Σ_{k≥1} (-1)^k 2k h^{2k-1} / (2k+1)!` is used instead,
/// truncated after 8 terms (truncation error below 1e-21 there).
#[inline]
pub(crate) fn sinc_derivative(h: f64) -> f64 {
    if h.abs() < 0.5 {
        let h2 = h * h;
        // Coefficients c_k = (-1)^k 2k / (2k+1)!, k = 1..8, in Horner form over h².
        const C: [f64; 8] = [
            -1.0 / 3.0,
            1.0 / 30.0,
            -1.0 / 840.0,
            1.0 / 45_360.0,
            -1.0 / 3_991_680.0,
            1.0 / 518_918_400.0,
            -1.0 / 93_405_312_000.0,
            1.0 / 22_230_464_256_000.0,
        ];
        let mut acc = C[7];
        for c in C[..7].iter().rev() {
            acc = acc * h2 + c;
        }
        acc * h
    } else {
        let (s, c) = h.sin_cos();
        (h * c - s) / (h * h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinc_derivative_series_matches_direct_formula_at_switch() {
        // At h = 0.5 the direct formula is accurate to ~3e-15 relative.
        for h in [0.4999, 0.5, 0.5001] {
            let (s, c) = f64::sin_cos(h);
            let direct = (h * c - s) / (h * h);
            assert!((sinc_derivative(h) - direct).abs() < 1e-14, "h = {h}");
        }
        assert_eq!(sinc_derivative(0.0), 0.0);
    }

    #[test]
    fn sinc_series_matches_direct_formula_at_switch() {
        for h in [0.999e-4, 1.001e-4] {
            assert!((sinc(h) - h.sin() / h).abs() < 1e-16, "h = {h}");
        }
        assert_eq!(sinc(0.0), 1.0);
    }

    #[test]
    fn norm3_handles_underflowing_squares() {
        let n = norm3(3e-200, 4e-200, 0.0);
        assert!((n / 5e-200 - 1.0).abs() < 1e-15);
        assert_eq!(norm3(0.0, 0.0, 0.0), 0.0);
        assert_eq!(norm3(3.0, 4.0, 0.0), 5.0);
    }
}
