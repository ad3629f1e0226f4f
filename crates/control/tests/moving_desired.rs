//! A desired pose that moves (issue 22, point 1): at rest it is the fixed-pose law bit for
//! bit; in free motion `x_r = x_d`; under a wrench the displacement from a moving `x_d`
//! follows the same dynamics as at rest.

mod common;

use common::*;
use control::{Admittance, ControlInput, Controller, DesiredMotion, Gains, Wrench};
use dq::{DualQuaternion, Vector3, Vector7};
use kinematics::Lwr4;
use motion::{Desired, Limits, Segment};

fn motion_of(d: &Desired) -> DesiredMotion {
    DesiredMotion {
        x: d.x,
        x_dot: d.x_dot,
        x_ddot: d.x_ddot,
    }
}

/// A 3 s move of 0.1 m and 0.4 rad from `x0` (within generous limits).
fn move_from(x0: &DualQuaternion) -> Segment {
    let x1 = *x0 * pose([0.2, 1.0, -0.3], 0.4, [0.06, -0.05, 0.06]);
    let limits = Limits {
        translation_speed: 0.2,
        rotation_speed: 0.5,
        translation_acceleration: 0.5,
        rotation_acceleration: 1.0,
    };
    Segment::with_duration(x0, &x1, 3.0, &limits).expect("within the limits")
}

fn wrench_at(t: f64) -> Wrench {
    Wrench::new(
        Vector3::new((0.5 * t).sin() * 4.0, 1.0, -2.0),
        Vector3::new(0.0, 0.1, 0.0),
    )
}

#[test]
fn a_desired_pose_at_rest_is_bit_identical_to_the_fixed_pose_step() {
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let x_d = robot.fk(&Vector7::from(Q0)) * pose([0.2, 0.4, 1.0], 0.6, [0.04, -0.03, 0.02]);
    let mut fixed = Controller::new(robot, Q0, Some(x_d)).expect("valid");
    let mut moving = fixed;
    for k in 0..2000 {
        let input = |c: &Controller| ControlInput {
            q_measured: c.q_cmd(),
            wrench_base: wrench_at(k as f64 * DT),
            dt: DT,
        };
        let a = fixed.step(&input(&fixed), &gains);
        let b = moving.step_moving(&input(&moving), &DesiredMotion::at_rest(x_d), &gains);
        // Debug prints every f64 so that it reads back to the same bits (and -0 as -0).
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "cycle {k}");
    }
}

#[test]
fn with_no_wrench_the_reference_is_the_moving_desired_pose() {
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let x0 = robot.fk(&Vector7::from(Q0));
    let path = move_from(&x0);
    let mut c = Controller::new(robot, Q0, None).expect("valid");
    let mut worst = 0.0f64;
    let mut tracking = 0.0f64;
    for k in 1..=800 {
        let d = path.evaluate(k as f64 * DT);
        let input = ControlInput {
            q_measured: c.q_cmd(),
            wrench_base: Wrench::ZERO,
            dt: DT,
        };
        let out = c.step_moving(&input, &motion_of(&d), &gains);
        assert!(out.fault.is_none(), "cycle {k}: {:?}", out.fault);
        worst = worst
            .max(out.x_r.max_abs_diff(&d.x))
            .max(out.x_r_dot.max_abs_diff(&d.x_dot))
            .max(out.x_r_ddot.max_abs_diff(&d.x_ddot));
        assert_eq!(out.x_d, d.x);
        let reached = robot.fk(&Vector7::from(out.q_cmd));
        tracking = tracking.max(reached.max_abs_diff(&d.x).min(reached.max_abs_diff(&-d.x)));
    }
    assert!(worst < 1e-12, "x_r - x_d: {worst:e}");
    assert_eq!(c.x_d(), path.end());
    // The inner loop follows: the commanded pose stays near x_d all along the path.
    assert!(tracking < 5e-3, "tracking {tracking}");
}

#[test]
fn under_a_wrench_the_displacement_from_a_moving_desired_pose_has_the_dynamics_at_rest() {
    let gains = Gains::paper();
    let x0 = pose([0.3, -0.5, 0.8], 0.7, [0.5, -0.1, 0.6]);
    let path = move_from(&x0);
    let mut at_rest = Admittance::at_rest(x0);
    let mut moving = at_rest;
    let mut x_d_before = x0;
    let force = Vector3::new(3.0, -2.0, 1.0);
    let torque = Vector3::new(0.2, 0.1, -0.3);
    let (mut dy, mut dzeta) = (0.0f64, 0.0f64);
    for k in 1..=1000 {
        let d = path.evaluate(k as f64 * DT);
        // The same wrench seen from the desired frame: it turns with x_d (the step expresses
        // it in the x_r it starts from, which sits on the previous x_d).
        let turn = (x_d_before.p * x0.p.conj()).rotation_matrix();
        let turning = Wrench::new(turn * force, turn * torque);
        let a = at_rest
            .step(&x0, &Wrench::new(force, torque), &gains, DT)
            .expect("finite");
        let b = moving
            .step_moving(&x_d_before, &motion_of(&d), &turning, &gains, DT)
            .expect("finite");
        x_d_before = d.x;
        dy = dy.max((a.y - b.y).amax());
        dzeta = dzeta.max((a.zeta - b.zeta).amax());
    }
    // Same displacement and twist (to rounding), in translation and in rotation.
    assert!(dy < 1e-10, "y: {dy:e}");
    assert!(dzeta < 1e-10, "ζ: {dzeta:e}");
    // And the displacement is not trivial: the wrench pushed the reference away.
    let y = at_rest
        .step(&x0, &Wrench::ZERO, &gains, DT)
        .expect("finite")
        .y;
    assert!(y.amax() > 1e-3, "{y:?}");
}
