//! Section IV-A, Fig. 2: a free-flying rigid body pulled by ACLog towards a pose whose dual
//! quaternion is closer to −1 than to 1, with and without the switching of eq. 17.
//!
//! The body starts at the identity, at rest; `x_d = x_d^r`. Without eq. 17 the log of
//! `x_d^r` has a rotation angle near 2π, so the body turns almost a full turn (unwinding);
//! with it the body takes the short way.

use dq::{DualQuaternion, Quaternion};
use serde::Serialize;

use super::ExperimentError;
use super::runs::{self, FreeBodyRun, Setup};

/// The two cases of Fig. 2: (name, description, x_d^r).
pub fn cases() -> [(&'static str, &'static str, DualQuaternion); 2] {
    let half = std::f64::consts::PI + 0.1;
    let rotation = DualQuaternion::from_rotation(Quaternion::new(half.cos(), 0.0, 0.0, half.sin()));
    // −1 − ε ½ 0.3 î: the identity rotation (as −1) and a translation of 0.3 m along x.
    let translation = DualQuaternion::new(-Quaternion::ONE, Quaternion::new(0.0, -0.15, 0.0, 0.0));
    [
        (
            "rotation",
            "x_d1^r = cos(pi + 0.1) + k sin(pi + 0.1): a rotation of 0.2 rad the short way",
            rotation,
        ),
        (
            "translation",
            "x_d2^r = -1 - eps (1/2) 0.3 i: a pure translation of 0.3 m along x",
            translation,
        ),
    ]
}

/// One run's outcome.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnwindingOutcome {
    /// Total angle the body turned (rad).
    pub rotation_travel_rad: f64,
    /// Length of the body origin's path (m).
    pub translation_travel_m: f64,
    /// `||e(0)||` on the short way.
    pub initial_error_norm: f64,
    /// `||e(T)||` on the short way (the pose reached, whichever sign).
    pub final_error_norm: f64,
    /// Whether eq. 17 chose −x_d^r at the start.
    pub switched_at_start: bool,
}

impl UnwindingOutcome {
    fn from_run(run: &FreeBodyRun) -> Self {
        Self {
            rotation_travel_rad: run.rotation_travel_rad,
            translation_travel_m: run.translation_travel_m,
            initial_error_norm: run.initial_error_norm,
            final_error_norm: run.final_error_norm,
            switched_at_start: run.switched_at_start,
        }
    }
}

/// One case of Fig. 2.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnwindingCase {
    /// "rotation" or "translation".
    pub case: &'static str,
    /// What the case is.
    pub description: &'static str,
    /// vec8 of x_d^r.
    pub x_dr: [f64; 8],
    /// ACLog with eq. 17 (Fig. 2b, 2d).
    pub with_switching: UnwindingOutcome,
    /// ACLog without eq. 17 (Fig. 2a, 2c).
    pub without_switching: UnwindingOutcome,
}

/// The body's decimated paths for Fig. 2.
#[derive(Debug, Clone, PartialEq)]
pub struct UnwindingPaths {
    /// "rotation" or "translation".
    pub case: &'static str,
    /// With eq. 17.
    pub with_switching: Vec<DualQuaternion>,
    /// Without eq. 17.
    pub without_switching: Vec<DualQuaternion>,
}

/// Runs both cases with and without switching.
///
/// # Errors
/// A non-finite body state.
pub fn run(setup: &Setup) -> Result<(Vec<UnwindingCase>, Vec<UnwindingPaths>), ExperimentError> {
    let mut out = Vec::new();
    let mut paths = Vec::new();
    for (case, description, x_dr) in cases() {
        let with = runs::free_body(
            setup,
            &x_dr,
            true,
            &format!("unwinding {case} with switching"),
        )?;
        let without = runs::free_body(
            setup,
            &x_dr,
            false,
            &format!("unwinding {case} without switching"),
        )?;
        let v = x_dr.vec8();
        out.push(UnwindingCase {
            case,
            description,
            x_dr: std::array::from_fn(|i| v[i]),
            with_switching: UnwindingOutcome::from_run(&with),
            without_switching: UnwindingOutcome::from_run(&without),
        });
        paths.push(UnwindingPaths {
            case,
            with_switching: with.path,
            without_switching: without.path,
        });
    }
    Ok((out, paths))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn translation_case_is_a_pure_translation_of_0_3_m() {
        let (_, _, x) = cases()[1];
        assert!((x.translation() - dq::Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-15);
        assert!(super::super::metrics::rotation_angle_short(&x).abs() < 1e-15);
        assert!(x.is_unit(1e-12));
    }
}
