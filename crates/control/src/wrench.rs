//! External wrenches.

use dq::{Quaternion, Vector3, Vector6, stack6};

/// A wrench: force (N) and torque (Nm), both at the end-effector point. Which frame the
/// components are expressed in is stated where a `Wrench` is used (the controller input is
/// in the robot base frame).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force (N).
    pub force: Vector3,
    /// Torque (Nm).
    pub torque: Vector3,
}

impl Wrench {
    /// No wrench.
    pub const ZERO: Self = Self {
        force: Vector3::new(0.0, 0.0, 0.0),
        torque: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The wrench `(force, torque)`.
    pub fn new(force: Vector3, torque: Vector3) -> Self {
        Self { force, torque }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force
            .iter()
            .chain(self.torque.iter())
            .all(|x| x.is_finite())
    }

    /// The same wrench with components in the frame rotated by `r` from the current one:
    /// `r* f r` and `r* τ r` (paper eq. 14: `ς^r = r_r* ς r_r`).
    pub fn expressed_in(&self, r: &Quaternion) -> Self {
        let rt = r.rotation_matrix().transpose();
        Self {
            force: rt * self.force,
            torque: rt * self.torque,
        }
    }

    /// `I# vec6(ς) = [τ; f]`, the ordering that lines up with `ζ = [ω; v]`.
    pub fn i_sharp(&self) -> Vector6 {
        stack6(&self.torque, &self.force)
    }
}
