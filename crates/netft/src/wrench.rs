//! Force/torque pair in SI units.

use dq::types::{Vector3, Vector6};

/// A wrench: force \[N\] and torque \[N·m\]. The frame and the torque reference point are given
/// by whoever produces it (see [`WrenchConditioner`](crate::WrenchConditioner)).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force \[N\].
    pub force: Vector3,
    /// Torque \[N·m\].
    pub torque: Vector3,
}

impl Wrench {
    /// The zero wrench.
    #[must_use]
    pub fn zero() -> Self {
        Self::default()
    }

    /// From `[Fx, Fy, Fz, Tx, Ty, Tz]`.
    #[must_use]
    pub fn from_array(values: [f64; 6]) -> Self {
        Self {
            force: Vector3::new(values[0], values[1], values[2]),
            torque: Vector3::new(values[3], values[4], values[5]),
        }
    }

    /// As `[Fx, Fy, Fz, Tx, Ty, Tz]`.
    #[must_use]
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.force.x,
            self.force.y,
            self.force.z,
            self.torque.x,
            self.torque.y,
            self.torque.z,
        ]
    }

    /// As a 6-vector `[f; τ]`.
    #[must_use]
    pub fn to_vector6(&self) -> Vector6 {
        Vector6::from(self.to_array())
    }

    /// Whether all six components are finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|v| v.is_finite())
    }
}

impl core::ops::Add for Wrench {
    type Output = Self;
    fn add(self, rhs: Self) -> Self {
        Self {
            force: self.force + rhs.force,
            torque: self.torque + rhs.torque,
        }
    }
}

impl core::ops::Sub for Wrench {
    type Output = Self;
    fn sub(self, rhs: Self) -> Self {
        Self {
            force: self.force - rhs.force,
            torque: self.torque - rhs.torque,
        }
    }
}

impl core::ops::Mul<f64> for Wrench {
    type Output = Self;
    fn mul(self, rhs: f64) -> Self {
        Self {
            force: self.force * rhs,
            torque: self.torque * rhs,
        }
    }
}
