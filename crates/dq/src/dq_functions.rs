//! Norm, inverse, rotation angle/axis, log and exp of dual quaternions (paper §II-A, eq. 17).

use crate::dual_quaternion::DualQuaternion;
use crate::error::DqError;
use crate::quaternion::Quaternion;
use crate::types::Vector3;

/// Norm, normalisation and inverse (DQ Robotics' `norm`, `normalize`, `inv`).
impl DualQuaternion {
    /// The norm `‖x‖ = a + ε b`, a dual number with `a = ‖P‖` and `b = (P·D) / ‖P‖`
    /// (0 when `P = 0`).
    ///
    /// DQ Robotics additionally zeroes coefficients below 1e-12; this does not, so the two
    /// agree to 1e-12.
    #[inline]
    pub fn norm(&self) -> Self {
        let a = self.p.norm();
        if a == 0.0 {
            return Self::ZERO;
        }
        let b = self.p.dot(&self.d) / a;
        Self::new(
            Quaternion::new(a, 0.0, 0.0, 0.0),
            Quaternion::new(b, 0.0, 0.0, 0.0),
        )
    }

    /// `x / ‖x‖ = P/a + ε (D/a - P (P·D)/a³)` with `a = ‖P‖`: the primary part becomes unit
    /// and the dual part is made orthogonal to it.
    ///
    /// Non-finite when `P = 0`; use [`try_normalize`](Self::try_normalize) to get an error
    /// instead.
    #[inline]
    pub fn normalize(&self) -> Self {
        let inv_a = 1.0 / self.p.norm();
        let pd = self.p.dot(&self.d);
        let p = self.p.scale(inv_a);
        let d = self.d.scale(inv_a) - self.p.scale(pd * inv_a * inv_a * inv_a);
        Self::new(p, d)
    }

    /// [`normalize`](Self::normalize), or [`DqError::NotInvertible`] when `P = 0` and
    /// [`DqError::NotFinite`] for a non-finite input.
    #[inline]
    pub fn try_normalize(&self) -> Result<Self, DqError> {
        if !self.is_finite() {
            return Err(DqError::NotFinite);
        }
        if self.p.norm_squared() == 0.0 {
            return Err(DqError::NotInvertible);
        }
        Ok(self.normalize())
    }

    /// The inverse `x⁻¹ = x* (1/n₀ - ε n₄/n₀²)` with `x x* = n₀ + ε n₄ = ‖P‖² + ε 2 P·D`
    /// (DQ Robotics' `inv`); `x x⁻¹ = x⁻¹ x = 1`. For a unit `x` it equals `x*`.
    ///
    /// # Errors
    /// [`DqError::NotInvertible`] when `P = 0` (or `‖P‖²` underflows to 0),
    /// [`DqError::NotFinite`] when a coefficient is not finite.
    #[inline]
    pub fn inverse(&self) -> Result<Self, DqError> {
        if !self.is_finite() {
            return Err(DqError::NotFinite);
        }
        let n0 = self.p.norm_squared();
        if n0 == 0.0 || !n0.is_finite() {
            return Err(DqError::NotInvertible);
        }
        let inv_n0 = 1.0 / n0;
        let n4 = 2.0 * self.p.dot(&self.d);
        let (pc, dc) = (self.p.conj(), self.d.conj());
        Ok(Self::new(
            pc.scale(inv_n0),
            dc.scale(inv_n0) - pc.scale(n4 * inv_n0 * inv_n0),
        ))
    }

    /// True when `|‖P‖ - 1| ≤ tol` and `|P·D| ≤ tol` (DQ Robotics uses `tol = 1e-12`).
    /// False for non-finite input.
    #[inline]
    pub fn is_unit(&self, tol: f64) -> bool {
        (self.p.norm() - 1.0).abs() <= tol && self.p.dot(&self.d).abs() <= tol
    }
}

/// Rotation angle and axis, log and exp (paper §II-A), and the switched log of eq. 17.
impl DualQuaternion {
    /// Rotation angle `φ = 2 atan2(‖Im P‖, Re P)` (rad) of a unit dual quaternion, in
    /// `[0, 2π]` like DQ Robotics' `2 acos(Re P)`, but accurate near 0 and 2π.
    #[inline]
    pub fn rotation_angle(&self) -> f64 {
        self.p.rotation_angle()
    }

    /// Unit rotation axis `Im P / ‖Im P‖` (in the frame the pose is measured from); `k`
    /// when `Im P = 0`. Accurate for tiny angles and near `2π` (DQ Robotics divides by
    /// `sin(φ/2)` and blows up at `x ≈ -1`).
    #[inline]
    pub fn rotation_axis(&self) -> Vector3 {
        self.p.rotation_axis()
    }

    /// Logarithm of a unit dual quaternion `x = r + ε ½ p r`: the pure dual quaternion
    /// `log x = (φ n + ε p) / 2`, so `vec6(log x) = [φ n / 2 ; p / 2]` (paper §II-A, DQ
    /// Robotics' convention: the dual part is **half** the translation).
    ///
    /// `φ ∈ [0, 2π]` is [`rotation_angle`](Self::rotation_angle), so `log x ≠ log(-x)`; see
    /// [`switched_log`](Self::switched_log) for the short way round. At `x = -1` the
    /// primary part is `π k` (DQ Robotics gives 0). Not checked for unit norm (see
    /// [`try_log`](Self::try_log)); allocation-free.
    #[inline]
    pub fn log(&self) -> Self {
        // p/2 = D P* for a unit x; only its imaginary part is kept (the real part is the
        // rounding residue of P·D).
        let half_p = self.d * self.p.conj();
        Self::new(self.p.log(), half_p.im())
    }

    /// [`log`](Self::log) after checking the input.
    ///
    /// # Errors
    /// [`DqError::NotFinite`] for a non-finite input, [`DqError::NotUnit`] when
    /// [`is_unit(tol)`](Self::is_unit) fails.
    #[inline]
    pub fn try_log(&self, tol: f64) -> Result<Self, DqError> {
        if !self.is_finite() {
            return Err(DqError::NotFinite);
        }
        if !self.is_unit(tol) {
            return Err(DqError::NotUnit);
        }
        Ok(self.log())
    }

    /// Exponential of a pure dual quaternion `g = v + ε d`: `exp(g) = e + ε d e` with
    /// `e = exp(v) = cos‖v‖ + (sin‖v‖ / ‖v‖) v`. Real parts of `self` are ignored (DQ
    /// Robotics throws on them). `exp(log x) = x` for unit `x`; `log(exp g) = g` for
    /// `‖v‖ < π`.
    #[inline]
    pub fn exp(&self) -> Self {
        let e = self.p.exp();
        Self::new(e, self.d.im() * e)
    }

    /// The representative of the pose on the short side (paper eq. 17): `x` when
    /// `‖vec8(x - 1)‖₂ ≤ ‖vec8(x + 1)‖₂`, else `-x`.
    ///
    /// Implemented as the test `Re P(x) ≥ 0`, which is the same criterion exactly:
    /// `‖x ∓ 1‖² = ‖x‖² ∓ 2 Re P(x) + 1`. Ties (`Re P = 0`, a rotation of exactly π) go to
    /// `x`, as in eq. 17. `x` and `-x` are the same pose.
    #[inline]
    pub fn short_way(&self) -> Self {
        if self.p.w >= 0.0 { *self } else { -*self }
    }

    /// The switched log of paper eq. 17: `log(short_way(x))`, whose primary part has norm
    /// at most `π/2` (a rotation of at most π).
    ///
    /// Its time derivative relates to `short_way(x)`, not to `x`: with `y = log(-x)`,
    /// `d/dt x = -Q8(-x) ẏ`. A caller differentiating through the switched log must therefore
    /// use [`q8`](crate::q8)`(&x.short_way())` (and the sign of the short way) consistently.
    #[inline]
    pub fn switched_log(&self) -> Self {
        self.short_way().log()
    }
}
