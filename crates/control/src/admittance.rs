//! The outer loop: ACLog (eq. 5-17) or ACIm (eq. 25-26) and its integration into the
//! reference trajectory `x_r, ẋ_r, ẍ_r` for the inner loop.
//!
//! Integration (semi-implicit Euler on the group, see docs/control-law.md §Integration):
//!
//! 1. `(M_d + dt B_d) ζ̇ = -I#ς^r - B_d ζ_k - K y_k`, i.e. eq. 15 with the damping taken at
//!    `ζ_{k+1} = ζ_k + dt ζ̇` (unconditionally stable in `B_d`, dissipative at every step);
//! 2. `r_{k+1} = exp(dt ω_{k+1} / 2) r_k`, `p_{k+1} = p_k + dt v_{k+1}` (exact unit DQ by
//!    construction, no `E⁻¹`, so it is not singular at a rotation of 2π);
//! 3. `x_r = x_d (x_d^r)*` and its derivatives from `ζ_{k+1}`, `ζ̇` directly.

use dq::{DualQuaternion, Matrix6, Quaternion, Vector3, Vector6};

use crate::error::{ControlFault, Stage, all_finite};
use crate::gains::{AdmittanceLaw, Gains};
use crate::spd6::Cholesky6;
use crate::stiffness;
use crate::wrench::Wrench;

/// Stored energy of the outer loop (J): kinetic (eq. 5) and potential (eq. 7, or ACIm's).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Energy {
    /// `½ ζᵀ M_d ζ`.
    pub kinetic: f64,
    /// Elastic energy of the law in use.
    pub potential: f64,
    /// `kinetic + potential`.
    pub total: f64,
}

/// Outer-loop state: the compliant reference frame and its twist.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Admittance {
    /// Reference pose `x_r` (unit DQ, base frame).
    pub x_r: DualQuaternion,
    /// `vec6(ζ_rd^r) = [ω; v]`: angular velocity (rad/s) and translation velocity (m/s) of
    /// `x_d^r = x_r* x_d`, both in `F_r` (`ω = vec3(2 ṙ r*)`, `v = d/dt p_rd^r`).
    pub zeta: Vector6,
}

/// A moving desired pose at the end of a step: `x_d`, `ẋ_d`, `ẍ_d` (base frame; the
/// derivatives are those of the dual quaternion, 1/s and 1/s²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesiredMotion {
    /// `x_d`, unit.
    pub x: DualQuaternion,
    /// `ẋ_d`.
    pub x_dot: DualQuaternion,
    /// `ẍ_d`.
    pub x_ddot: DualQuaternion,
}

impl DesiredMotion {
    /// `x` at rest.
    pub fn at_rest(x: DualQuaternion) -> Self {
        Self {
            x,
            x_dot: DualQuaternion::ZERO,
            x_ddot: DualQuaternion::ZERO,
        }
    }

    /// True when both derivatives are exactly zero (then the step is the constant-`x_d` one).
    pub fn is_at_rest(&self) -> bool {
        self.x_dot == DualQuaternion::ZERO && self.x_ddot == DualQuaternion::ZERO
    }
}

/// What one outer-loop step computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterStep {
    /// `x_d^r = x_r* x_d` at the start of the step.
    pub x_dr: DualQuaternion,
    /// `vec6` of the log used in the law: eq. 17 (switched) or the plain log.
    pub y: Vector6,
    /// True when the representative used is `-x_d^r`.
    pub switched: bool,
    /// `ζ̇` applied in this step (eq. 15 / 25 with the damping at `ζ_{k+1}`).
    pub zeta_dot: Vector6,
    /// `ζ_{k+1}`.
    pub zeta: Vector6,
    /// `x_r`, `ẋ_r`, `ẍ_r` at the end of the step (time `t + dt`).
    pub x_r: DualQuaternion,
    /// `ẋ_r`.
    pub x_r_dot: DualQuaternion,
    /// `ẍ_r`.
    pub x_r_ddot: DualQuaternion,
    /// Stored energy at the start of the step (state `k`).
    pub energy: Energy,
    /// Power put in by the wrench over the step, `-ζ_{k+1}ᵀ I# ς^r` (W).
    pub power_in: f64,
    /// Power dissipated by `B_d` over the step, `ζ_{k+1}ᵀ B_d ζ_{k+1}` (W).
    pub power_dissipated: f64,
}

impl Admittance {
    /// At rest at `x_r`.
    pub fn at_rest(x_r: DualQuaternion) -> Self {
        Self {
            x_r,
            zeta: Vector6::zeros(),
        }
    }

    /// The log, representative and stored energy of the current state for desired pose `x_d`.
    pub fn energy(&self, x_d: &DualQuaternion, gains: &Gains) -> Energy {
        let (a, y, _) = representative(&(self.x_r.conj() * *x_d), gains);
        energy_of(&a, &y, &self.zeta, gains)
    }

    /// One step of length `dt` (s) towards desired pose `x_d` under `wrench_base` (base frame).
    /// The state is updated only when the step succeeds.
    ///
    /// # Errors
    /// [`ControlFault::Numerical`] (stage `Admittance`) when an intermediate is not finite.
    pub fn step(
        &mut self,
        x_d: &DualQuaternion,
        wrench_base: &Wrench,
        gains: &Gains,
        dt: f64,
    ) -> Result<OuterStep, ControlFault> {
        self.advance(x_d, x_d, None, wrench_base, gains, dt)
    }

    /// One step of length `dt` (s) with a desired pose that moves: `x_d_before` is the desired
    /// pose the current `x_r` was computed with (the previous step's), `desired` the desired
    /// pose and its derivatives at the end of this step.
    ///
    /// The displacement `x_d^r = x_r* x_d_before` is integrated exactly as in
    /// [`step`](Self::step), and `x_r = x_d (x_d^r)*` is rebuilt on the new `x_d`, with
    /// `ẋ_r = ẋ_d (x_d^r)* + x_d (ẋ_d^r)*` and
    /// `ẍ_r = ẍ_d (x_d^r)* + 2 ẋ_d (ẋ_d^r)* + x_d (ẍ_d^r)*`: in free motion (`x_d^r = 1`, no
    /// wrench) `x_r = x_d`. A desired pose at rest with `x_d_before = desired.x` is exactly
    /// [`step`](Self::step), bit for bit.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn step_moving(
        &mut self,
        x_d_before: &DualQuaternion,
        desired: &DesiredMotion,
        wrench_base: &Wrench,
        gains: &Gains,
        dt: f64,
    ) -> Result<OuterStep, ControlFault> {
        let motion = (!desired.is_at_rest()).then_some(desired);
        self.advance(x_d_before, &desired.x, motion, wrench_base, gains, dt)
    }

    /// The step: displacement from `x_d_before`, `x_r` on `x_d`, the feed-forward of
    /// `motion` when the desired pose moves.
    fn advance(
        &mut self,
        x_d_before: &DualQuaternion,
        x_d: &DualQuaternion,
        motion: Option<&DesiredMotion>,
        wrench_base: &Wrench,
        gains: &Gains,
        dt: f64,
    ) -> Result<OuterStep, ControlFault> {
        let fault = ControlFault::Numerical {
            stage: Stage::Admittance,
        };
        let x_dr = self.x_r.conj() * *x_d_before;
        let (a, y, switched) = representative(&x_dr, gains);
        let energy = energy_of(&a, &y, &self.zeta, gains);

        let wrench_r = wrench_base.expressed_in(&self.x_r.p).i_sharp();
        let stiffness = match gains.options().law {
            AdmittanceLaw::AcLog => stiffness::aclog_stiffness_wrench(&a, &y, gains),
            AdmittanceLaw::AcIm => stiffness::acim_stiffness_wrench(&a, gains),
        };
        let b = &gains.spec().admittance.damping;
        let rhs = -wrench_r - b * self.zeta - stiffness;
        let lhs: Matrix6 = gains.m_d() + b * dt;
        let zeta_dot = Cholesky6::new(&lhs).ok_or(fault)?.solve(&rhs);
        let zeta = self.zeta + zeta_dot * dt;

        let (omega, v) = split(&zeta);
        let (omega_dot, v_dot) = split(&zeta_dot);
        let r = a.p;
        let p = a.translation();
        let r_next = normalized(&(Quaternion::pure(&(omega * (0.5 * dt))).exp() * r));
        let p_next = p + v * dt;
        let sign = if switched { -1.0 } else { 1.0 };
        let a_next = DualQuaternion::from_rotation_translation(r_next, &p_next);
        let (a_dot, a_ddot) = pose_derivatives(&r_next, &p_next, &omega, &v, &omega_dot, &v_dot);
        let x_dr_next = a_next.scale(sign);
        let x_r = *x_d * x_dr_next.conj();
        let mut x_r_dot = *x_d * a_dot.scale(sign).conj();
        let mut x_r_ddot = *x_d * a_ddot.scale(sign).conj();
        if let Some(m) = motion {
            // Product rule on x_r = x_d (x_d^r)*; skipped at rest so a constant x_d stays
            // bit-identical to the fixed-pose law.
            let dr_conj = x_dr_next.conj();
            x_r_ddot =
                x_r_ddot + m.x_ddot * dr_conj + (m.x_dot * a_dot.scale(sign).conj()).scale(2.0);
            x_r_dot += m.x_dot * dr_conj;
        }

        let power_in = -zeta.dot(&wrench_r);
        let power_dissipated = zeta.dot(&(b * zeta));
        let out = OuterStep {
            x_dr,
            y,
            switched,
            zeta_dot,
            zeta,
            x_r,
            x_r_dot,
            x_r_ddot,
            energy,
            power_in,
            power_dissipated,
        };
        let finite = x_r.is_finite()
            && x_r_dot.is_finite()
            && x_r_ddot.is_finite()
            && all_finite(zeta.as_slice())
            && all_finite(zeta_dot.as_slice())
            && energy.total.is_finite();
        if !finite {
            return Err(fault);
        }
        self.x_r = x_r;
        self.zeta = zeta;
        Ok(out)
    }
}

/// The representative of `x_d^r` the law uses and its log: the short way (eq. 17) when
/// switching is on, else `x_d^r` itself. Returns `(a, vec6(log a), a == -x_d^r)`.
pub fn representative(x_dr: &DualQuaternion, gains: &Gains) -> (DualQuaternion, Vector6, bool) {
    let switched = gains.options().outer_switching && x_dr.p.w < 0.0;
    let a = if switched { -*x_dr } else { *x_dr };
    (a, a.log().vec6(), switched)
}

/// Stored energy of the law in use for representative `a`, `y = vec6(log a)` and twist `zeta`.
pub fn energy_of(a: &DualQuaternion, y: &Vector6, zeta: &Vector6, gains: &Gains) -> Energy {
    let kinetic = 0.5 * zeta.dot(&(gains.m_d() * zeta));
    let potential = match gains.options().law {
        AdmittanceLaw::AcLog => stiffness::aclog_potential(a, y, gains),
        AdmittanceLaw::AcIm => stiffness::acim_potential(a, gains),
    };
    Energy {
        kinetic,
        potential,
        total: kinetic + potential,
    }
}

fn split(v: &Vector6) -> (Vector3, Vector3) {
    (
        Vector3::new(v[0], v[1], v[2]),
        Vector3::new(v[3], v[4], v[5]),
    )
}

fn normalized(r: &Quaternion) -> Quaternion {
    r.scale(1.0 / r.norm())
}

/// `ẋ` and `ẍ` of `x = r + ε ½ p r` from `ṙ = ½ ω r`, `ṗ = v`, `r̈ = ½ (ω̇ r + ω ṙ)`, `p̈ = v̇`:
/// `ẋ = ṙ + ε ½ (v r + p ṙ)`, `ẍ = r̈ + ε ½ (v̇ r + 2 v ṙ + p r̈)`.
fn pose_derivatives(
    r: &Quaternion,
    p: &Vector3,
    omega: &Vector3,
    v: &Vector3,
    omega_dot: &Vector3,
    v_dot: &Vector3,
) -> (DualQuaternion, DualQuaternion) {
    let (w, vq, pq) = (
        Quaternion::pure(omega),
        Quaternion::pure(v),
        Quaternion::pure(p),
    );
    let r_dot = (w * *r).scale(0.5);
    let r_ddot = (Quaternion::pure(omega_dot) * *r + w * r_dot).scale(0.5);
    let x_dot = DualQuaternion::new(r_dot, (vq * *r + pq * r_dot).scale(0.5));
    let x_ddot = DualQuaternion::new(
        r_ddot,
        (Quaternion::pure(v_dot) * *r + (vq * r_dot).scale(2.0) + pq * r_ddot).scale(0.5),
    );
    (x_dot, x_ddot)
}
