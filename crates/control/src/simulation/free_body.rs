//! A free-flying rigid body whose pose is the admittance law's reference `x_r` (paper
//! Fig. 2: the body has the desired inertia, damping and stiffness, no arm).

use dq::DualQuaternion;

use crate::admittance::{Admittance, OuterStep};
use crate::error::ControlFault;
use crate::gains::Gains;
use crate::wrench::Wrench;

/// The body, its target and the path it has travelled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeBody {
    /// Pose and twist.
    pub admittance: Admittance,
    /// Desired pose.
    pub x_d: DualQuaternion,
    /// Total rotation angle travelled (rad): the sum of the angles between successive poses.
    pub rotation_travelled: f64,
    /// Total distance travelled by the body origin (m).
    pub translation_travelled: f64,
}

impl FreeBody {
    /// At rest at `x` with target `x_d`.
    pub fn new(x: DualQuaternion, x_d: DualQuaternion) -> Self {
        Self {
            admittance: Admittance::at_rest(x),
            x_d,
            rotation_travelled: 0.0,
            translation_travelled: 0.0,
        }
    }

    /// At rest at the origin with displacement `x_d^r` to the target (`x_d = x_d^r`).
    pub fn with_displacement(x_dr: DualQuaternion) -> Self {
        Self::new(DualQuaternion::ONE, x_dr)
    }

    /// Pose.
    pub fn pose(&self) -> DualQuaternion {
        self.admittance.x_r
    }

    /// One step of `dt` (s) under `wrench` (base frame).
    ///
    /// # Errors
    /// As [`Admittance::step`].
    pub fn step(
        &mut self,
        wrench: &Wrench,
        gains: &Gains,
        dt: f64,
    ) -> Result<OuterStep, ControlFault> {
        let before = self.admittance.x_r;
        let out = self.admittance.step(&self.x_d, wrench, gains, dt)?;
        let delta = before.conj() * out.x_r;
        // Angle between the two orientations, the short way (x and -x are the same pose).
        self.rotation_travelled += delta.short_way().rotation_angle();
        self.translation_travelled += (out.x_r.translation() - before.translation()).norm();
        Ok(out)
    }
}
