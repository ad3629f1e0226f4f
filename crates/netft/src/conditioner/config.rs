//! Conditioner configuration and faults.

use dq::types::Vector3;

use crate::calibration::Calibration;
use crate::conditioner::gravity::{GRAVITY_Z_UP, SensorMount, ToolLoad};
use crate::error::{Error, Result};

/// One of the six wrench axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Force x.
    Fx,
    /// Force y.
    Fy,
    /// Force z.
    Fz,
    /// Torque x.
    Tx,
    /// Torque y.
    Ty,
    /// Torque z.
    Tz,
}

impl Axis {
    /// All axes in wire order.
    pub const ALL: [Self; 6] = [Self::Fx, Self::Fy, Self::Fz, Self::Tx, Self::Ty, Self::Tz];
}

impl core::fmt::Display for Axis {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(self, f)
    }
}

/// How the deadband treats values inside it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DeadbandMode {
    /// `|x| <= d` gives 0, outside `x - sign(x)·d`: continuous, so leaving the band does not
    /// step the controller's input by `d`. The default.
    Shrink,
    /// `|x| <= d` gives 0, outside unchanged (netft_utils `applyThreshold`).
    Zero,
}

/// Per-axis deadband applied last, in the output frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadband {
    /// Half-widths `[Fx, Fy, Fz (N), Tx, Ty, Tz (N·m)]`, each >= 0.
    pub thresholds: [f64; 6],
    /// Inside/outside behaviour.
    pub mode: DeadbandMode,
}

impl Deadband {
    /// The same threshold on every force axis \[N\] and every torque axis \[N·m\].
    #[must_use]
    pub const fn uniform(force: f64, torque: f64, mode: DeadbandMode) -> Self {
        Self {
            thresholds: [force, force, force, torque, torque, torque],
            mode,
        }
    }

    /// Applies the deadband to one value of `axis`.
    #[must_use]
    pub fn apply(&self, axis: usize, value: f64) -> f64 {
        let width = self.thresholds[axis];
        if value.abs() <= width {
            0.0
        } else {
            match self.mode {
                DeadbandMode::Shrink => value - width.copysign(value),
                DeadbandMode::Zero => value,
            }
        }
    }
}

/// Everything the conditioner needs, set at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConditionerConfig {
    /// Counts per unit, units and rated ranges (from `netftapi2.xml`).
    pub calibration: Calibration,
    /// Tool beyond the sensor; mass 0 disables gravity compensation.
    pub tool: ToolLoad,
    /// Gravity in the base frame B \[m/s²\] (default `(0, 0, −9.81)`).
    pub gravity_in_base: Vector3,
    /// Sensor pose in the output (tool/flange) frame T.
    pub mount: SensorMount,
    /// Low-pass cutoff \[Hz\]; `None` disables the filter.
    pub low_pass_cutoff_hz: Option<f64>,
    /// Deadband; `None` disables it.
    pub deadband: Option<Deadband>,
    /// Fault when any raw axis exceeds `over_range_ratio × rated range` (> 0; 1.0 = at the
    /// rated range).
    pub over_range_ratio: f64,
    /// Fault after this many consecutive cycles without a new sample (>= 1).
    pub stale_after_cycles: u32,
}

impl ConditionerConfig {
    /// Defaults around `calibration`: no tool, z-up gravity, identity mount, no filter, no
    /// deadband, over-range at 1.0 × rated, stale after 3 cycles.
    #[must_use]
    pub fn new(calibration: Calibration) -> Self {
        Self {
            calibration,
            tool: ToolLoad::none(),
            gravity_in_base: Vector3::from(GRAVITY_Z_UP),
            mount: SensorMount::identity(),
            low_pass_cutoff_hz: None,
            deadband: None,
            over_range_ratio: 1.0,
            stale_after_cycles: 3,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        let invalid = |field, reason| Err(Error::InvalidConfig { field, reason });
        self.calibration.validate()?;
        if !(self.tool.mass.is_finite() && self.tool.mass >= 0.0) {
            return invalid("tool.mass", "must be finite and >= 0");
        }
        if !self.tool.centre_of_mass.iter().all(|v| v.is_finite()) {
            return invalid("tool.centre_of_mass", "must be finite");
        }
        if !self.gravity_in_base.iter().all(|v| v.is_finite()) {
            return invalid("gravity_in_base", "must be finite");
        }
        let r = self.mount.rotation.matrix();
        if !r.iter().all(|v| v.is_finite())
            || (r.transpose() * r - dq::types::Matrix3::identity()).norm() > 1e-6
        {
            return invalid("mount.rotation", "must be a finite rotation matrix");
        }
        if !self.mount.translation.iter().all(|v| v.is_finite()) {
            return invalid("mount.translation", "must be finite");
        }
        if let Some(cutoff) = self.low_pass_cutoff_hz
            && !(cutoff.is_finite() && cutoff > 0.0)
        {
            return invalid("low_pass_cutoff_hz", "must be finite and > 0");
        }
        if let Some(deadband) = &self.deadband
            && !deadband
                .thresholds
                .iter()
                .all(|t| t.is_finite() && *t >= 0.0)
        {
            return invalid("deadband.thresholds", "must be finite and >= 0");
        }
        if !(self.over_range_ratio.is_finite() && self.over_range_ratio > 0.0) {
            return invalid("over_range_ratio", "must be finite and > 0");
        }
        if self.stale_after_cycles == 0 {
            return invalid("stale_after_cycles", "must be >= 1");
        }
        Ok(())
    }
}

/// Why a conditioner step produced no wrench. `Copy`; every variant except [`NoSample`]
/// latches until [`WrenchConditioner::clear_fault`](crate::WrenchConditioner::clear_fault).
///
/// [`NoSample`]: ConditionFault::NoSample
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConditionFault {
    /// No sample has been received yet (not latched).
    #[error("no F/T sample received yet")]
    NoSample,
    /// No new sample for `cycles` consecutive steps.
    #[error("F/T data stale: no new sample for {cycles} cycles")]
    Stale {
        /// Consecutive cycles without a new sample.
        cycles: u32,
    },
    /// The status word reports transducer saturation or an A/D error.
    #[error("F/T sensor saturated (status {status:#010x})")]
    Saturated {
        /// The status word.
        status: u32,
    },
    /// The status word reports an error other than saturation.
    #[error("F/T device error (status {status:#010x})")]
    DeviceError {
        /// The status word.
        status: u32,
    },
    /// A raw axis beyond `over_range_ratio × rated range`.
    #[error("F/T {axis} over range: {value} beyond {limit} (N or N·m)")]
    OverRange {
        /// The axis.
        axis: Axis,
        /// Its raw value in the sensor frame \[N or N·m\].
        value: f64,
        /// The limit it crossed \[N or N·m\].
        limit: f64,
    },
    /// `dt` is not finite and positive, or puts the filter cutoff at or above Nyquist.
    #[error("bad sample time {dt} s for the conditioner")]
    BadSampleTime {
        /// The `dt` passed.
        dt: f64,
    },
    /// The output is not finite (non-finite orientation input).
    #[error("conditioned wrench is not finite")]
    NonFinite,
}
