//! Counts <-> SI conversion (`value = counts / counts_per_unit`, in the configured unit) and the
//! Mini45 defaults (docs/protocols.md, part 2).

use crate::error::{Error, Result};
use crate::units::{ForceUnit, TorqueUnit};
use crate::wrench::Wrench;

/// The active calibration of a Net F/T configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Counts per force unit (`cfgcpf`), > 0.
    pub counts_per_force: f64,
    /// Counts per torque unit (`cfgcpt`), > 0.
    pub counts_per_torque: f64,
    /// Force unit of the configuration (`scfgfu`).
    pub force_unit: ForceUnit,
    /// Torque unit of the configuration (`scfgtu`).
    pub torque_unit: TorqueUnit,
    /// Rated range `[Fx, Fy, Fz, Tx, Ty, Tz]` (`cfgmr`) in the configured units, each > 0.
    pub rated_range: [f64; 6],
}

/// Mini45 resolution `[Fx, Fy, Fz, Tx, Ty, Tz]` of SI-145-5 \[N, N·m\] (ATI's specification).
pub const MINI45_SI_145_5_RESOLUTION: [f64; 6] = [
    1.0 / 16.0,
    1.0 / 16.0,
    1.0 / 16.0,
    1.0 / 752.0,
    1.0 / 752.0,
    1.0 / 1504.0,
];

impl Calibration {
    /// Builds and validates a calibration.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the field if a counts-per-unit or a rated range is not
    /// finite and positive.
    pub fn new(
        counts_per_force: f64,
        counts_per_torque: f64,
        force_unit: ForceUnit,
        torque_unit: TorqueUnit,
        rated_range: [f64; 6],
    ) -> Result<Self> {
        let calibration = Self {
            counts_per_force,
            counts_per_torque,
            force_unit,
            torque_unit,
            rated_range,
        };
        calibration.validate()?;
        Ok(calibration)
    }

    /// Checks the invariants documented on the fields.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let positive = |value: f64| value.is_finite() && value > 0.0;
        if !positive(self.counts_per_force) {
            return Err(Error::InvalidConfig {
                field: "counts_per_force",
                reason: "must be finite and > 0",
            });
        }
        if !positive(self.counts_per_torque) {
            return Err(Error::InvalidConfig {
                field: "counts_per_torque",
                reason: "must be finite and > 0",
            });
        }
        if !self.rated_range.iter().all(|&r| positive(r)) {
            return Err(Error::InvalidConfig {
                field: "rated_range",
                reason: "every axis must be finite and > 0",
            });
        }
        Ok(())
    }

    /// Mini45 SI-145-5 in N and N·m with 1,000,000 counts per unit, the usual metric Net F/T
    /// configuration. Ranges: Fx, Fy ±145 N, Fz ±290 N, Tx, Ty, Tz ±5 N·m.
    #[must_use]
    pub const fn mini45_si_145_5() -> Self {
        Self {
            counts_per_force: 1_000_000.0,
            counts_per_torque: 1_000_000.0,
            force_unit: ForceUnit::Newton,
            torque_unit: TorqueUnit::NewtonMetre,
            rated_range: [145.0, 145.0, 290.0, 5.0, 5.0, 5.0],
        }
    }

    /// Newtons per count.
    #[must_use]
    pub fn newtons_per_count(&self) -> f64 {
        self.force_unit.to_si() / self.counts_per_force
    }

    /// Newton metres per count.
    #[must_use]
    pub fn newton_metres_per_count(&self) -> f64 {
        self.torque_unit.to_si() / self.counts_per_torque
    }

    /// Raw counts to a wrench in N and N·m (sensor frame, about the sensor origin).
    #[must_use]
    pub fn counts_to_wrench(&self, counts: &[i32; 6]) -> Wrench {
        let (fs, ts) = (self.newtons_per_count(), self.newton_metres_per_count());
        Wrench::from_array([
            f64::from(counts[0]) * fs,
            f64::from(counts[1]) * fs,
            f64::from(counts[2]) * fs,
            f64::from(counts[3]) * ts,
            f64::from(counts[4]) * ts,
            f64::from(counts[5]) * ts,
        ])
    }

    /// A wrench in N and N·m to counts, rounded to nearest and clamped to the `i32` range
    /// (the emulator side). Non-finite components give 0 (NaN) or the clamp (±inf).
    #[must_use]
    pub fn wrench_to_counts(&self, wrench: &Wrench) -> [i32; 6] {
        let (fs, ts) = (self.newtons_per_count(), self.newton_metres_per_count());
        let values = wrench.to_array();
        let mut counts = [0i32; 6];
        for (axis, count) in counts.iter_mut().enumerate() {
            let per_count = if axis < 3 { fs } else { ts };
            // `as` saturates at the i32 bounds and maps NaN to 0, which is the clamp we want.
            *count = (values[axis] / per_count).round() as i32;
        }
        counts
    }

    /// Rated range in N and N·m.
    #[must_use]
    pub fn rated_range_si(&self) -> [f64; 6] {
        let mut si = self.rated_range;
        for (axis, value) in si.iter_mut().enumerate() {
            *value *= if axis < 3 {
                self.force_unit.to_si()
            } else {
                self.torque_unit.to_si()
            };
        }
        si
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_to_si_with_a_known_calibration() {
        let calibration = Calibration::mini45_si_145_5();
        let wrench =
            calibration.counts_to_wrench(&[1_000_000, -2_500_000, 0, 1, -500_000, 250_000]);
        assert_eq!(wrench.to_array(), [1.0, -2.5, 0.0, 1e-6, -0.5, 0.25]);
    }

    #[test]
    fn non_metric_units_normalise_to_si() {
        let calibration = Calibration::new(
            1000.0,
            10.0,
            ForceUnit::PoundForce,
            TorqueUnit::NewtonMillimetre,
            [1.0; 6],
        )
        .expect("valid");
        let wrench = calibration.counts_to_wrench(&[1000, 0, 0, 10_000, 0, 0]);
        assert!((wrench.force.x - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((wrench.torque.x - 1.0).abs() < 1e-12);
        assert_eq!(calibration.rated_range_si()[3], 0.001);
    }

    #[test]
    fn wrench_to_counts_rounds_and_clamps() {
        let calibration = Calibration::mini45_si_145_5();
        let counts = calibration.wrench_to_counts(&Wrench::from_array([
            1.0000004,
            -1e9,
            1e9,
            f64::NAN,
            f64::INFINITY,
            -0.25,
        ]));
        assert_eq!(
            counts,
            [1_000_000, i32::MIN, i32::MAX, 0, i32::MAX, -250_000]
        );
    }

    #[test]
    fn invalid_values_name_the_field() {
        let base = Calibration::mini45_si_145_5();
        let bad_cpf = Calibration {
            counts_per_force: 0.0,
            ..base
        };
        assert!(matches!(
            bad_cpf.validate(),
            Err(Error::InvalidConfig {
                field: "counts_per_force",
                ..
            })
        ));
        let bad_cpt = Calibration {
            counts_per_torque: f64::NAN,
            ..base
        };
        assert!(matches!(
            bad_cpt.validate(),
            Err(Error::InvalidConfig {
                field: "counts_per_torque",
                ..
            })
        ));
        let bad_range = Calibration {
            rated_range: [1.0, 1.0, -1.0, 1.0, 1.0, 1.0],
            ..base
        };
        assert!(matches!(
            bad_range.validate(),
            Err(Error::InvalidConfig {
                field: "rated_range",
                ..
            })
        ));
    }
}
