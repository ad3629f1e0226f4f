//! Hamilton quaternions `w + x i + y j + z k` with `i² = j² = k² = ijk = -1`.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};

use crate::scalar::{SINC_SERIES_BELOW, norm3, sinc};
use crate::types::{Matrix3, Matrix4, Vector3, Vector4};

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

/// Rotation angle, axis and log of unit quaternions (DQ Robotics' conventions, atan2-based).
impl Quaternion {
    /// Rotation angle `φ = 2 atan2(‖Im r‖, Re r)` (rad) of a unit quaternion, in `[0, 2π]`.
    ///
    /// Same range as DQ Robotics' `2 acos(Re r)` (a negative real part gives `φ > π`), but
    /// accurate for tiny angles and near `2π`, where acos is ill-conditioned.
    #[inline]
    pub fn rotation_angle(&self) -> f64 {
        2.0 * self.im_norm_robust().atan2(self.w)
    }

    /// Unit rotation axis `n = Im r / ‖Im r‖` of a unit quaternion; `k` when `Im r = 0`
    /// (angle 0 or 2π), DQ Robotics' convention for angle 0.
    ///
    /// Dividing by `‖Im r‖` instead of DQ Robotics' `sin(φ/2)` keeps it accurate near angle
    /// 0 and 2π.
    #[inline]
    pub fn rotation_axis(&self) -> Vector3 {
        let s = self.im_norm_robust();
        if s == 0.0 {
            return Vector3::new(0.0, 0.0, 1.0);
        }
        Vector3::new(self.x / s, self.y / s, self.z / s)
    }

    /// Logarithm of a unit quaternion, the pure quaternion `(φ/2) n` (paper §II-A).
    ///
    /// `φ` and `n` are [`rotation_angle`](Self::rotation_angle) and
    /// [`rotation_axis`](Self::rotation_axis), so `‖log r‖ ∈ [0, π]` and `log(-1) = π k`
    /// (DQ Robotics returns 0 there, which does not satisfy `exp(log(-1)) = -1`).
    /// The input is not checked for unit norm.
    #[inline]
    pub fn log(&self) -> Self {
        let s = self.im_norm_robust();
        if s == 0.0 {
            return self.log_of_real();
        }
        // atan2(s, w) / s is accurate for every s > 0, so no small-angle branch is needed.
        let f = s.atan2(self.w) / s;
        Self::new(0.0, self.x * f, self.y * f, self.z * f)
    }

    /// `log` when the imaginary part is exactly zero: 0 for `+1`, `π k` for `-1`.
    #[cold]
    fn log_of_real(&self) -> Self {
        if self.w < 0.0 {
            Self::new(0.0, 0.0, 0.0, core::f64::consts::PI)
        } else {
            // `0 * w` keeps a NaN real part visible in the result.
            Self::new(0.0, 0.0, 0.0, 0.0 * self.w)
        }
    }

    /// Exponential of a pure quaternion `v`: `cos‖v‖ + (sin‖v‖ / ‖v‖) v` (the real part of
    /// `self` is ignored). The inverse of [`log`](Self::log) for `‖v‖ < π`.
    #[inline]
    pub fn exp(&self) -> Self {
        let h = self.im_norm_robust();
        let (sin_h, c) = h.sin_cos();
        // One sin_cos call; the series only where sin(h)/h would divide by (almost) zero.
        let sin_over_h = if h < SINC_SERIES_BELOW {
            sinc(h)
        } else {
            sin_h / h
        };
        Self::new(
            c,
            self.x * sin_over_h,
            self.y * sin_over_h,
            self.z * sin_over_h,
        )
    }

    /// Rotation matrix `R` with `R v = vec3(r v r*)` for every 3-vector `v`. For a unit
    /// quaternion it is orthonormal; otherwise it is scaled by `‖r‖²` (no normalisation).
    #[inline]
    pub fn rotation_matrix(&self) -> Matrix3 {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        let (ww, xx, yy, zz) = (w * w, x * x, y * y, z * z);
        let (xy, xz, yz, wx, wy, wz) = (x * y, x * z, y * z, w * x, w * y, w * z);
        Matrix3::new(
            ww + xx - yy - zz,
            2.0 * (xy - wz),
            2.0 * (xz + wy),
            2.0 * (xy + wz),
            ww - xx + yy - zz,
            2.0 * (yz - wx),
            2.0 * (xz - wy),
            2.0 * (yz + wx),
            ww - xx - yy + zz,
        )
    }

    /// `‖Im r‖`, computed without underflow for tiny imaginary parts.
    #[inline]
    pub(crate) fn im_norm_robust(&self) -> f64 {
        norm3(self.x, self.y, self.z)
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
