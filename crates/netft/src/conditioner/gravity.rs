//! Tool gravity load and the sensor mounting (frame change).

use dq::types::{Matrix3, Vector3};
use nalgebra::Rotation3;

use crate::wrench::Wrench;

/// Standard gravity in a base frame whose z axis points up \[m/s²\].
pub const GRAVITY_Z_UP: [f64; 3] = [0.0, 0.0, -9.81];

/// The tool mounted on the sensor (everything beyond the sensing frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolLoad {
    /// Mass \[kg\], >= 0 (0 disables gravity compensation).
    pub mass: f64,
    /// Centre of mass in the sensor frame S \[m\].
    pub centre_of_mass: Vector3,
}

impl ToolLoad {
    /// No tool.
    #[must_use]
    pub fn none() -> Self {
        Self {
            mass: 0.0,
            centre_of_mass: Vector3::zeros(),
        }
    }

    /// The wrench the tool's weight exerts on the sensor, in S about S's origin:
    /// `F = m·R_BSᵀ·g_B`, `τ = c × F`.
    ///
    /// # Arguments
    /// * `sensor_in_base` — `R_BS`, the sensor axes expressed in the base frame B.
    /// * `gravity_in_base` — `g_B` \[m/s²\].
    #[must_use]
    pub fn gravity_wrench(&self, sensor_in_base: &Matrix3, gravity_in_base: &Vector3) -> Wrench {
        let force = sensor_in_base.tr_mul(gravity_in_base) * self.mass;
        Wrench {
            force,
            torque: self.centre_of_mass.cross(&force),
        }
    }
}

/// Where the sensor sits on the tool frame T (the point and axes the output is given in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorMount {
    /// `R_TS`: the sensor axes expressed in T.
    pub rotation: Rotation3<f64>,
    /// `p_TS`: the sensor origin in T \[m\].
    pub translation: Vector3,
}

impl SensorMount {
    /// Sensor frame and tool frame coincide.
    #[must_use]
    pub fn identity() -> Self {
        Self {
            rotation: Rotation3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The wrench adjoint: a wrench in S about S's origin to T about T's origin,
    /// `f_T = R_TS·f_S`, `τ_T = R_TS·τ_S + p_TS × f_T`.
    #[must_use]
    pub fn sensor_to_tool(&self, in_sensor: &Wrench) -> Wrench {
        let force = self.rotation * in_sensor.force;
        Wrench {
            force,
            torque: self.rotation * in_sensor.torque + self.translation.cross(&force),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lever_arm_moves_torque() {
        // Sensor 0.1 m along T's z, rotated 90° about z. A force of 10 N along S's x is 10 N
        // along T's y; at T's origin it adds p × f = (0, 0, 0.1) × (0, 10, 0) = (-1, 0, 0) N·m.
        let mount = SensorMount {
            rotation: Rotation3::from_axis_angle(&Vector3::z_axis(), core::f64::consts::FRAC_PI_2),
            translation: Vector3::new(0.0, 0.0, 0.1),
        };
        let out = mount.sensor_to_tool(&Wrench::from_array([10.0, 0.0, 0.0, 0.0, 0.0, 0.5]));
        let expected = [0.0, 10.0, 0.0, -1.0, 0.0, 0.5];
        for (got, want) in out.to_array().iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{out:?}");
        }
    }

    #[test]
    fn gravity_of_a_tool_with_offset_centre_of_mass() {
        let tool = ToolLoad {
            mass: 0.5,
            centre_of_mass: Vector3::new(0.02, 0.0, 0.05),
        };
        let gravity = Vector3::from(GRAVITY_Z_UP);
        let upright = tool.gravity_wrench(&Matrix3::identity(), &gravity);
        assert!((upright.force - Vector3::new(0.0, 0.0, -4.905)).norm() < 1e-12);
        // τ = c × F = (0.02, 0, 0.05) × (0, 0, -4.905) = (0, 0.0981, 0).
        assert!((upright.torque - Vector3::new(0.0, 0.0981, 0.0)).norm() < 1e-12);
    }
}
