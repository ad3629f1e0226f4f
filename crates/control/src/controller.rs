//! The per-cycle entry point: outer loop, forward kinematics, inner loop, integration.

use dq::{DualQuaternion, Vector6, Vector7};
use kinematics::Lwr4;

use crate::admittance::{Admittance, DesiredMotion, Energy};
use crate::error::{ControlFault, InputField, Stage, all_finite};
use crate::gains::Gains;
use crate::inner::{InnerState, Kinematics, Reference, inner_step};
use crate::wrench::Wrench;

/// Largest `| ‖P‖² - 1 |` or `|P·D|` accepted for a desired pose.
pub const POSE_UNIT_TOLERANCE: f64 = 1e-9;

/// One cycle's input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// Measured joint positions (rad), FRI order.
    pub q_measured: [f64; 7],
    /// External wrench on the end-effector (force N, torque Nm, at the end-effector point),
    /// components in the robot base frame.
    pub wrench_base: Wrench,
    /// Cycle time (s), from the FRI sample time, never from a clock.
    pub dt: f64,
}

/// Status flags of one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Flags {
    /// The joint velocity limit scaled the command down.
    pub velocity_saturated: bool,
    /// The joint acceleration limit scaled `u` down.
    pub acceleration_limited: bool,
    /// The pseudo-inverse was damped (near a singular configuration).
    pub singular_damping: bool,
    /// The outer loop used `-x_d^r` (eq. 17).
    pub outer_switched: bool,
    /// The inner loop used `-x̃` (Remark 2).
    pub inner_switched: bool,
}

/// Everything one cycle produced (what the log records).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// Joint position command (rad).
    pub q_cmd: [f64; 7],
    /// Commanded joint velocity (rad/s).
    pub qdot_cmd: [f64; 7],
    /// Joint acceleration `u` applied (rad/s²).
    pub u: [f64; 7],
    /// Measured pose `FK(q_measured)` (base frame).
    pub x: DualQuaternion,
    /// Reference pose after this cycle's outer step.
    pub x_r: DualQuaternion,
    /// Desired pose.
    pub x_d: DualQuaternion,
    /// `ẋ_r`.
    pub x_r_dot: DualQuaternion,
    /// `ẍ_r` (the outer loop's control signal, paper Fig. 6).
    pub x_r_ddot: DualQuaternion,
    /// `vec6` of the (switched) log of `x_d^r` at the start of the cycle.
    pub y_dr: Vector6,
    /// `vec6(ỹ)` of the inner loop.
    pub y_tilde: Vector6,
    /// `vec6(ζ_rd^r) = [ω; v]` in `F_r` after the cycle.
    pub zeta: Vector6,
    /// Stored energy of the outer loop at the start of the cycle (J).
    pub energy: Energy,
    /// Power the wrench put into the outer loop during the cycle (W).
    pub power_in: f64,
    /// Estimated smallest singular value of the inner loop's `N6`.
    pub sigma_min: f64,
    /// Flags.
    pub flags: Flags,
    /// The fault, if the cycle failed (then the command fields hold the last good command).
    pub fault: Option<ControlFault>,
}

/// The controller state (`Copy`; gains live outside so they can be swapped between cycles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    robot: Lwr4,
    x_d: DualQuaternion,
    outer: Admittance,
    inner: InnerState,
    last: ControlOutput,
}

impl Controller {
    /// A controller at rest at `q_measured`: `x_r = FK(q)`, `x_d = x_d` or `FK(q)`, `ζ = 0`,
    /// `q_cmd = q`, `q̇ = 0` (bumpless start).
    ///
    /// # Errors
    /// [`ControlFault::NonFiniteInput`] / [`ControlFault::NotUnit`] for bad `q` or `x_d`.
    pub fn new(
        robot: Lwr4,
        q_measured: [f64; 7],
        x_d: Option<DualQuaternion>,
    ) -> Result<Self, ControlFault> {
        let q = Vector7::from(q_measured);
        check_joints(&q)?;
        let x = robot.fk(&q);
        let x_d = match x_d {
            Some(xd) => check_pose(&xd)?,
            None => x,
        };
        let last = ControlOutput {
            q_cmd: q_measured,
            qdot_cmd: [0.0; 7],
            u: [0.0; 7],
            x,
            x_r: x,
            x_d,
            x_r_dot: DualQuaternion::ZERO,
            x_r_ddot: DualQuaternion::ZERO,
            y_dr: Vector6::zeros(),
            y_tilde: Vector6::zeros(),
            zeta: Vector6::zeros(),
            energy: Energy::default(),
            power_in: 0.0,
            sigma_min: 0.0,
            flags: Flags::default(),
            fault: None,
        };
        Ok(Self {
            robot,
            x_d,
            outer: Admittance::at_rest(x),
            inner: InnerState::at_rest(q),
            last,
        })
    }

    /// Bumpless restart at `q_measured` (see [`Controller::new`]); keeps the robot model.
    ///
    /// # Errors
    /// As [`Controller::new`]; the state is unchanged on error.
    pub fn reset(
        &mut self,
        q_measured: [f64; 7],
        x_d: Option<DualQuaternion>,
    ) -> Result<(), ControlFault> {
        *self = Self::new(self.robot, q_measured, x_d)?;
        Ok(())
    }

    /// Sets the desired pose (treated as piecewise constant: `ẋ_d = 0`). `x_r` is kept, so
    /// the reference moves toward the new pose with the admittance dynamics.
    ///
    /// # Errors
    /// [`ControlFault::NonFiniteInput`] / [`ControlFault::NotUnit`].
    pub fn set_desired(&mut self, x_d: DualQuaternion) -> Result<(), ControlFault> {
        self.x_d = check_pose(&x_d)?;
        Ok(())
    }

    /// One control cycle. Never panics; on a fault the state is unchanged and the output
    /// repeats the last good command with `fault` set.
    pub fn step(&mut self, input: &ControlInput, gains: &Gains) -> ControlOutput {
        match self.try_step(input, gains) {
            Ok(out) => {
                self.last = out;
                out
            }
            Err(fault) => ControlOutput {
                fault: Some(fault),
                ..self.last
            },
        }
    }

    /// One control cycle with a desired pose that moves: `desired` is `x_d`, `ẋ_d`, `ẍ_d` at
    /// the end of this cycle (base frame). The outer loop integrates the displacement from
    /// the previous cycle's `x_d` and rebuilds `x_r` on the new one
    /// ([`Admittance::step_moving`]), so in free motion `x_r = x_d` and following it is the
    /// inner loop's job. A `desired` at rest equal to [`x_d`](Self::x_d) is exactly
    /// [`step`](Self::step). Never panics; on a fault (including a non-finite or non-unit
    /// `desired`) the state, `x_d` included, is unchanged.
    pub fn step_moving(
        &mut self,
        input: &ControlInput,
        desired: &DesiredMotion,
        gains: &Gains,
    ) -> ControlOutput {
        let result = check_motion(desired).and_then(|()| self.try_step_with(input, desired, gains));
        match result {
            Ok(out) => {
                self.x_d = desired.x;
                self.last = out;
                out
            }
            Err(fault) => ControlOutput {
                fault: Some(fault),
                ..self.last
            },
        }
    }

    fn try_step(
        &mut self,
        input: &ControlInput,
        gains: &Gains,
    ) -> Result<ControlOutput, ControlFault> {
        let desired = DesiredMotion::at_rest(self.x_d);
        self.try_step_with(input, &desired, gains)
    }

    fn try_step_with(
        &mut self,
        input: &ControlInput,
        desired: &DesiredMotion,
        gains: &Gains,
    ) -> Result<ControlOutput, ControlFault> {
        let q = Vector7::from(input.q_measured);
        check_joints(&q)?;
        if !input.wrench_base.force.iter().all(|v| v.is_finite()) {
            return Err(ControlFault::NonFiniteInput {
                field: InputField::Force,
            });
        }
        if !input.wrench_base.torque.iter().all(|v| v.is_finite()) {
            return Err(ControlFault::NonFiniteInput {
                field: InputField::Torque,
            });
        }
        let dt = input.dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ControlFault::InvalidTimeStep);
        }

        let mut outer = self.outer;
        let o = outer.step_moving(&self.x_d, desired, &input.wrench_base, gains, dt)?;
        let (x, j, j_dot) = self.robot.fk_jacobians(&q, &self.inner.q_dot);
        if !(x.is_finite() & all_finite(j.as_slice()) & all_finite(j_dot.as_slice())) {
            return Err(ControlFault::Numerical {
                stage: Stage::Kinematics,
            });
        }
        let kin = Kinematics { x, j, j_dot };
        let reference = Reference {
            x: o.x_r,
            x_dot: o.x_r_dot,
            x_ddot: o.x_r_ddot,
        };
        let (inner, i) = inner_step(&self.inner, &kin, &reference, gains, dt)?;
        self.outer = outer;
        self.inner = inner;
        Ok(ControlOutput {
            q_cmd: inner.q_cmd.into(),
            qdot_cmd: inner.q_dot.into(),
            u: i.u.into(),
            x,
            x_r: o.x_r,
            x_d: desired.x,
            x_r_dot: o.x_r_dot,
            x_r_ddot: o.x_r_ddot,
            y_dr: o.y,
            y_tilde: i.y_tilde,
            zeta: o.zeta,
            energy: o.energy,
            power_in: o.power_in,
            sigma_min: i.sigma_min,
            flags: Flags {
                velocity_saturated: i.velocity_saturated,
                acceleration_limited: i.acceleration_limited,
                singular_damping: i.lambda_sq > 0.0,
                outer_switched: o.switched,
                inner_switched: i.switched,
            },
            fault: None,
        })
    }

    /// Current joint position command (rad).
    pub fn q_cmd(&self) -> [f64; 7] {
        self.inner.q_cmd.into()
    }

    /// Current commanded joint velocity (rad/s).
    pub fn qdot_cmd(&self) -> [f64; 7] {
        self.inner.q_dot.into()
    }

    /// Current reference pose `x_r`.
    pub fn x_r(&self) -> DualQuaternion {
        self.outer.x_r
    }

    /// Desired pose `x_d`.
    pub fn x_d(&self) -> DualQuaternion {
        self.x_d
    }

    /// The outer-loop state.
    pub fn admittance(&self) -> &Admittance {
        &self.outer
    }

    /// The robot model.
    pub fn robot(&self) -> &Lwr4 {
        &self.robot
    }

    /// The last successful output.
    pub fn last_output(&self) -> &ControlOutput {
        &self.last
    }
}

fn check_joints(q: &Vector7) -> Result<(), ControlFault> {
    if q.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(ControlFault::NonFiniteInput {
            field: InputField::JointPosition,
        })
    }
}

fn check_pose(x: &DualQuaternion) -> Result<DualQuaternion, ControlFault> {
    if !x.is_finite() {
        return Err(ControlFault::NonFiniteInput {
            field: InputField::DesiredPose,
        });
    }
    if !x.is_unit(POSE_UNIT_TOLERANCE) {
        return Err(ControlFault::NotUnit {
            field: InputField::DesiredPose,
        });
    }
    Ok(*x)
}

fn check_motion(desired: &DesiredMotion) -> Result<(), ControlFault> {
    check_pose(&desired.x)?;
    if desired.x_dot.is_finite() && desired.x_ddot.is_finite() {
        Ok(())
    } else {
        Err(ControlFault::NonFiniteInput {
            field: InputField::DesiredPose,
        })
    }
}
