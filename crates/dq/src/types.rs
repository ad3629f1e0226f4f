//! Fixed-size matrix and vector aliases used across the workspace (all `f64`, stack only).

use nalgebra::{SMatrix, SVector};

/// 3-vector.
pub type Vector3 = SVector<f64, 3>;
/// 4-vector (`vec4` of a quaternion: `[w, x, y, z]`).
pub type Vector4 = SVector<f64, 4>;
/// 6-vector (`vec6` of a pure dual quaternion).
pub type Vector6 = SVector<f64, 6>;
/// 7-vector (LWR4+ joint space).
pub type Vector7 = SVector<f64, 7>;
/// 8-vector (`vec8` of a dual quaternion).
pub type Vector8 = SVector<f64, 8>;
/// 3 x 3 matrix.
pub type Matrix3 = SMatrix<f64, 3, 3>;
/// 4 x 4 matrix.
pub type Matrix4 = SMatrix<f64, 4, 4>;
/// 4 x 3 matrix (`Q4`).
pub type Matrix4x3 = SMatrix<f64, 4, 3>;
/// 3 x 4 matrix.
pub type Matrix3x4 = SMatrix<f64, 3, 4>;
/// 6 x 6 matrix.
pub type Matrix6 = SMatrix<f64, 6, 6>;
/// 8 x 8 matrix (Hamilton operators of a dual quaternion).
pub type Matrix8 = SMatrix<f64, 8, 8>;
/// 8 x 6 matrix (`Q8`).
pub type Matrix8x6 = SMatrix<f64, 8, 6>;
/// 6 x 8 matrix.
pub type Matrix6x8 = SMatrix<f64, 6, 8>;

/// `[top; bottom]`: the `vec6` layout of a twist `[ω; v]` or a wrench `[τ; f]` from its halves.
#[inline]
pub fn stack6(top: &Vector3, bottom: &Vector3) -> Vector6 {
    Vector6::new(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z)
}
