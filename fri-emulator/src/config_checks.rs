//! Value checks and range bounds of the emulator's configuration ([`super::EmulatorConfig`]).

/// A bad value: `(dotted key, what is required)`.
pub(super) type Bad = (&'static str, &'static str);

/// The reason for a value that is not finite.
pub(super) const FINITE: &str = "must be finite";
/// The reason for a value that is negative or not finite.
pub(super) const NONNEG: &str = "must be finite and >= 0";

pub(super) fn finite_nonneg(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite() && *v >= 0.0)
}

pub(super) fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Why `q` is not a unit quaternion (to 1e-6), if it is not.
pub(super) fn unit_quaternion(q: &[f64; 4]) -> Option<&'static str> {
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !finite(q) {
        Some(FINITE)
    } else if (norm - 1.0).abs() > 1e-6 {
        Some("must be a unit quaternion [w, x, y, z]")
    } else {
        None
    }
}

/// Longest run or scenario time, s (a week): longer values would overflow the timers.
pub const MAX_DURATION_S: f64 = 604_800.0;
/// Longest lockstep answer timeout, s.
pub const MAX_ANSWER_TIMEOUT_S: f64 = 60.0;
/// Highest servo bandwidth, Hz (the servo substeps in proportion to it).
pub const MAX_SERVO_BANDWIDTH_HZ: f64 = 1000.0;
