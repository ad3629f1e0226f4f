//! Hamilton quaternions `w + x i + y j + z k` with `i² = j² = k² = ijk = -1`.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};

use crate::types::{Matrix4, Vector3, Vector4};

/// A Hamilton quaternion, scalar first.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct Quaternion {
    /// Real (scalar) part.
    pub w: f64,
    /// Coefficient of `i`.
    pub x: f64,
    /// Coefficient of `j`.
    pub y: f64,
    /// Coefficient of `k`.
    pub z: f64,
}

impl Quaternion {
    /// `0`.
    pub const ZERO: Self = Self::new(0.0, 0.0, 0.0, 0.0);
    /// `1`.
    pub const ONE: Self = Self::new(1.0, 0.0, 0.0, 0.0);
    /// `i`.
    pub const I: Self = Self::new(0.0, 1.0, 0.0, 0.0);
    /// `j`.
    pub const J: Self = Self::new(0.0, 0.0, 1.0, 0.0);
    /// `k`.
    pub const K: Self = Self::new(0.0, 0.0, 0.0, 1.0);

    /// `w + x i + y j + z k`.
    #[inline]
    pub const fn new(w: f64, x: f64, y: f64, z: f64) -> Self {
        Self { w, x, y, z }
    }

    /// The pure quaternion `v.x i + v.y j + v.z k`.
    #[inline]
    pub fn pure(v: &Vector3) -> Self {
        Self::new(0.0, v[0], v[1], v[2])
    }

    /// The quaternion with `vec4 = v`.
    #[inline]
    pub fn from_vec4(v: &Vector4) -> Self {
        Self::new(v[0], v[1], v[2], v[3])
    }

    /// The unit quaternion of a rotation by `angle` (rad) about the unit `axis`:
    /// `cos(angle/2) + n sin(angle/2)`.
    #[inline]
    pub fn from_axis_angle(axis: &Vector3, angle: f64) -> Self {
        let (s, c) = (0.5 * angle).sin_cos();
        Self::new(c, s * axis[0], s * axis[1], s * axis[2])
    }

    /// `vec4 = [w, x, y, z]`.
    #[inline]
    pub fn vec4(&self) -> Vector4 {
        Vector4::new(self.w, self.x, self.y, self.z)
    }

    /// `vec3 = [x, y, z]`, the imaginary part.
    #[inline]
    pub fn vec3(&self) -> Vector3 {
        Vector3::new(self.x, self.y, self.z)
    }

    /// Real part `w`.
    #[inline]
    pub fn re(&self) -> f64 {
        self.w
    }

    /// Imaginary part `x i + y j + z k`.
    #[inline]
    pub fn im(&self) -> Self {
        Self::new(0.0, self.x, self.y, self.z)
    }

    /// Conjugate `w - x i - y j - z k`.
    #[inline]
    pub fn conj(&self) -> Self {
        Self::new(self.w, -self.x, -self.y, -self.z)
    }

    /// Four-vector dot product.
    #[inline]
    pub fn dot(&self, o: &Self) -> f64 {
        self.w * o.w + self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Squared Euclidean norm of `vec4`.
    #[inline]
    pub fn norm_squared(&self) -> f64 {
        self.dot(self)
    }

    /// Euclidean norm of `vec4`.
    #[inline]
    pub fn norm(&self) -> f64 {
        self.norm_squared().sqrt()
    }

    /// Euclidean norm of the imaginary part.
    #[inline]
    pub fn im_norm(&self) -> f64 {
        (self.x * self.x + self.y * self.y + self.z * self.z).sqrt()
    }

    /// `self * s` for a real `s`.
    #[inline]
    pub fn scale(&self, s: f64) -> Self {
        Self::new(self.w * s, self.x * s, self.y * s, self.z * s)
    }

    /// True when every coefficient is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.w.is_finite() && self.x.is_finite() && self.y.is_finite() && self.z.is_finite()
    }

    /// Left Hamilton operator `H⁺₄(self)`: `vec4(self * b) = H⁺₄(self) vec4(b)`.
    #[inline]
    pub fn hamiplus4(&self) -> Matrix4 {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        Matrix4::new(w, -x, -y, -z, x, w, -z, y, y, z, w, -x, z, -y, x, w)
    }

    /// Right Hamilton operator `H⁻₄(self)`: `vec4(a * self) = H⁻₄(self) vec4(a)`.
    #[inline]
    pub fn haminus4(&self) -> Matrix4 {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        Matrix4::new(w, -x, -y, -z, x, w, z, -y, y, -z, w, x, z, y, -x, w)
    }
}

impl Mul for Quaternion {
    type Output = Self;
    /// Hamilton product.
    #[inline]
    fn mul(self, b: Self) -> Self {
        let a = self;
        Self::new(
            a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
        )
    }
}

impl Mul<f64> for Quaternion {
    type Output = Self;
    #[inline]
    fn mul(self, s: f64) -> Self {
        self.scale(s)
    }
}

impl Add for Quaternion {
    type Output = Self;
    #[inline]
    fn add(self, b: Self) -> Self {
        Self::new(self.w + b.w, self.x + b.x, self.y + b.y, self.z + b.z)
    }
}

impl AddAssign for Quaternion {
    #[inline]
    fn add_assign(&mut self, b: Self) {
        *self = *self + b;
    }
}

impl Sub for Quaternion {
    type Output = Self;
    #[inline]
    fn sub(self, b: Self) -> Self {
        Self::new(self.w - b.w, self.x - b.x, self.y - b.y, self.z - b.z)
    }
}

impl Neg for Quaternion {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        Self::new(-self.w, -self.x, -self.y, -self.z)
    }
}
