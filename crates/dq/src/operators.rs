//! Constant matrices and small matrix operators of DQ Robotics and the paper.

use crate::types::{Matrix3, Matrix3x4, Matrix4, Matrix8, Vector3};

/// `C4 = diag(1, -1, -1, -1)`: `vec4(r*) = C4 vec4(r)`.
#[inline]
pub fn c4() -> Matrix4 {
    Matrix4::from_diagonal(&crate::types::Vector4::new(1.0, -1.0, -1.0, -1.0))
}

/// `C8 = diag(1, -1, -1, -1, 1, -1, -1, -1)`: `vec8(x*) = C8 vec8(x)` (used in paper eq. 18).
#[inline]
pub fn c8() -> Matrix8 {
    Matrix8::from_diagonal(&crate::types::Vector8::from([
        1.0, -1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0,
    ]))
}

/// The cross-product (skew-symmetric) matrix `S(v)`, with `S(v) w = v × w` (paper eq. 10).
#[inline]
pub fn cross_matrix(v: &Vector3) -> Matrix3 {
    Matrix3::new(0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0)
}

/// `Ī = [0₃ₓ₁ I₃]` of paper eq. 3: `Ī vec4(q) = vec3(q)`.
#[inline]
pub fn i_bar() -> Matrix3x4 {
    Matrix3x4::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_matrix_is_the_cross_product() {
        let v = Vector3::new(0.3, -1.2, 2.5);
        let w = Vector3::new(-0.7, 0.4, 1.1);
        assert!((cross_matrix(&v) * w - v.cross(&w)).amax() < 1e-15);
    }

    #[test]
    fn c8_conjugates() {
        let x = crate::DualQuaternion::from_vec8(&crate::types::Vector8::from([
            1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0,
        ]));
        assert_eq!(c8() * x.vec8(), x.conj().vec8());
        assert_eq!(c4() * x.p.vec4(), x.p.conj().vec4());
        assert_eq!(i_bar() * x.p.vec4(), x.p.vec3());
    }
}
