//! The dry run of a plan: the whole motion through the controller and the supervisor the
//! RT thread runs, with an arm that goes where it is commanded (an ideal position servo: the
//! next measurement is this command) and the wrench measured when the plan was asked for
//! held constant (a push that goes on; an arm held away from `x_d` by a contact stays
//! there instead of springing back in the simulation), at the sample time. A plan whose command would cross a joint limit (with its margin and the
//! braking distance), exceed the joint speed or acceleration limits, or make the inner loop
//! damp its pseudo-inverse (near a singular configuration) is refused, naming the time and
//! the joint. Cost: one controller step per sample time of the plan (about 2 µs each).

use control::safety::{FaultKind, Supervisor};
use control::{ControlInput, Controller, DesiredMotion, Wrench};
use dq::DualQuaternion;
use motion::{Generator, Source, Waypoint};

use super::PlanBasis;

/// Why a dry run refuses a plan.
#[derive(Debug, Clone, PartialEq)]
pub struct DryRunFailure {
    /// What would happen, and when, as the operator reads it.
    pub message: String,
    /// The joint speed limit would cap the command (a slower plan may pass).
    pub speed_limited: bool,
}

impl DryRunFailure {
    fn other(message: String) -> Self {
        Self {
            message,
            speed_limited: false,
        }
    }
}

/// What the dry run of an accepted plan saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DryRunReport {
    /// Duration of the plan, s.
    pub duration_s: f64,
    /// Largest commanded joint speed, rad/s, and its joint (from 0).
    pub max_joint_speed: (f64, usize),
    /// Smallest distance of a commanded joint to its limit (without the margin), rad, and
    /// its joint.
    pub min_limit_distance: (f64, usize),
    /// Largest distance of the tool point from the desired one, m.
    pub max_tracking_m: f64,
}

/// The plan's waypoints after the current desired pose `x_d`, from the arm at `q` (rad)
/// under `wrench` (base frame).
///
/// # Errors
/// Why the plan would fail: the time (s from its start), the joint and the number.
pub fn dry_run(
    basis: &PlanBasis,
    q: &[f64; 7],
    x_d: &DualQuaternion,
    waypoints: &[Waypoint],
    source: Source,
    wrench: &Wrench,
) -> Result<DryRunReport, DryRunFailure> {
    let other = DryRunFailure::other;
    let dt = basis.dt;
    let mut generator = Generator::at_rest(x_d, &basis.motion.generator())
        .map_err(|e| other(format!("the desired pose cannot start a motion: {e}")))?;
    generator
        .start_plan(waypoints, source, 0, false)
        .map_err(|e| other(e.to_string()))?;
    let duration_s = generator.status().duration_s;
    let mut controller = Controller::new(basis.robot, *q, Some(*x_d)).map_err(|e| {
        other(format!(
            "the controller cannot start from the measured joints: {e}"
        ))
    })?;
    let mut supervisor =
        Supervisor::new(basis.safety).map_err(|e| other(format!("[limits]: {e}")))?;
    let limits = basis.robot.limits();
    let mut report = DryRunReport {
        duration_s,
        max_joint_speed: (0.0, 0),
        min_limit_distance: (f64::INFINITY, 0),
        max_tracking_m: 0.0,
    };
    let mut q_measured = *q;
    let mut qdot_previous = [0.0; 7];
    // The plan's duration and a second to settle, bounded by the number of steps.
    let steps = ((duration_s + 1.0) / dt).ceil() as u64;
    for cycle in 1..=steps {
        let t = cycle as f64 * dt;
        let desired = match generator.step(dt) {
            Ok((d, _)) => d,
            Err(e) => return Err(other(format!("at t = {t:.3} s: {e}"))),
        };
        let input = ControlInput {
            q_measured,
            wrench_base: *wrench,
            dt,
        };
        let out = controller.step_moving(
            &input,
            &DesiredMotion {
                x: desired.x,
                x_dot: desired.x_dot,
                x_ddot: desired.x_ddot,
            },
            &basis.gains,
        );
        if let Some(fault) = out.fault {
            return Err(other(format!(
                "at t = {t:.3} s the controller fails: {fault}"
            )));
        }
        if out.flags.velocity_saturated {
            let (j, ratio) = (0..7)
                .map(|j| (j, out.qdot_cmd[j].abs() / basis.safety.joint_velocity[j]))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            return Err(DryRunFailure {
                message: format!(
                    "at t = {t:.3} s joint {} would need more than its speed limit of {:.3} rad/s (the command is capped there, {:.0} % of it): the tool would lag the path; give a longer --duration",
                    j + 1,
                    basis.safety.joint_velocity[j],
                    ratio * 100.0
                ),
                speed_limited: true,
            });
        }
        if out.flags.singular_damping {
            return Err(other(format!(
                "at t = {t:.3} s the arm would come near a singular configuration (the inner loop damps its pseudo-inverse; smallest singular value {:.4})",
                out.sigma_min
            )));
        }
        if let Some(f) = supervisor.check_command(cycle, &out, &qdot_previous, dt) {
            let what = match f.kind {
                FaultKind::JointPosition(j) => format!(
                    "joint {} would reach {:.4} rad with its braking distance, past its limit with margin {:.4} rad",
                    j + 1,
                    f.value,
                    f.limit
                ),
                kind => match kind.joint() {
                    Some(j) => format!(
                        "joint {} would break `{}`: {:.4} over {:.4}",
                        j + 1,
                        kind.name(),
                        f.value,
                        f.limit
                    ),
                    None => format!("the command would break `{}`", kind.name()),
                },
            };
            return Err(other(format!("at t = {t:.3} s {what}")));
        }
        for j in 0..7 {
            let speed = out.qdot_cmd[j].abs();
            if speed > report.max_joint_speed.0 {
                report.max_joint_speed = (speed, j);
            }
            let distance = (out.q_cmd[j] - limits.position_lower[j])
                .min(limits.position_upper[j] - out.q_cmd[j]);
            if distance < report.min_limit_distance.0 {
                report.min_limit_distance = (distance, j);
            }
        }
        let tracking = (out.x.translation() - out.x_d.translation()).norm();
        report.max_tracking_m = report.max_tracking_m.max(tracking);
        qdot_previous = out.qdot_cmd;
        q_measured = out.q_cmd;
    }
    Ok(report)
}
