//! The desired error dynamics of section IV-D.3: `M_d ë + B_d ė + K_d e = 0` with
//! `K_d = diag(K_φ, K_p)`, started from the run's own `e(0)` with `ė(0) = 0` (the outer loop
//! starts at rest, ζ(0) = 0).
//!
//! Solved exactly at the sample instants: with the state `s = [e; ė]` the system is
//! `ṡ = A s`, so `s_{k+1} = exp(A Δt) s_k` holds with no discretisation error (the transition
//! matrix is computed once by nalgebra's scaling-and-squaring Padé exponential). This works for
//! any symmetric positive-definite gains, not only the paper's scalar ones.

use dq::{Matrix6, Vector6};
use nalgebra::{SMatrix, SVector};

use super::ExperimentError;

type Matrix12 = SMatrix<f64, 12, 12>;
type Vector12 = SVector<f64, 12>;

/// Exact sampled solution of `M ë + B ė + K e = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredErrorDynamics {
    transition: Matrix12,
    state: Vector12,
}

impl DesiredErrorDynamics {
    /// Starts at `e(0) = e0`, `ė(0) = 0`; each [`advance`](Self::advance) moves by `dt` seconds.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidParameter`] if `dt` is not positive and finite or `M` is not
    /// positive definite.
    pub fn new(
        inertia: &Matrix6,
        damping: &Matrix6,
        stiffness: &Matrix6,
        dt: f64,
        e0: &Vector6,
    ) -> Result<Self, ExperimentError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ExperimentError::InvalidParameter {
                name: "dt",
                reason: "must be positive and finite",
            });
        }
        let inertia_inv = inertia
            .cholesky()
            .ok_or(ExperimentError::InvalidParameter {
                name: "M_d",
                reason: "not positive definite",
            })?
            .inverse();
        let mut a = Matrix12::zeros();
        a.fixed_view_mut::<6, 6>(0, 6)
            .copy_from(&Matrix6::identity());
        a.fixed_view_mut::<6, 6>(6, 0)
            .copy_from(&(-inertia_inv * stiffness));
        a.fixed_view_mut::<6, 6>(6, 6)
            .copy_from(&(-inertia_inv * damping));
        let transition = (a * dt).exp();
        if transition.iter().any(|v| !v.is_finite()) {
            return Err(ExperimentError::InvalidParameter {
                name: "B_d/K_d",
                reason: "non-finite transition matrix",
            });
        }
        let mut state = Vector12::zeros();
        state.fixed_rows_mut::<6>(0).copy_from(e0);
        Ok(Self { transition, state })
    }

    /// The current `e_d(t)`.
    pub fn error(&self) -> Vector6 {
        self.state.fixed_rows::<6>(0).into_owned()
    }

    /// Moves one sample period forward.
    pub fn advance(&mut self) {
        self.state = self.transition * self.state;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed form of the scalar overdamped case `m s̈ + b ṡ + k s = 0`, s(0)=1, ṡ(0)=0.
    fn scalar(m: f64, b: f64, k: f64, t: f64) -> f64 {
        let disc = (b * b - 4.0 * m * k).sqrt();
        let (l1, l2) = ((-b + disc) / (2.0 * m), (-b - disc) / (2.0 * m));
        (l1 * (l2 * t).exp() - l2 * (l1 * t).exp()) / (l1 - l2)
    }

    #[test]
    fn matches_the_closed_form_for_the_paper_gains() {
        let (m, b, k, dt) = (1.5, 300.0, 80.0, 0.005);
        let e0 = Vector6::new(0.3, -0.2, 1.1, 0.05, 0.0, -0.4);
        let mut desired = DesiredErrorDynamics::new(
            &(Matrix6::identity() * m),
            &(Matrix6::identity() * b),
            &(Matrix6::identity() * k),
            dt,
            &e0,
        )
        .unwrap();
        for step in 0..=7000 {
            let t = step as f64 * dt;
            let expected = e0 * scalar(m, b, k, t);
            assert!((desired.error() - expected).norm() < 1e-12, "t = {t}");
            desired.advance();
        }
    }

    #[test]
    fn rejects_bad_parameters() {
        let id = Matrix6::identity();
        let e0 = Vector6::zeros();
        assert!(matches!(
            DesiredErrorDynamics::new(&id, &id, &id, 0.0, &e0),
            Err(ExperimentError::InvalidParameter { name: "dt", .. })
        ));
        assert!(matches!(
            DesiredErrorDynamics::new(&(-id), &id, &id, 0.005, &e0),
            Err(ExperimentError::InvalidParameter { name: "M_d", .. })
        ));
    }
}
