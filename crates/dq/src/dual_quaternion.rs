//! Dual quaternions `P + ε D` with `ε² = 0`: the type and its core operations.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};

use crate::quaternion::Quaternion;
use crate::types::{Matrix4, Matrix8, Vector3, Vector6, Vector8};

/// A dual quaternion `p + ε d`.
///
/// A unit dual quaternion `r + ε ½ t r` is a rigid pose: rotation `r`, then translation `t`
/// (metres) in the frame the pose is measured from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct DualQuaternion {
    /// Primary part `P(x)`.
    pub p: Quaternion,
    /// Dual part `D(x)`.
    pub d: Quaternion,
}

impl DualQuaternion {
    /// `0`.
    pub const ZERO: Self = Self::new(Quaternion::ZERO, Quaternion::ZERO);
    /// `1`, the identity pose.
    pub const ONE: Self = Self::new(Quaternion::ONE, Quaternion::ZERO);
    /// The dual unit `ε`.
    pub const E: Self = Self::new(Quaternion::ZERO, Quaternion::ONE);

    /// `p + ε d`.
    #[inline]
    pub const fn new(p: Quaternion, d: Quaternion) -> Self {
        Self { p, d }
    }

    /// The dual quaternion with `vec8 = v`.
    #[inline]
    pub fn from_vec8(v: &Vector8) -> Self {
        Self::new(
            Quaternion::new(v[0], v[1], v[2], v[3]),
            Quaternion::new(v[4], v[5], v[6], v[7]),
        )
    }

    /// The pure dual quaternion with `vec6 = v`: `(v0 i + v1 j + v2 k) + ε (v3 i + v4 j + v5 k)`.
    #[inline]
    pub fn from_vec6(v: &Vector6) -> Self {
        Self::new(
            Quaternion::new(0.0, v[0], v[1], v[2]),
            Quaternion::new(0.0, v[3], v[4], v[5]),
        )
    }

    /// The pose `r + ε ½ t r`: rotation `r` (a unit quaternion), then translation `t` (m).
    #[inline]
    pub fn from_rotation_translation(r: Quaternion, t: &Vector3) -> Self {
        Self::new(r, (Quaternion::pure(t) * r).scale(0.5))
    }

    /// The pure translation `1 + ε ½ t` (m).
    #[inline]
    pub fn from_translation(t: &Vector3) -> Self {
        Self::new(
            Quaternion::ONE,
            Quaternion::new(0.0, 0.5 * t[0], 0.5 * t[1], 0.5 * t[2]),
        )
    }

    /// The pure rotation `r + ε 0`.
    #[inline]
    pub fn from_rotation(r: Quaternion) -> Self {
        Self::new(r, Quaternion::ZERO)
    }

    /// `vec8 = [P.w, P.x, P.y, P.z, D.w, D.x, D.y, D.z]`.
    #[inline]
    pub fn vec8(&self) -> Vector8 {
        let (p, d) = (&self.p, &self.d);
        Vector8::from([p.w, p.x, p.y, p.z, d.w, d.x, d.y, d.z])
    }

    /// `vec6 = [P.x, P.y, P.z, D.x, D.y, D.z]` (the real parts are dropped).
    #[inline]
    pub fn vec6(&self) -> Vector6 {
        let (p, d) = (&self.p, &self.d);
        Vector6::new(p.x, p.y, p.z, d.x, d.y, d.z)
    }

    /// Primary part `P(x)`.
    #[inline]
    pub fn primary(&self) -> Quaternion {
        self.p
    }

    /// Dual part `D(x)`, as a quaternion.
    #[inline]
    pub fn dual(&self) -> Quaternion {
        self.d
    }

    /// Real part `Re(x) = P.w + ε D.w` (a dual number).
    #[inline]
    pub fn re(&self) -> Self {
        Self::new(
            Quaternion::new(self.p.w, 0.0, 0.0, 0.0),
            Quaternion::new(self.d.w, 0.0, 0.0, 0.0),
        )
    }

    /// Imaginary part `Im(x)`.
    #[inline]
    pub fn im(&self) -> Self {
        Self::new(self.p.im(), self.d.im())
    }

    /// Conjugate `x* = P* + ε D*`; for a unit dual quaternion it is the inverse.
    #[inline]
    pub fn conj(&self) -> Self {
        Self::new(self.p.conj(), self.d.conj())
    }

    /// `x♯ = P - ε D`.
    #[inline]
    pub fn sharp(&self) -> Self {
        Self::new(self.p, -self.d)
    }

    /// The rotation `r = P(x)` of a unit dual quaternion.
    #[inline]
    pub fn rotation(&self) -> Quaternion {
        self.p
    }

    /// The translation `t = 2 D P*` (m) of a unit dual quaternion, as a 3-vector.
    #[inline]
    pub fn translation(&self) -> Vector3 {
        (self.d * self.p.conj()).scale(2.0).vec3()
    }

    /// `self * s` for a real `s`.
    #[inline]
    pub fn scale(&self, s: f64) -> Self {
        Self::new(self.p.scale(s), self.d.scale(s))
    }

    /// True when every coefficient is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.p.is_finite() && self.d.is_finite()
    }

    /// Largest absolute coefficient difference to `other`.
    #[inline]
    pub fn max_abs_diff(&self, other: &Self) -> f64 {
        (self.vec8() - other.vec8()).amax()
    }

    /// Left Hamilton operator `H⁺₈(self)`: `vec8(self * b) = H⁺₈(self) vec8(b)`.
    #[inline]
    pub fn hamiplus8(&self) -> Matrix8 {
        block8(&self.p.hamiplus4(), &self.d.hamiplus4())
    }

    /// Right Hamilton operator `H⁻₈(self)`: `vec8(a * self) = H⁻₈(self) vec8(a)`.
    #[inline]
    pub fn haminus8(&self) -> Matrix8 {
        block8(&self.p.haminus4(), &self.d.haminus4())
    }
}

/// `[[hp, 0], [hd, hp]]`.
#[inline]
fn block8(hp: &Matrix4, hd: &Matrix4) -> Matrix8 {
    let mut m = Matrix8::zeros();
    m.fixed_view_mut::<4, 4>(0, 0).copy_from(hp);
    m.fixed_view_mut::<4, 4>(4, 0).copy_from(hd);
    m.fixed_view_mut::<4, 4>(4, 4).copy_from(hp);
    m
}

impl Mul for DualQuaternion {
    type Output = Self;
    /// `(a + ε a')(b + ε b') = ab + ε(ab' + a'b)`.
    #[inline]
    fn mul(self, b: Self) -> Self {
        Self::new(self.p * b.p, self.p * b.d + self.d * b.p)
    }
}

impl Mul<f64> for DualQuaternion {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        self.scale(s)
    }
}

impl Add for DualQuaternion {
    type Output = Self;
    #[inline]
    fn add(self, b: Self) -> Self {
        Self::new(self.p + b.p, self.d + b.d)
    }
}

impl AddAssign for DualQuaternion {
    #[inline]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl Sub for DualQuaternion {
    type Output = Self;
    #[inline]
    fn sub(self, b: Self) -> Self {
        Self::new(self.p - b.p, self.d - b.d)
    }
}

impl Neg for DualQuaternion {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.p, -self.d)
    }
}

impl From<Quaternion> for DualQuaternion {
    fn from(r: Quaternion) -> Self {
        Self::from_rotation(r)
    }
}
