//! Push and release (the paper's Fig. 3): a constant wrench on the TCP, ramped in and out,
//! held long enough for the admittance to settle, then free motion back to x_d = x0. The
//! settled displacement of the measured end-effector gives the apparent stiffness, compared
//! with the prediction F/K_p and τ/K_φ per axis. ACLog, full closed loop.

use control::{AdmittanceLaw, ControlInput, Controller, Wrench};
use dq::{DualQuaternion, Vector3};
use fri_emulator::scenario::WrenchSegment;
use serde::Serialize;

use super::ExperimentError;
use super::runs::Setup;

/// The push: 8 N along base x and 1 Nm about base z (the shipped push-release scenario's),
/// from 2 s to 32 s of the emulator's clock with 0.5 s ramps.
pub const PUSH: WrenchSegment = WrenchSegment {
    start_s: 2.0,
    end_s: 32.0,
    ramp_s: 0.5,
    force_n: [8.0, 0.0, 0.0],
    torque_nm: [0.0, 0.0, 1.0],
};

/// Length of the run, s of command mode (the push, then 18 s of free motion).
pub const RUN_S: f64 = 50.0;

/// The settled pose is averaged over this window before the release ramp starts (s).
pub const SETTLE_WINDOW_S: f64 = 2.0;

/// Relative error of the apparent stiffness the experiment accepts on a loaded axis.
pub const TOLERANCE: f64 = 0.03;

/// The wrench of `segment` at time `t` (s), base frame.
pub fn wrench_at(segment: &WrenchSegment, t: f64) -> Wrench {
    let s = segment;
    let factor = if t <= s.start_s || t >= s.end_s {
        0.0
    } else if s.ramp_s > 0.0 {
        ((t - s.start_s) / s.ramp_s)
            .min((s.end_s - t) / s.ramp_s)
            .min(1.0)
    } else {
        1.0
    };
    Wrench {
        force: Vector3::from(s.force_n) * factor,
        torque: Vector3::from(s.torque_nm) * factor,
    }
}

/// One axis of the stiffness check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StiffnessAxis {
    /// "x", "y", "z" (translation, m) or "rx", "ry", "rz" (rotation, rad).
    pub axis: &'static str,
    /// Applied force (N) or torque (Nm).
    pub applied: f64,
    /// Settled displacement (m) or angle (rad) of the measured end-effector from x_d.
    pub settled: f64,
    /// F / K_p or τ / K_φ.
    pub predicted: f64,
    /// settled − predicted.
    pub error: f64,
    /// error / predicted on a loaded axis; `None` where nothing is applied.
    pub relative_error: Option<f64>,
}

/// The `stiffness` part of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StiffnessReport {
    /// The push.
    pub push: PushSpec,
    /// K_p (N/m) and K_φ (Nm/rad), first diagonal entries.
    pub stiffness: [f64; 2],
    /// Per axis, translation then rotation (base frame).
    pub axes: Vec<StiffnessAxis>,
    /// Largest |relative error| over the loaded axes.
    pub worst_relative_error: f64,
    /// Whether it is within [`TOLERANCE`].
    pub within_tolerance: bool,
    /// `||2 log(x(T)* x_d)||` at the end, after the release.
    pub final_tracking_error_norm: f64,
}

/// The push as the JSON shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PushSpec {
    /// Start, end and ramp of the wrench (s, emulator clock), run length (s of command mode).
    pub start_s: f64,
    /// See `start_s`.
    pub end_s: f64,
    /// See `start_s`.
    pub ramp_s: f64,
    /// See `start_s`.
    pub run_s: f64,
    /// Force (N), base frame.
    pub force_n: [f64; 3],
    /// Torque (Nm), base frame, about the TCP.
    pub torque_nm: [f64; 3],
}

/// `(translation, rotation vector)` of `x` relative to `x_d` in the base frame: `p − p_d` and
/// the angle-axis of `r r_d*` taken the short way.
fn displacement(x: &DualQuaternion, x_d: &DualQuaternion) -> (Vector3, Vector3) {
    let t = x.translation() - x_d.translation();
    let q = x.rotation() * x_d.rotation().conj();
    let (w, v) = if q.w < 0.0 {
        (-q.w, -Vector3::new(q.x, q.y, q.z))
    } else {
        (q.w, Vector3::new(q.x, q.y, q.z))
    };
    let n = v.norm();
    let r = if n > 0.0 {
        v * (2.0 * n.atan2(w) / n)
    } else {
        Vector3::zeros()
    };
    (t, r)
}

/// The report from the run's poses: `(time from the emulator's start, measured pose)` per
/// cycle, and `x_d`.
pub fn report(
    setup: &Setup,
    poses: &[(f64, DualQuaternion)],
    x_d: &DualQuaternion,
) -> StiffnessReport {
    let spec = setup.gains.spec().admittance;
    let (k_p, k_phi) = (spec.k_p[(0, 0)], spec.k_phi[(0, 0)]);
    let window = (PUSH.end_s - PUSH.ramp_s - SETTLE_WINDOW_S)..(PUSH.end_s - PUSH.ramp_s);
    let (mut t_sum, mut r_sum, mut n) = (Vector3::zeros(), Vector3::zeros(), 0.0_f64);
    for (_, x) in poses.iter().filter(|(t, _)| window.contains(t)) {
        let (dt, dr) = displacement(x, x_d);
        t_sum += dt;
        r_sum += dr;
        n += 1.0;
    }
    let settled = [t_sum / n.max(1.0), r_sum / n.max(1.0)];
    let names = [["x", "y", "z"], ["rx", "ry", "rz"]];
    let applied = [PUSH.force_n, PUSH.torque_nm];
    let gain = [k_p, k_phi];
    let mut axes = Vec::new();
    for part in 0..2 {
        for i in 0..3 {
            let predicted = applied[part][i] / gain[part];
            let error = settled[part][i] - predicted;
            axes.push(StiffnessAxis {
                axis: names[part][i],
                applied: applied[part][i],
                settled: settled[part][i],
                predicted,
                error,
                relative_error: (applied[part][i] != 0.0).then(|| error / predicted),
            });
        }
    }
    let worst = axes
        .iter()
        .filter_map(|a| a.relative_error)
        .fold(0.0_f64, |m, e| m.max(e.abs()));
    let final_tracking_error_norm = poses
        .last()
        .map_or(f64::NAN, |(_, x)| super::runs::pose_error(x, x_d).norm());
    StiffnessReport {
        push: PushSpec {
            start_s: PUSH.start_s,
            end_s: PUSH.end_s,
            ramp_s: PUSH.ramp_s,
            run_s: RUN_S,
            force_n: PUSH.force_n,
            torque_nm: PUSH.torque_nm,
        },
        stiffness: [k_p, k_phi],
        axes,
        worst_relative_error: worst,
        within_tolerance: worst <= TOLERANCE,
        final_tracking_error_norm,
    }
}

/// Steps of the run.
pub fn steps(setup: &Setup) -> usize {
    (RUN_S / setup.dt).round() as usize
}

/// The in-process push-release, command mode starting at `t0` s of the emulator's clock (so
/// that the wrench meets the twin at the same point of its run).
///
/// # Errors
/// [`ExperimentError::ControlFault`] if the controller faults.
pub fn in_process(setup: &Setup, t0: f64) -> Result<StiffnessReport, ExperimentError> {
    let gains = setup.gains_for(AdmittanceLaw::AcLog, true);
    let fault = |time: f64, fault: String| ExperimentError::ControlFault {
        run: "push-release".into(),
        time,
        fault,
    };
    let x_d = setup.x0;
    let mut controller =
        Controller::new(setup.robot, setup.q0, Some(x_d)).map_err(|f| fault(0.0, f.to_string()))?;
    let mut q = setup.q0;
    let mut poses = vec![(t0, setup.x0)];
    let mut delay = control::simulation::AnswerDelay::new(setup.answer);
    for k in 0..steps(setup) {
        let t = t0 + k as f64 * setup.dt;
        let input = delay.input(ControlInput {
            q_measured: q,
            wrench_base: wrench_at(&PUSH, t),
            dt: setup.dt,
        });
        let output = controller.step(&input, &gains);
        if let Some(f) = output.fault {
            return Err(fault(t, f.to_string()));
        }
        q = output.q_cmd;
        poses.push((t + setup.dt, setup.robot.fk(&q.into())));
    }
    Ok(report(setup, &poses, &x_d))
}

/// The push-release table.
pub fn render(report: &StiffnessReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let p = &report.push;
    let _ = writeln!(
        s,
        "Push-release (ACLog, closed loop): F = {:?} N, tau = {:?} Nm from {} s to {} s ({} s ramps), K_p = {}, K_phi = {}",
        p.force_n,
        p.torque_nm,
        p.start_s,
        p.end_s,
        p.ramp_s,
        report.stiffness[0],
        report.stiffness[1]
    );
    let _ = writeln!(
        s,
        "{:<5} {:>10} {:>14} {:>14} {:>14} {:>10}",
        "axis", "applied", "settled", "predicted", "error", "error %"
    );
    for a in &report.axes {
        let relative = a
            .relative_error
            .map_or_else(|| "-".to_string(), |e| format!("{:+.3}", 100.0 * e));
        let _ = writeln!(
            s,
            "{:<5} {:>10.3} {:>14.6e} {:>14.6e} {:>14.3e} {:>10}",
            a.axis, a.applied, a.settled, a.predicted, a.error, relative
        );
    }
    let _ = writeln!(
        s,
        "  (settled: mean displacement of the measured end-effector from x_d over the last {SETTLE_WINDOW_S} s of the hold, m and rad; worst {:.3} %, within {} %: {}; after the release |e_x(T)| = {:.3e})",
        100.0 * report.worst_relative_error,
        100.0 * TOLERANCE,
        if report.within_tolerance { "yes" } else { "no" },
        report.final_tracking_error_norm
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_push_ramps_in_holds_and_ramps_out() {
        let at = |t| wrench_at(&PUSH, t).force.x;
        assert_eq!(at(1.0), 0.0);
        assert!((at(2.25) - 4.0).abs() < 1e-12);
        assert_eq!(at(10.0), 8.0);
        assert!((at(31.75) - 4.0).abs() < 1e-12);
        assert_eq!(at(33.0), 0.0);
        assert_eq!(wrench_at(&PUSH, 10.0).torque.z, 1.0);
    }

    #[test]
    fn displacement_reads_translation_and_rotation_in_the_base_frame() {
        let x_d = DualQuaternion::from_rotation_translation(
            dq::Quaternion::new(0.8, 0.6, 0.0, 0.0),
            &Vector3::zeros(),
        );
        let turn = DualQuaternion::from_rotation(dq::Quaternion::new(
            (0.01_f64).cos(),
            0.0,
            0.0,
            (0.01_f64).sin(),
        ));
        let x = DualQuaternion::from_translation(&Vector3::new(0.05, 0.0, 0.0)) * turn * x_d;
        let (t, r) = displacement(&x, &x_d);
        assert!((t.x - 0.05).abs() < 1e-12 && t.y.abs() < 1e-12, "{t}");
        assert!((r.z - 0.02).abs() < 1e-12 && r.x.abs() < 1e-12, "{r}");
    }
}
