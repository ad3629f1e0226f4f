//! Value checks and range bounds of the emulator's configuration ([`super::EmulatorConfig`]).

use crate::error::{ConfigError, invalid};

pub(super) fn finite_nonneg(key: &'static str, values: &[f64]) -> Result<(), ConfigError> {
    if values.iter().all(|v| v.is_finite() && *v >= 0.0) {
        Ok(())
    } else {
        Err(invalid(key, "must be finite and >= 0"))
    }
}

pub(super) fn finite(key: &'static str, values: &[f64]) -> Result<(), ConfigError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(invalid(key, "must be finite"))
    }
}

pub(super) fn unit_quaternion(key: &'static str, q: &[f64; 4]) -> Result<(), ConfigError> {
    finite(key, q)?;
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > 1e-6 {
        return Err(invalid(key, "must be a unit quaternion [w, x, y, z]"));
    }
    Ok(())
}

/// Longest run or scenario time, s (a week): longer values would overflow the timers.
pub const MAX_DURATION_S: f64 = 604_800.0;
/// Longest lockstep answer timeout, s.
pub const MAX_ANSWER_TIMEOUT_S: f64 = 60.0;
/// Highest servo bandwidth, Hz (the servo substeps in proportion to it).
pub const MAX_SERVO_BANDWIDTH_HZ: f64 = 1000.0;
