use super::*;
use crate::{Controller, Gains};

fn config() -> SafetyConfig {
    SafetyConfig {
        position_lower: [-2.9; 7],
        position_upper: [2.9; 7],
        position_margin: 0.05,
        joint_velocity: [0.2; 7],
        joint_acceleration: [2.0; 7],
        max_translation: 0.3,
        max_rotation: 1.0,
        max_force: 80.0,
        max_torque: 8.0,
        hold_deceleration: 1.0,
    }
}

fn pre(wrench: Wrench) -> PreCheck {
    PreCheck {
        q_measured: [0.1; 7],
        wrench,
        sensor: SensorHealth::Ok,
        quality_ok: true,
        fallback: false,
        motion: None,
    }
}

fn output() -> ControlOutput {
    let q = [0.0, 0.377, 0.1257, -0.5655, 0.0, 0.3, 0.0];
    let controller = Controller::new(kinematics::Lwr4::with_flange(), q, None).unwrap();
    *controller.last_output()
}

#[test]
fn wrench_beyond_limit_latches_until_cleared() {
    let mut s = Supervisor::new(config()).unwrap();
    assert_eq!(s.check_inputs(1, &pre(Wrench::ZERO)), None);
    let push = Wrench::new(dq::Vector3::new(90.0, 0.0, 0.0), dq::Vector3::zeros());
    let f = s.check_inputs(2, &pre(push)).unwrap();
    assert_eq!(
        (f.kind, f.cycle, f.value, f.limit),
        (FaultKind::Force, 2, 90.0, 80.0)
    );
    // Latched: a good cycle does not clear it, and the first fault is kept.
    let later = s.check_inputs(
        3,
        &PreCheck {
            quality_ok: false,
            ..pre(Wrench::ZERO)
        },
    );
    assert_eq!(later.unwrap().cycle, 2);
    assert_eq!(s.clear().unwrap().kind, FaultKind::Force);
    assert_eq!(s.check_inputs(4, &pre(Wrench::ZERO)), None);
}

#[test]
fn sensor_quality_fallback_and_nan_are_faults() {
    let cases = [
        (
            PreCheck {
                sensor: SensorHealth::Stale,
                ..pre(Wrench::ZERO)
            },
            FaultKind::SensorStale,
        ),
        (
            PreCheck {
                sensor: SensorHealth::Saturated,
                ..pre(Wrench::ZERO)
            },
            FaultKind::SensorSaturated,
        ),
        (
            PreCheck {
                quality_ok: false,
                ..pre(Wrench::ZERO)
            },
            FaultKind::FriQuality,
        ),
        (
            PreCheck {
                fallback: true,
                ..pre(Wrench::ZERO)
            },
            FaultKind::Fallback,
        ),
        (
            PreCheck {
                q_measured: [f64::NAN; 7],
                ..pre(Wrench::ZERO)
            },
            FaultKind::NonFinite,
        ),
    ];
    for (input, kind) in cases {
        let mut s = Supervisor::new(config()).unwrap();
        assert_eq!(s.check_inputs(7, &input).map(|f| f.kind), Some(kind));
    }
}

#[test]
fn command_checks_limits_with_braking_distance() {
    let mut s = Supervisor::new(config()).unwrap();
    let mut out = output();
    assert_eq!(s.check_command(1, &out, &[0.0; 7], 0.005), None);
    // 0.2 rad/s towards the upper limit brakes over 0.02 rad at 1 rad/s².
    out.q_cmd[3] = 2.9 - 0.05 - 0.015;
    out.qdot_cmd[3] = 0.2;
    let f = s
        .check_command(2, &out, &[0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0], 0.005)
        .unwrap();
    assert_eq!(f.kind, FaultKind::JointPosition(3));
    assert!((f.value - (2.9 - 0.065 + 0.02)).abs() < 1e-12);

    let mut s = Supervisor::new(config()).unwrap();
    let mut out = output();
    out.qdot_cmd[1] = 0.1;
    let f = s.check_command(1, &out, &[0.0; 7], 0.005).unwrap();
    assert_eq!(f.kind, FaultKind::JointAcceleration(1));
    out.qdot_cmd[1] = 0.3;
    let mut s = Supervisor::new(config()).unwrap();
    assert_eq!(
        s.check_command(1, &out, &out.qdot_cmd, 0.005).unwrap().kind,
        FaultKind::JointVelocity(1)
    );
}

#[test]
fn displacement_bound_in_translation() {
    let mut s = Supervisor::new(config()).unwrap();
    let mut out = output();
    let far = DualQuaternion::from_translation(&dq::Vector3::new(0.4, 0.0, 0.0));
    out.x_r = out.x_d * far;
    let f = s.check_command(1, &out, &[0.0; 7], 0.005).unwrap();
    assert_eq!(f.kind, FaultKind::Translation);
    assert!((f.value - 0.4).abs() < 1e-9);
    let _ = Gains::paper();
}

#[test]
fn hold_decelerates_without_steps() {
    let mut hold = Hold::start([0.0; 7], [0.2, -0.2, 0.0, 0.0, 0.0, 0.0, 0.05], 1.0);
    let mut previous = hold.q();
    let mut steps = 0;
    while !hold.is_still() && steps < 1000 {
        let q = hold.step(0.005);
        assert!((q[0] - previous[0]).abs() <= 0.2 * 0.005 + 1e-15);
        previous = q;
        steps += 1;
    }
    assert_eq!(steps, 40);
    // Distance = v² / (2 a) exactly for the trapezoid.
    assert!((hold.q()[0] - 0.02).abs() < 1e-12);
    assert!((hold.q()[1] + 0.02).abs() < 1e-12);
    assert!(
        Supervisor::new(SafetyConfig {
            max_force: f64::NAN,
            ..config()
        })
        .is_err()
    );
}

/// A measurement of `q` after `previous`, `elapsed_s` later, with `commanded` sent between.
fn moved(q: [f64; 7], previous: [f64; 7], commanded: [f64; 7], elapsed_s: f64) -> PreCheck {
    PreCheck {
        q_measured: q,
        motion: Some(MeasuredMotion {
            q_previous: previous,
            q_commanded: Some(commanded),
            elapsed_s,
        }),
        ..pre(Wrench::ZERO)
    }
}

#[test]
fn every_kind_is_listed_once_in_bit_order() {
    for (i, kind) in FaultKind::ALL.iter().enumerate() {
        assert_eq!(kind.bit(), 1 << i, "{}", kind.name());
        assert_eq!(FaultKind::from_bit(kind.bit()), Some(*kind));
    }
    let mut names: Vec<&str> = FaultKind::ALL.iter().map(|k| k.name()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), FaultKind::ALL.len(), "names are unique");
    assert_eq!(FaultKind::from_bit(1 << 30), None);
}

#[test]
fn a_measured_joint_outside_the_range_is_corrupt() {
    let mut q = [0.1; 7];
    q[3] = 1e30;
    let f = Supervisor::new(config())
        .unwrap()
        .check_inputs(7, &moved(q, [0.1; 7], [0.1; 7], 0.005));
    let f = f.expect("a fault");
    assert_eq!(f.kind, FaultKind::MeasuredPosition(3));
    assert_eq!(
        (f.value, f.limit),
        (1e30, 2.9 + MEASURED_RANGE_TOLERANCE_RAD)
    );
    // Just inside the tolerance beyond the limit: a real arm at its stop.
    q[3] = 2.9 + 0.04;
    let mut s = Supervisor::new(config()).unwrap();
    assert_eq!(
        s.check_inputs(
            7,
            &PreCheck {
                q_measured: q,
                ..pre(Wrench::ZERO)
            }
        ),
        None
    );
}

#[test]
fn a_jump_of_one_radian_is_too_fast_for_the_arm() {
    let mut q = [0.1; 7];
    q[2] += 1.0;
    let f = Supervisor::new(config())
        .unwrap()
        .check_inputs(9, &moved(q, [0.1; 7], [0.1; 7], 0.005))
        .expect("a fault");
    assert_eq!(f.kind, FaultKind::MeasuredVelocity(2));
    assert!((f.value - 200.0).abs() < 1e-9, "{}", f.value);
    let bound = MEASURED_SPEED_FACTOR * 0.2 + MEASURED_STEP_SLACK_RAD / 0.005;
    assert!((f.limit - bound).abs() < 1e-12);
}

#[test]
fn motion_at_the_speed_limit_passes_and_a_slower_arrival_allows_more() {
    let mut s = Supervisor::new(config()).unwrap();
    // 0.2 rad/s for 5 ms on every joint, the command a step ahead.
    let previous = [0.1; 7];
    let q = previous.map(|v| v + 0.2 * 0.005);
    let commanded = q.map(|v| v + 0.2 * 0.005);
    assert_eq!(
        s.check_inputs(1, &moved(q, previous, commanded, 0.005)),
        None
    );
    // Twice that step over 5 ms is still within the factor; over 20 ms (three lost) easily.
    let q2 = previous.map(|v| v + 0.4 * 0.005);
    assert_eq!(s.check_inputs(2, &moved(q2, previous, q2, 0.005)), None);
    let q3 = previous.map(|v| v + 0.2 * 0.020);
    assert_eq!(s.check_inputs(3, &moved(q3, previous, q3, 0.020)), None);
}

#[test]
fn a_measurement_far_from_the_command_is_corrupt_even_when_it_drifted_there() {
    let mut q = [0.1; 7];
    q[5] = 0.1 + 0.15;
    // It got there slowly (the previous measurement was close), but the command is at 0.1.
    let previous = q.map(|v| v - 0.0005);
    let f = Supervisor::new(config())
        .unwrap()
        .check_inputs(4, &moved(q, previous, [0.1; 7], 0.005))
        .expect("a fault");
    assert_eq!(f.kind, FaultKind::MeasuredTracking(5));
    assert!((f.value - 0.15).abs() < 1e-12);
    assert_eq!(f.limit, TRACKING_TOLERANCE_RAD);
    // With no command answering the previous measurement (the first cycle of command mode)
    // there is nothing to track.
    let mut first = moved(q, previous, [0.1; 7], 0.005);
    if let Some(m) = first.motion.as_mut() {
        m.q_commanded = None;
    }
    assert_eq!(
        Supervisor::new(config()).unwrap().check_inputs(4, &first),
        None
    );
}

#[test]
fn a_non_finite_previous_measurement_or_command_is_a_fault_not_a_pass() {
    let f = Supervisor::new(config())
        .unwrap()
        .check_inputs(4, &moved([0.1; 7], [f64::NAN; 7], [0.1; 7], 0.005))
        .expect("a fault");
    assert_eq!(f.kind, FaultKind::MeasuredVelocity(0));
}
