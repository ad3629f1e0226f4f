//! A single move: exact ends, the path `x0 (x0* x1)^s`, C² timing, analytic derivatives,
//! the short way round, and the limits.

mod common;

use common::*;
use dq::{DualQuaternion, Vector3};
use motion::{Limit, Limits, MAX_SEGMENT_ANGLE, MotionError, Segment};

fn generous() -> Limits {
    Limits {
        translation_speed: 1.0,
        rotation_speed: 2.0,
        translation_acceleration: 2.0,
        rotation_acceleration: 4.0,
    }
}

fn planned() -> Segment {
    let (x0, x1) = start_and_target();
    Segment::with_duration(&x0, &x1, 3.0, &generous()).expect("within the limits")
}

#[test]
fn ends_are_exact_and_at_rest() {
    let (x0, x1) = start_and_target();
    let seg = planned();
    let start = seg.evaluate(0.0);
    let end = seg.evaluate(seg.duration());
    assert_eq!(start.x, x0);
    assert_eq!(end.x, x1);
    for d in [start, end, seg.evaluate(-1.0), seg.evaluate(10.0)] {
        assert_eq!(d.x_dot, DualQuaternion::ZERO);
        assert_eq!(d.x_ddot, DualQuaternion::ZERO);
    }
    // The formula itself lands on the target too, to rounding.
    assert!(seg.pose_at(1.0).max_abs_diff(&x1) < 1e-15);
    assert!(seg.evaluate(3.0 - 1e-12).x.max_abs_diff(&x1) < 1e-14);
}

#[test]
fn the_path_is_x0_times_the_power_s_of_x0_conj_x1() {
    let (x0, x1) = start_and_target();
    let seg = planned();
    let delta = (x0.conj() * x1).short_way();
    for k in 0..=20 {
        let s = k as f64 / 20.0;
        let dq_robotics = x0 * delta.log().scale(s).exp();
        let ours = seg.pose_at(s);
        assert!(ours.max_abs_diff(&dq_robotics) < 1e-14, "s = {s}");
        // Straight line: the translation is the linear interpolation.
        let p = x0.translation() * (1.0 - s) + x1.translation() * s;
        assert!((ours.translation() - p).amax() < 1e-15, "s = {s}");
    }
}

#[test]
fn analytic_derivatives_match_finite_differences() {
    let seg = planned();
    let h = 1e-5;
    for k in 1..30 {
        let t = k as f64 * 0.1;
        let d = seg.evaluate(t);
        let (before, after) = (seg.evaluate(t - h), seg.evaluate(t + h));
        let x_dot = difference(&before.x, &after.x, 2.0 * h);
        let x_ddot = difference(&before.x_dot, &after.x_dot, 2.0 * h);
        let e1 = relative_error(&d.x_dot, &x_dot, magnitude(&d.x_dot));
        let e2 = relative_error(&d.x_ddot, &x_ddot, magnitude(&d.x_ddot));
        assert!(e1 < 1e-6, "ẋ at t = {t}: {e1:e}");
        assert!(e2 < 1e-6, "ẍ at t = {t}: {e2:e}");
        // The twist is ω = vec3(2 ṙ r*) and ṗ, in the base frame.
        let omega = (d.x_dot.p * d.x.p.conj()).scale(2.0).vec3();
        assert!((omega - d.twist.angular).amax() < 1e-14, "ω at t = {t}");
        let p_dot = (after.x.translation() - before.x.translation()) / (2.0 * h);
        let ep = (p_dot - d.twist.linear).amax() / d.twist.linear.amax().max(1e-3);
        assert!(ep < 1e-6, "ṗ at t = {t}: {ep:e}");
        let w_dot = (after.twist.angular - before.twist.angular) / (2.0 * h);
        let ew = (w_dot - d.acceleration.angular).amax() / d.acceleration.angular.amax().max(1e-3);
        assert!(ew < 1e-6, "ω̇ at t = {t}: {ew:e}");
    }
}

#[test]
fn velocity_and_acceleration_are_continuous_and_vanish_at_the_ends() {
    let seg = planned();
    let n = 30_000;
    let dt = seg.duration() / n as f64;
    let mut previous = seg.evaluate(0.0);
    let (mut jump_v, mut jump_a) = (0.0f64, 0.0f64);
    for k in 1..=n + 10 {
        let d = seg.evaluate(k as f64 * dt);
        jump_v = jump_v.max(d.x_dot.max_abs_diff(&previous.x_dot));
        jump_a = jump_a.max(d.x_ddot.max_abs_diff(&previous.x_ddot));
        previous = d;
    }
    // Continuous: the change per step shrinks with the step (bounded by jerk * dt).
    assert!(jump_v < 1e-3, "{jump_v}");
    assert!(jump_a < 2e-3, "{jump_a}");
    // Near the ends velocity goes as t², acceleration as t.
    for t in [1e-6, seg.duration() - 1e-6] {
        let d = seg.evaluate(t);
        assert!(magnitude(&d.x_dot) < 1e-9, "{t}");
        assert!(magnitude(&d.x_ddot) < 1e-3, "{t}");
    }
}

#[test]
fn a_target_and_its_negative_give_the_same_motion_the_short_way() {
    let (x0, x1) = start_and_target();
    let plus = Segment::with_duration(&x0, &x1, 3.0, &generous()).expect("valid");
    let minus = Segment::with_duration(&x0, &-x1, 3.0, &generous()).expect("valid");
    for k in 0..=30 {
        let t = k as f64 * 0.1;
        assert_eq!(plus.evaluate(t), minus.evaluate(t), "t = {t}");
    }
    // A rotation of 1.5π given as is would be the long way: it turns 0.5π the other way.
    let long = pose([0.0, 0.0, 1.0], 1.5 * core::f64::consts::PI, [0.0; 3]);
    let seg = Segment::from_limits(&DualQuaternion::ONE, &long, &Limits::default()).unwrap();
    assert!((seg.angle() - 0.5 * core::f64::consts::PI).abs() < 1e-12);
    let mid = seg.evaluate(0.5 * seg.duration());
    assert!(mid.twist.angular.z < 0.0, "turns by -z");
}

#[test]
fn computed_durations_respect_every_limit() {
    let (x0, x1) = start_and_target();
    let cases = [
        (x0, x1),
        (x0, x0 * pose([1.0, 0.0, 0.0], 0.0, [0.05, 0.0, 0.0])),
        (x0, x0 * pose([0.0, 1.0, 0.0], 0.3, [0.0; 3])),
    ];
    let limits = Limits::default();
    for (a, b) in cases {
        let seg = Segment::from_limits(&a, &b, &limits).expect("valid");
        let n = 4000;
        let (mut v, mut w, mut acc, mut alpha) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for k in 0..=n {
            let d = seg.evaluate(seg.duration() * k as f64 / n as f64);
            v = v.max(d.twist.linear.norm());
            w = w.max(d.twist.angular.norm());
            acc = acc.max(d.acceleration.linear.norm());
            alpha = alpha.max(d.acceleration.angular.norm());
        }
        let slack = 1.0 + 1e-9;
        assert!(v <= limits.translation_speed * slack, "{v}");
        assert!(w <= limits.rotation_speed * slack, "{w}");
        assert!(acc <= limits.translation_acceleration * slack, "{acc}");
        assert!(alpha <= limits.rotation_acceleration * slack, "{alpha}");
        // The binding limit is reached (to sampling accuracy): the duration is the shortest.
        let ratio = [
            v / limits.translation_speed,
            w / limits.rotation_speed,
            acc / limits.translation_acceleration,
            alpha / limits.rotation_acceleration,
        ]
        .into_iter()
        .fold(0.0, f64::max);
        assert!(ratio > 0.999, "{ratio}");
        // Shorter is refused.
        assert!(Segment::with_duration(&a, &b, seg.duration() * 0.99, &limits).is_err());
    }
}

#[test]
fn a_50_mm_move_in_2_s_is_accepted_with_the_default_limits() {
    let (x0, _) = start_and_target();
    let x1 = DualQuaternion::from_translation(&Vector3::new(0.03, -0.04, 0.0)) * x0;
    let seg = Segment::with_duration(&x0, &x1, 2.0, &Limits::default()).expect("accepted");
    assert!((seg.distance() - 0.05).abs() < 1e-12);
}

#[test]
fn a_requested_duration_over_a_limit_is_refused_with_the_limit_and_the_number() {
    let x0 = DualQuaternion::ONE;
    let x1 = pose([0.0, 0.0, 1.0], 0.0, [0.5, 0.0, 0.0]);
    let err = Segment::with_duration(&x0, &x1, 2.0, &Limits::default()).unwrap_err();
    assert!(matches!(
        err,
        MotionError::LimitExceeded {
            index: 1,
            limit: Limit::TranslationSpeed,
            ..
        }
    ));
    assert_eq!(
        err.to_string(),
        "waypoint 1: the peak translation speed would be 0.468750 m/s, over the limit of 0.1 m/s"
    );
    let turn = pose([0.0, 1.0, 0.0], 1.0, [0.0; 3]);
    let err = Segment::with_duration(&x0, &turn, 2.2, &Limits::default()).unwrap_err();
    // 1.875 * 1 / 2.2 = 0.852 rad/s > 0.5 rad/s.
    assert!(
        err.to_string()
            .contains("rotation speed would be 0.852273 rad/s, over the limit of 0.5 rad/s"),
        "{err}"
    );
}

#[test]
fn bad_inputs_are_refused_and_named() {
    let x0 = DualQuaternion::ONE;
    let x1 = pose([0.0, 0.0, 1.0], 0.2, [0.01, 0.0, 0.0]);
    let l = Limits::default();
    assert_eq!(
        Segment::with_duration(&x0.scale(1.1), &x1, 2.0, &l),
        Err(MotionError::NotUnitPose { index: 0 })
    );
    assert_eq!(
        Segment::with_duration(&x0, &x1.scale(f64::NAN), 2.0, &l),
        Err(MotionError::NonFinitePose { index: 1 })
    );
    for bad in [0.0, -1.0, f64::INFINITY, f64::NAN] {
        assert!(matches!(
            Segment::with_duration(&x0, &x1, bad, &l),
            Err(MotionError::InvalidTime { index: 1, .. })
        ));
    }
    let half = pose([1.0, 0.0, 0.0], MAX_SEGMENT_ANGLE + 1e-3, [0.0; 3]);
    let err = Segment::from_limits(&x0, &half, &l).unwrap_err();
    assert!(
        matches!(err, MotionError::HalfTurn { index: 1, .. }),
        "{err}"
    );
}

#[test]
fn a_move_of_zero_length_takes_no_time() {
    let (x0, _) = start_and_target();
    let seg = Segment::from_limits(&x0, &x0, &Limits::default()).expect("valid");
    // The rounding residue of r0* r0 is an angle of ~1e-16 rad, so √(5.77 φ / α) ~ 1e-8 s.
    assert!(seg.duration() < 1e-6, "{}", seg.duration());
    assert_eq!(seg.evaluate(0.0).x, x0);
    assert_eq!(seg.evaluate(1.0).x, x0);
}
