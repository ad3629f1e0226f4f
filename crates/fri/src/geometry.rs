//! FRI's geometric layouts (from the comments of `friComm.h`; docs/protocols.md, "Datagrams").
//!
//! - A frame is 12 floats, the homogeneous matrix row by row without its `0 0 0 1` row:
//!   `[r00 r01 r02 x  r10 r11 r12 y  r20 r21 r22 z]`, translation in m.
//! - Rotational parts of wrenches, stiffness/damping vectors and Jacobian rows come in the order
//!   Z, Y, X (KUKA's A, B, C). The `*_xyz` helpers swap element/row 3 with 5 to give the usual
//!   `[linear; angular x y z]`; the swap is its own inverse.
//! - The 6x7 Jacobian and 7x7 mass matrix are row-major.

use nalgebra::{Matrix3, Matrix4, SMatrix, Vector3};

/// The identity frame (no rotation, zero translation).
pub const IDENTITY_FRAME: [f32; 12] = [
    1.0, 0.0, 0.0, 0.0, //
    0.0, 1.0, 0.0, 0.0, //
    0.0, 0.0, 1.0, 0.0,
];

/// Frame -> homogeneous 4x4 matrix.
pub fn frame_to_matrix4(frame: &[f32; 12]) -> Matrix4<f64> {
    Matrix4::from_fn(|r, c| {
        if r < 3 {
            f64::from(frame[4 * r + c])
        } else if c == 3 {
            1.0
        } else {
            0.0
        }
    })
}

/// Homogeneous 4x4 matrix -> frame (the bottom row is dropped, not checked).
pub fn matrix4_to_frame(m: &Matrix4<f64>) -> [f32; 12] {
    core::array::from_fn(|i| m[(i / 4, i % 4)] as f32)
}

/// Rotation part of a frame.
pub fn frame_rotation(frame: &[f32; 12]) -> Matrix3<f64> {
    Matrix3::from_fn(|r, c| f64::from(frame[4 * r + c]))
}

/// Translation part of a frame, m.
pub fn frame_translation(frame: &[f32; 12]) -> Vector3<f64> {
    Vector3::new(
        f64::from(frame[3]),
        f64::from(frame[7]),
        f64::from(frame[11]),
    )
}

/// Builds a frame from a rotation and a translation (m).
pub fn frame_from_parts(rotation: &Matrix3<f64>, translation: &Vector3<f64>) -> [f32; 12] {
    core::array::from_fn(|i| {
        let (r, c) = (i / 4, i % 4);
        if c == 3 {
            translation[r] as f32
        } else {
            rotation[(r, c)] as f32
        }
    })
}

/// True when every element is finite and the rotation is orthonormal with determinant +1 to
/// within `tolerance` (max abs error of `RᵀR - I` and of `det R - 1`). f32 frames from the KRC
/// need a tolerance of about 1e-5. This is the check behind the KRC's "cmd.cartPos not properly
/// initialized" error.
pub fn frame_is_rigid(frame: &[f32; 12], tolerance: f64) -> bool {
    if frame.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let r = frame_rotation(frame);
    let orthonormality = (r.transpose() * r - Matrix3::identity()).amax();
    orthonormality <= tolerance && (r.determinant() - 1.0).abs() <= tolerance
}

/// `[.., .., .., Z, Y, X]` (FRI order) -> `[.., .., .., X, Y, Z]` as f64.
pub fn zyx_to_xyz(v: &[f32; 6]) -> [f64; 6] {
    [v[0], v[1], v[2], v[5], v[4], v[3]].map(f64::from)
}

/// `[.., .., .., X, Y, Z]` -> FRI order `[.., .., .., Z, Y, X]` as f32 (for commands and the emulator).
pub fn xyz_to_zyx(v: &[f64; 6]) -> [f32; 6] {
    [v[0], v[1], v[2], v[5], v[4], v[3]].map(|x| x as f32)
}

/// `data.jacobian` as it is on the wire: rows X, Y, Z, RZ, RY, RX.
pub fn jacobian_wire_rows(jacobian: &[f32; 42]) -> SMatrix<f64, 6, 7> {
    SMatrix::from_fn(|r, c| f64::from(jacobian[7 * r + c]))
}

/// `data.jacobian` with rows reordered to `[vx, vy, vz, wx, wy, wz]` (task frame).
pub fn jacobian_xyz(jacobian: &[f32; 42]) -> SMatrix<f64, 6, 7> {
    const ROW: [usize; 6] = [0, 1, 2, 5, 4, 3];
    SMatrix::from_fn(|r, c| f64::from(jacobian[7 * ROW[r] + c]))
}

/// Inverse of [`jacobian_xyz`]: `[v; w]` rows -> wire layout (for the emulator).
pub fn jacobian_xyz_to_wire(j: &SMatrix<f64, 6, 7>) -> [f32; 42] {
    const ROW: [usize; 6] = [0, 1, 2, 5, 4, 3];
    core::array::from_fn(|i| j[(ROW[i / 7], i % 7)] as f32)
}

/// `data.massMatrix` as a matrix.
pub fn mass_matrix(m: &[f32; 49]) -> SMatrix<f64, 7, 7> {
    SMatrix::from_fn(|r, c| f64::from(m[7 * r + c]))
}

/// A 7x7 matrix -> `data.massMatrix` layout (for the emulator).
pub fn mass_matrix_to_wire(m: &SMatrix<f64, 7, 7>) -> [f32; 49] {
    core::array::from_fn(|i| m[(i / 7, i % 7)] as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_layout_is_row_major_with_translation_last() {
        let f: [f32; 12] = core::array::from_fn(|i| i as f32);
        let m = frame_to_matrix4(&f);
        assert_eq!(m[(0, 1)], 1.0);
        assert_eq!(m[(1, 0)], 4.0);
        assert_eq!(m[(2, 3)], 11.0);
        assert_eq!(m[(3, 3)], 1.0);
        assert_eq!(m[(3, 0)], 0.0);
        assert_eq!(frame_translation(&f), Vector3::new(3.0, 7.0, 11.0));
        assert_eq!(frame_rotation(&f)[(2, 1)], 9.0);
        assert_eq!(matrix4_to_frame(&m), f);
        assert_eq!(
            frame_from_parts(&frame_rotation(&f), &frame_translation(&f)),
            f
        );
    }

    #[test]
    fn rigid_check() {
        assert!(frame_is_rigid(&IDENTITY_FRAME, 1e-6));
        // 90 deg about z.
        let rz = [0.0, -1.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.2, 0.0, 0.0, 1.0, 0.3];
        assert!(frame_is_rigid(&rz, 1e-6));
        let mut mirrored = IDENTITY_FRAME;
        mirrored[10] = -1.0;
        assert!(!frame_is_rigid(&mirrored, 1e-3));
        assert!(!frame_is_rigid(&[0.0; 12], 1e-3));
        let mut nan = IDENTITY_FRAME;
        nan[3] = f32::NAN;
        assert!(!frame_is_rigid(&nan, 1e-3));
    }

    #[test]
    fn zyx_swaps_rotational_part_only() {
        let wire = [1.0, 2.0, 3.0, 30.0, 20.0, 10.0]; // Fx Fy Fz Tz Ty Tx
        assert_eq!(zyx_to_xyz(&wire), [1.0, 2.0, 3.0, 10.0, 20.0, 30.0]);
        assert_eq!(xyz_to_zyx(&zyx_to_xyz(&wire)), wire);
    }

    #[test]
    fn jacobian_rows() {
        let j: [f32; 42] = core::array::from_fn(|i| i as f32);
        let raw = jacobian_wire_rows(&j);
        let xyz = jacobian_xyz(&j);
        for c in 0..7 {
            assert_eq!(raw[(3, c)], (21 + c) as f64); // RZ row on the wire
            assert_eq!(xyz[(5, c)], raw[(3, c)]); // becomes wz
            assert_eq!(xyz[(3, c)], raw[(5, c)]); // RX becomes wx
            assert_eq!(xyz[(4, c)], raw[(4, c)]);
            assert_eq!(xyz[(0, c)], raw[(0, c)]);
        }
        assert_eq!(jacobian_xyz_to_wire(&xyz), j);
        let m: [f32; 49] = core::array::from_fn(|i| i as f32);
        assert_eq!(mass_matrix(&m)[(1, 2)], 9.0);
        assert_eq!(mass_matrix_to_wire(&mass_matrix(&m)), m);
    }
}
