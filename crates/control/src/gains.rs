//! Gains, limits and options, and their validation.
//!
//! [`GainSpec`] is what a configuration file holds; [`Gains::new`] checks it once (finite,
//! symmetric, positive definite, positive limits) and keeps the precomputed matrices the
//! per-cycle path needs, so a cycle never validates or inverts a gain.

use dq::{Matrix3, Matrix6, Vector7};
use nalgebra::Cholesky;

use crate::error::GainError;

/// Relative asymmetry `max|A - Aᵀ| / max(1, max|A|)` accepted as symmetric.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

/// Which admittance law the outer loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AdmittanceLaw {
    /// The paper's law (eq. 15): stiffness on the dual-quaternion log.
    #[default]
    AcLog,
    /// Caccavale et al.'s law (appendix, eq. 25-26): stiffness on `Im(r)` and `p`.
    AcIm,
}

/// Which dissipative term the inner loop adds for the redundant joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dissipation {
    /// `(I - N⁺N)(-k_dis q̇)`: damps only self-motion, so the task-space error dynamics
    /// (eq. 21) are untouched. Default.
    #[default]
    NullSpace,
    /// The paper's printed form `k_dis (1ₙ ‖ỹ‖ - q̇)`, unprojected.
    Printed,
}

/// Desired apparent impedance of the outer loop (eq. 5-15). Rotation first, then translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdmittanceSpec {
    /// Inertia tensor `𝓘` (kg m²), the rotational block of `M_d`.
    pub inertia: Matrix3,
    /// Mass `m` (kg); the translational block of `M_d` is `m I₃`.
    pub mass: f64,
    /// Damping `B_d` (6×6) acting on `ζ = [ω; v]` (Nm s/rad and N s/m blocks).
    pub damping: Matrix6,
    /// Translational stiffness `K_p` (N/m) in `F_r`.
    pub k_p: Matrix3,
    /// Rotational stiffness `K_φ` (Nm/rad).
    pub k_phi: Matrix3,
}

/// Inner-loop (kinematic controller, eq. 19-24) gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerSpec {
    /// `K_P` (1/s²) on `ỹ`.
    pub k_p: Matrix6,
    /// `K_D` (1/s) on `ẏ̃`.
    pub k_d: Matrix6,
    /// `k_dis` (1/s) of the dissipative term.
    pub k_dis: f64,
}

/// Joint limits applied when integrating `u` into the joint command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitSpec {
    /// Largest `|q̇_i|` commanded (rad/s); the paper uses 0.2.
    pub joint_velocity: Vector7,
    /// Largest `|q̈_i|` commanded (rad/s²).
    pub joint_acceleration: Vector7,
}

/// Damping of the inner loop's pseudo-inverse near singular configurations.
///
/// With `σ` the smallest singular value of the 6×7 log-space map `N6`, the damped inverse is
/// `N6ᵀ(N6 N6ᵀ + λ² I)⁻¹` with `λ² = (1 - (σ/threshold)²) max_damping²` when
/// `σ < threshold` and `λ = 0` (the exact pseudo-inverse) otherwise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingularitySpec {
    /// `σ` below which damping starts (same units as `N6`: half-rad or half-metre per rad).
    pub threshold: f64,
    /// `λ` reached at `σ = 0`.
    pub max_damping: f64,
}

/// Choices that need no validation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// Outer-loop law.
    pub law: AdmittanceLaw,
    /// Eq. 17 switching in the outer loop (`false` reproduces the unwinding of Fig. 2).
    pub outer_switching: bool,
    /// Remark 2 switching in the inner loop.
    pub inner_switching: bool,
    /// Form of `u_dis`.
    pub dissipation: Dissipation,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            law: AdmittanceLaw::AcLog,
            outer_switching: true,
            inner_switching: true,
            dissipation: Dissipation::NullSpace,
        }
    }
}

/// Everything the controller is tuned with, unvalidated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSpec {
    /// Outer loop.
    pub admittance: AdmittanceSpec,
    /// Inner loop.
    pub inner: InnerSpec,
    /// Joint limits.
    pub limits: LimitSpec,
    /// Singularity damping.
    pub singularity: SingularitySpec,
    /// Law and switches.
    pub options: Options,
}

impl GainSpec {
    /// The paper's values (section IV): `M_d = 1.5 I`, `B_d = 300 I`, `K_p = K_φ = 80 I`,
    /// `K_P = 25 I`, `K_D = 10 I`, `k_dis = 1`, `|q̇| ≤ 0.2 rad/s`. Not in the paper (our
    /// choices): `|q̈| ≤ 5 rad/s²`, damping threshold `σ = 0.02`, `λ_max = 0.05`.
    pub fn paper() -> Self {
        Self {
            admittance: AdmittanceSpec {
                inertia: Matrix3::identity() * 1.5,
                mass: 1.5,
                damping: Matrix6::identity() * 300.0,
                k_p: Matrix3::identity() * 80.0,
                k_phi: Matrix3::identity() * 80.0,
            },
            inner: InnerSpec {
                k_p: Matrix6::identity() * 25.0,
                k_d: Matrix6::identity() * 10.0,
                k_dis: 1.0,
            },
            limits: LimitSpec {
                joint_velocity: Vector7::repeat(0.2),
                joint_acceleration: Vector7::repeat(5.0),
            },
            singularity: SingularitySpec {
                threshold: 0.02,
                max_damping: 0.05,
            },
            options: Options::default(),
        }
    }
}

impl GainSpec {
    /// The convex blend `(1 - s) self + s to` of every matrix and scalar, for a gain ramp
    /// (`s` from 0 to 1; symmetric positive definite stays so); the options are `to`'s (they
    /// cannot be blended). Both specs are destructured field by field without `..`, so a field
    /// added to the spec does not compile until the blend says what to do with it.
    #[must_use]
    pub fn blend(&self, to: &Self, s: f64) -> Self {
        let GainSpec {
            admittance:
                AdmittanceSpec {
                    inertia: a_inertia,
                    mass: a_mass,
                    damping: a_damping,
                    k_p: a_k_p,
                    k_phi: a_k_phi,
                },
            inner:
                InnerSpec {
                    k_p: a_inner_k_p,
                    k_d: a_inner_k_d,
                    k_dis: a_k_dis,
                },
            limits:
                LimitSpec {
                    joint_velocity: a_joint_velocity,
                    joint_acceleration: a_joint_acceleration,
                },
            singularity:
                SingularitySpec {
                    threshold: a_threshold,
                    max_damping: a_max_damping,
                },
            options: _,
        } = self;
        let GainSpec {
            admittance:
                AdmittanceSpec {
                    inertia: b_inertia,
                    mass: b_mass,
                    damping: b_damping,
                    k_p: b_k_p,
                    k_phi: b_k_phi,
                },
            inner:
                InnerSpec {
                    k_p: b_inner_k_p,
                    k_d: b_inner_k_d,
                    k_dis: b_k_dis,
                },
            limits:
                LimitSpec {
                    joint_velocity: b_joint_velocity,
                    joint_acceleration: b_joint_acceleration,
                },
            singularity:
                SingularitySpec {
                    threshold: b_threshold,
                    max_damping: b_max_damping,
                },
            options,
        } = to;
        let scalar = |a: f64, b: f64| (1.0 - s) * a + s * b;
        GainSpec {
            admittance: AdmittanceSpec {
                inertia: lerp(a_inertia, b_inertia, s),
                mass: scalar(*a_mass, *b_mass),
                damping: lerp(a_damping, b_damping, s),
                k_p: lerp(a_k_p, b_k_p, s),
                k_phi: lerp(a_k_phi, b_k_phi, s),
            },
            inner: InnerSpec {
                k_p: lerp(a_inner_k_p, b_inner_k_p, s),
                k_d: lerp(a_inner_k_d, b_inner_k_d, s),
                k_dis: scalar(*a_k_dis, *b_k_dis),
            },
            limits: LimitSpec {
                joint_velocity: lerp(a_joint_velocity, b_joint_velocity, s),
                joint_acceleration: lerp(a_joint_acceleration, b_joint_acceleration, s),
            },
            singularity: SingularitySpec {
                threshold: scalar(*a_threshold, *b_threshold),
                max_damping: scalar(*a_max_damping, *b_max_damping),
            },
            options: *options,
        }
    }
}

/// `a (1 - s) + b s`, element by element.
fn lerp<const R: usize, const C: usize>(
    a: &nalgebra::SMatrix<f64, R, C>,
    b: &nalgebra::SMatrix<f64, R, C>,
    s: f64,
) -> nalgebra::SMatrix<f64, R, C> {
    a * (1.0 - s) + b * s
}

/// Validated gains with the matrices the cycle needs precomputed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    spec: GainSpec,
    m_d: Matrix6,
}

impl Gains {
    /// Validates `spec`: every matrix finite, symmetric to [`SYMMETRY_TOLERANCE`] and
    /// positive definite (Cholesky); mass, limits and `threshold` > 0; `k_dis`,
    /// `max_damping` ≥ 0. Matrices are symmetrised (`(A + Aᵀ)/2`) after the check.
    ///
    /// # Errors
    /// The first failing check, naming the matrix or field.
    pub fn new(spec: GainSpec) -> Result<Self, GainError> {
        let mut s = spec;
        let a = &mut s.admittance;
        a.inertia = check_spd("inertia", &a.inertia)?;
        check_positive("mass", a.mass)?;
        a.damping = check_spd("B_d", &a.damping)?;
        a.k_p = check_spd("K_p", &a.k_p)?;
        a.k_phi = check_spd("K_phi", &a.k_phi)?;
        let i = &mut s.inner;
        i.k_p = check_spd("K_P", &i.k_p)?;
        i.k_d = check_spd("K_D", &i.k_d)?;
        check_non_negative("k_dis", i.k_dis)?;
        for (name, v) in [
            ("joint_velocity", &s.limits.joint_velocity),
            ("joint_acceleration", &s.limits.joint_acceleration),
        ] {
            for &x in v.iter() {
                check_positive(name, x)?;
            }
        }
        check_positive("singularity.threshold", s.singularity.threshold)?;
        check_non_negative("singularity.max_damping", s.singularity.max_damping)?;
        let mut m_d = Matrix6::zeros();
        m_d.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&s.admittance.inertia);
        m_d.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * s.admittance.mass));
        Ok(Self { spec: s, m_d })
    }

    /// [`GainSpec::paper`], validated.
    pub fn paper() -> Self {
        let spec = GainSpec::paper();
        let mut m_d = Matrix6::identity();
        m_d *= spec.admittance.mass;
        // The paper's values are valid by construction (identity multiples); building the
        // struct directly avoids an unwrap on a path that cannot fail.
        Self { spec, m_d }
    }

    /// The same gains with other options.
    pub fn with_options(&self, options: Options) -> Self {
        let mut g = *self;
        g.spec.options = options;
        g
    }

    /// The validated (symmetrised) specification.
    pub fn spec(&self) -> &GainSpec {
        &self.spec
    }

    /// `M_d = diag(𝓘, m I₃)`.
    pub fn m_d(&self) -> &Matrix6 {
        &self.m_d
    }

    /// Options (law and switches).
    pub fn options(&self) -> &Options {
        &self.spec.options
    }
}

fn check_positive(field: &'static str, value: f64) -> Result<(), GainError> {
    if !value.is_finite() {
        return Err(GainError::NotFinite { matrix: field });
    }
    if value > 0.0 {
        Ok(())
    } else {
        Err(GainError::NotPositive { field, value })
    }
}

fn check_non_negative(field: &'static str, value: f64) -> Result<(), GainError> {
    if !value.is_finite() {
        return Err(GainError::NotFinite { matrix: field });
    }
    if value >= 0.0 {
        Ok(())
    } else {
        Err(GainError::Negative { field, value })
    }
}

/// Checks a square matrix is finite, symmetric and positive definite; returns it symmetrised.
fn check_spd<const D: usize>(
    matrix: &'static str,
    m: &nalgebra::SMatrix<f64, D, D>,
) -> Result<nalgebra::SMatrix<f64, D, D>, GainError> {
    if m.iter().any(|x| !x.is_finite()) {
        return Err(GainError::NotFinite { matrix });
    }
    let scale = m.amax().max(1.0);
    let asymmetry = (m - m.transpose()).amax() / scale;
    if asymmetry > SYMMETRY_TOLERANCE {
        return Err(GainError::NotSymmetric { matrix, asymmetry });
    }
    let sym = (m + m.transpose()) * 0.5;
    if Cholesky::new(sym).is_none() {
        return Err(GainError::NotPositiveDefinite { matrix });
    }
    Ok(sym)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gains_validate_to_the_same_struct() {
        assert_eq!(Gains::new(GainSpec::paper()).unwrap(), Gains::paper());
    }

    #[test]
    fn each_bad_matrix_is_named() {
        let mut s = GainSpec::paper();
        s.admittance.k_p[(0, 1)] = 5.0;
        assert!(matches!(
            Gains::new(s),
            Err(GainError::NotSymmetric { matrix: "K_p", .. })
        ));
        let mut s = GainSpec::paper();
        s.admittance.k_phi[(2, 2)] = -1.0;
        assert_eq!(
            Gains::new(s),
            Err(GainError::NotPositiveDefinite { matrix: "K_phi" })
        );
        let mut s = GainSpec::paper();
        s.admittance.damping[(3, 3)] = f64::NAN;
        assert_eq!(Gains::new(s), Err(GainError::NotFinite { matrix: "B_d" }));
        let mut s = GainSpec::paper();
        s.admittance.inertia = Matrix3::zeros();
        assert_eq!(
            Gains::new(s),
            Err(GainError::NotPositiveDefinite { matrix: "inertia" })
        );
        let mut s = GainSpec::paper();
        s.inner.k_d = -s.inner.k_d;
        assert_eq!(
            Gains::new(s),
            Err(GainError::NotPositiveDefinite { matrix: "K_D" })
        );
        let mut s = GainSpec::paper();
        s.inner.k_p[(5, 0)] = f64::INFINITY;
        assert_eq!(Gains::new(s), Err(GainError::NotFinite { matrix: "K_P" }));
        let mut s = GainSpec::paper();
        s.admittance.mass = 0.0;
        assert!(matches!(
            Gains::new(s),
            Err(GainError::NotPositive { field: "mass", .. })
        ));
        let mut s = GainSpec::paper();
        s.inner.k_dis = -1.0;
        assert!(matches!(
            Gains::new(s),
            Err(GainError::Negative { field: "k_dis", .. })
        ));
        let mut s = GainSpec::paper();
        s.limits.joint_velocity[3] = 0.0;
        assert!(matches!(
            Gains::new(s),
            Err(GainError::NotPositive {
                field: "joint_velocity",
                ..
            })
        ));
        let mut s = GainSpec::paper();
        s.singularity.threshold = f64::NAN;
        assert!(matches!(
            Gains::new(s),
            Err(GainError::NotFinite {
                matrix: "singularity.threshold"
            })
        ));
    }

    /// The paper's spec with every gain and limit doubled and other options.
    fn doubled() -> GainSpec {
        let p = GainSpec::paper();
        GainSpec {
            admittance: AdmittanceSpec {
                inertia: p.admittance.inertia * 2.0,
                mass: p.admittance.mass * 2.0,
                damping: p.admittance.damping * 2.0,
                k_p: p.admittance.k_p * 2.0,
                k_phi: p.admittance.k_phi * 2.0,
            },
            inner: InnerSpec {
                k_p: p.inner.k_p * 2.0,
                k_d: p.inner.k_d * 2.0,
                k_dis: p.inner.k_dis * 2.0,
            },
            limits: LimitSpec {
                joint_velocity: p.limits.joint_velocity * 2.0,
                joint_acceleration: p.limits.joint_acceleration * 2.0,
            },
            singularity: SingularitySpec {
                threshold: p.singularity.threshold * 2.0,
                max_damping: p.singularity.max_damping * 2.0,
            },
            options: Options {
                law: AdmittanceLaw::AcIm,
                outer_switching: false,
                inner_switching: false,
                dissipation: Dissipation::Printed,
            },
        }
    }

    #[test]
    fn a_blend_starts_at_its_origin_and_ends_at_its_target() {
        let (a, b) = (GainSpec::paper(), doubled());
        let start = a.blend(&b, 0.0);
        assert_eq!(
            start,
            GainSpec {
                options: b.options,
                ..a
            }
        );
        assert_eq!(a.blend(&b, 1.0), b);
    }

    #[test]
    fn a_blend_moves_every_gain_and_limit_and_takes_the_target_options() {
        let (a, b) = (GainSpec::paper(), doubled());
        let s = 0.25;
        let m = a.blend(&b, s);
        // Every field of `doubled` is 2x the paper's, so the blend is (1 + s) x everywhere.
        let k = 1.0 + s;
        let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs().max(1.0);
        assert!(close(m.admittance.mass, k * a.admittance.mass));
        assert!(close(
            m.admittance.inertia[(1, 1)],
            k * a.admittance.inertia[(1, 1)]
        ));
        assert!(close(
            m.admittance.damping[(4, 4)],
            k * a.admittance.damping[(4, 4)]
        ));
        assert!(close(
            m.admittance.k_p[(0, 0)],
            k * a.admittance.k_p[(0, 0)]
        ));
        assert!(close(
            m.admittance.k_phi[(2, 2)],
            k * a.admittance.k_phi[(2, 2)]
        ));
        assert!(close(m.inner.k_p[(5, 5)], k * a.inner.k_p[(5, 5)]));
        assert!(close(m.inner.k_d[(3, 3)], k * a.inner.k_d[(3, 3)]));
        assert!(close(m.inner.k_dis, k * a.inner.k_dis));
        assert!(close(
            m.limits.joint_velocity[6],
            k * a.limits.joint_velocity[6]
        ));
        assert!(close(
            m.limits.joint_acceleration[0],
            k * a.limits.joint_acceleration[0]
        ));
        assert!(close(m.singularity.threshold, k * a.singularity.threshold));
        assert!(close(
            m.singularity.max_damping,
            k * a.singularity.max_damping
        ));
        assert_eq!(m.options, b.options);
        assert!(
            Gains::new(m).is_ok(),
            "a convex blend of valid gains is valid"
        );
    }

    #[test]
    fn full_symmetric_gains_are_accepted_and_messages_name_the_matrix() {
        let mut s = GainSpec::paper();
        s.admittance.k_p = Matrix3::new(80.0, 10.0, 0.0, 10.0, 60.0, 5.0, 0.0, 5.0, 40.0);
        assert!(Gains::new(s).is_ok());
        let e = GainError::NotPositiveDefinite { matrix: "K_p" };
        assert_eq!(e.to_string(), "K_p is not positive definite");
    }
}
