//! Poses and derivative checks shared by the integration tests.
#![allow(dead_code, unreachable_pub)]

use dq::{DualQuaternion, Quaternion, Vector3};

/// The pose rotated by `angle` (rad) about `axis` (normalised here), then translated by
/// `translation` (m).
pub fn pose(axis: [f64; 3], angle: f64, translation: [f64; 3]) -> DualQuaternion {
    let axis = Vector3::from(axis).normalize();
    DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&axis, angle),
        &Vector3::from(translation),
    )
}

/// A start and a target 0.3 m and about 1.2 rad apart, away from the identity.
pub fn start_and_target() -> (DualQuaternion, DualQuaternion) {
    (
        pose([0.3, -0.5, 0.8], 0.7, [0.5, -0.1, 0.6]),
        pose([-0.2, 0.9, 0.1], 1.9, [0.3, 0.1, 0.45]),
    )
}

/// `(b - a) / h` coefficient-wise.
pub fn difference(a: &DualQuaternion, b: &DualQuaternion, h: f64) -> DualQuaternion {
    (*b - *a).scale(1.0 / h)
}

/// Largest coefficient of `a - b` relative to `scale` (at least 1e-3, so tiny derivatives
/// are compared absolutely).
pub fn relative_error(a: &DualQuaternion, b: &DualQuaternion, scale: f64) -> f64 {
    a.max_abs_diff(b) / scale.max(1e-3)
}

/// Largest absolute coefficient.
pub fn magnitude(x: &DualQuaternion) -> f64 {
    x.vec8().amax()
}
