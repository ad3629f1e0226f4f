//! Shared helpers of the closed-loop tests.
#![allow(dead_code, unreachable_pub)]

use control::simulation::{ClosedLoop, Lwr4Plant, ServoModel};
use control::{ControlOutput, Controller, Gains, Wrench};
use dq::{DualQuaternion, Quaternion, Vector3, Vector7};
use kinematics::Lwr4;

/// Paper sample time (s).
pub const DT: f64 = 0.005;

/// A well-conditioned LWR4+ configuration (elbow bent, wrist bent, away from limits).
pub const Q0: [f64; 7] = [0.1, 0.6, -0.2, -1.2, 0.3, 0.8, 0.2];

/// `cos(a) + k sin(a)` (a rotation of `2a` about z).
pub fn about_k(half_angle: f64) -> DualQuaternion {
    DualQuaternion::from_rotation(Quaternion::new(
        half_angle.cos(),
        0.0,
        0.0,
        half_angle.sin(),
    ))
}

/// A pose from axis, angle (rad) and translation (m).
pub fn pose(axis: [f64; 3], angle: f64, t: [f64; 3]) -> DualQuaternion {
    DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&Vector3::from(axis).normalize(), angle),
        &Vector3::from(t),
    )
}

/// A closed loop on the LWR4+ (flange effector, ideal servo) at `Q0`, with the desired pose
/// displaced by `x_dr` from the start pose (`x_d = x_r(0) x_d^r`).
pub fn arm_loop(
    gains: Gains,
    x_dr: DualQuaternion,
    wrench: impl FnMut(f64, &DualQuaternion) -> Wrench,
) -> ClosedLoop<impl FnMut(f64, &DualQuaternion) -> Wrench> {
    let robot = Lwr4::with_flange();
    let x0 = robot.fk(&Vector7::from(Q0));
    let controller = Controller::new(robot, Q0, Some(x0 * x_dr)).expect("valid start");
    ClosedLoop::new(
        controller,
        Lwr4Plant::new(Vector7::from(Q0), ServoModel::Ideal),
        gains,
        DT,
        wrench,
    )
}

/// `‖2 vec6(log(short_way(x_r* x_d)))‖` style error: the paper's `e = 2 vec6(log x_d^r)`.
/// Largest joint distance of a command from the start configuration `Q0`, rad.
pub fn moved_from_start(q_cmd: &[f64; 7]) -> f64 {
    q_cmd
        .iter()
        .zip(Q0.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

pub fn error_norm(y: &dq::Vector6) -> f64 {
    2.0 * y.norm()
}

/// The pose error of the end-effector to the desired pose, `2 ‖switched_log(x* x_d)‖`.
pub fn ee_error(out: &ControlOutput) -> f64 {
    2.0 * (out.x.conj() * out.x_d).switched_log().vec6().norm()
}

/// Solution at time `t` of `m ë + b ė + k e = 0`, `e(0) = e0`, `ė(0) = 0` (overdamped or not).
pub fn linear_mode(m: f64, b: f64, k: f64, e0: f64, t: f64) -> f64 {
    let disc = b * b - 4.0 * m * k;
    if disc > 0.0 {
        let s = disc.sqrt();
        let (l1, l2) = ((-b + s) / (2.0 * m), (-b - s) / (2.0 * m));
        e0 * (l2 * (l1 * t).exp() - l1 * (l2 * t).exp()) / (l2 - l1)
    } else {
        let wd = (-disc).sqrt() / (2.0 * m);
        let sg = -b / (2.0 * m);
        e0 * (sg * t).exp() * ((wd * t).cos() - sg / wd * (wd * t).sin())
    }
}
