//! Multi-waypoint trajectories: through each waypoint at its time and at rest, C² across
//! waypoints, validation naming the waypoint, times derived from the limits.

mod common;

use common::*;
use dq::DualQuaternion;
use motion::{Limit, Limits, MotionError, Trajectory, Waypoint};

fn square() -> [DualQuaternion; 5] {
    let (x0, _) = start_and_target();
    [
        x0,
        x0 * pose([0.0, 0.0, 1.0], 0.2, [0.05, 0.0, 0.0]),
        x0 * pose([0.0, 0.0, 1.0], 0.4, [0.05, 0.05, 0.0]),
        -(x0 * pose([0.0, 1.0, 0.0], 0.3, [0.0, 0.05, 0.02])),
        x0,
    ]
}

fn timed(times: [f64; 5]) -> Result<Trajectory<8>, MotionError> {
    let poses = square();
    let waypoints: Vec<Waypoint> = times
        .iter()
        .zip(poses)
        .map(|(&time, pose)| Waypoint { time, pose })
        .collect();
    Trajectory::timed(&waypoints, &Limits::default())
}

#[test]
fn it_passes_every_waypoint_at_its_time_and_at_rest() {
    let times = [1.0, 3.0, 5.0, 7.5, 10.0];
    let plan = timed(times).expect("within the limits");
    assert_eq!(plan.len(), 5);
    assert_eq!((plan.start_time(), plan.end_time()), (1.0, 10.0));
    for (k, (&t, pose)) in times.iter().zip(square()).enumerate() {
        let d = plan.evaluate(t);
        // The same pose; waypoint 3 was given with the other sign.
        let same = d.x.max_abs_diff(&pose).min(d.x.max_abs_diff(&-pose));
        assert!(same < 1e-15, "waypoint {k}: {same:e}");
        assert_eq!(d.x_dot, DualQuaternion::ZERO, "waypoint {k}");
        assert_eq!(d.x_ddot, DualQuaternion::ZERO, "waypoint {k}");
    }
    assert_eq!(plan.evaluate(0.0).x, square()[0]);
    assert_eq!(plan.evaluate(20.0), plan.evaluate(10.0));
}

#[test]
fn the_path_is_continuous_and_c2_across_waypoints() {
    let plan = timed([0.0, 2.0, 4.0, 6.5, 9.0]).expect("valid");
    let dt = 1e-4;
    let mut previous = plan.evaluate(0.0);
    let (mut jump_x, mut jump_v, mut jump_a) = (0.0f64, 0.0f64, 0.0f64);
    for k in 1..=90_000 {
        let d = plan.evaluate(k as f64 * dt);
        jump_x = jump_x.max(d.x.max_abs_diff(&previous.x));
        jump_v = jump_v.max(d.x_dot.max_abs_diff(&previous.x_dot));
        jump_a = jump_a.max(d.x_ddot.max_abs_diff(&previous.x_ddot));
        previous = d;
    }
    // No sign flip at waypoint 3, no jump anywhere.
    assert!(jump_x < 1e-4, "{jump_x}");
    assert!(jump_v < 1e-4, "{jump_v}");
    assert!(jump_a < 1e-3, "{jump_a}");
}

#[test]
fn derivatives_match_finite_differences_inside_every_segment() {
    let plan = timed([0.0, 2.0, 4.0, 6.5, 9.0]).expect("valid");
    let h = 1e-5;
    for k in 1..90 {
        let t = k as f64 * 0.1 + 0.05;
        let d = plan.evaluate(t);
        let x_dot = difference(&plan.evaluate(t - h).x, &plan.evaluate(t + h).x, 2.0 * h);
        let x_ddot = difference(
            &plan.evaluate(t - h).x_dot,
            &plan.evaluate(t + h).x_dot,
            2.0 * h,
        );
        assert!(
            relative_error(&d.x_dot, &x_dot, magnitude(&d.x_dot)) < 1e-6,
            "t = {t}"
        );
        assert!(
            relative_error(&d.x_ddot, &x_ddot, magnitude(&d.x_ddot)) < 1e-6,
            "t = {t}"
        );
    }
}

#[test]
fn errors_name_the_waypoint() {
    assert_eq!(
        timed([0.0, 2.0, 2.0, 6.0, 8.0]).unwrap_err(),
        MotionError::TimesNotIncreasing {
            index: 2,
            time: 2.0,
            previous: 2.0
        }
    );
    assert!(matches!(
        timed([0.0, 2.0, 4.0, f64::NAN, 8.0]),
        Err(MotionError::InvalidTime { index: 3, .. })
    ));
    // 50 mm in 0.3 s: peak 0.3125 m/s.
    let err = timed([0.0, 2.0, 2.3, 6.0, 8.0]).unwrap_err();
    assert!(
        matches!(
            err,
            MotionError::LimitExceeded {
                index: 2,
                limit: Limit::TranslationSpeed,
                ..
            }
        ),
        "{err}"
    );
    assert!(
        err.to_string()
            .starts_with("waypoint 2: the peak translation speed would be 0.3125"),
        "{err}"
    );
    let mut poses = square();
    poses[3] = poses[3].scale(1.01);
    let waypoints: Vec<Waypoint> = poses
        .iter()
        .enumerate()
        .map(|(k, &pose)| Waypoint {
            time: 2.0 * k as f64,
            pose,
        })
        .collect();
    assert_eq!(
        Trajectory::<8>::timed(&waypoints, &Limits::default()).unwrap_err(),
        MotionError::NotUnitPose { index: 3 }
    );
    assert_eq!(
        Trajectory::<4>::timed(&waypoints, &Limits::default()).unwrap_err(),
        MotionError::WaypointCount {
            count: 5,
            capacity: 4
        }
    );
    assert_eq!(
        Trajectory::<4>::timed(&waypoints[..1], &Limits::default()).unwrap_err(),
        MotionError::WaypointCount {
            count: 1,
            capacity: 4
        }
    );
}

#[test]
fn times_from_the_limits_are_the_shortest_per_segment_and_respect_them() {
    let limits = Limits::default();
    let plan = Trajectory::<8>::from_limits(&square(), &limits).expect("valid");
    assert_eq!(plan.start_time(), 0.0);
    for (k, seg) in plan.segments().iter().enumerate() {
        let expected = limits.min_duration(seg.distance(), seg.angle());
        assert_eq!(seg.duration(), expected, "segment {k}");
        let elapsed = plan.time(k + 1).unwrap() - plan.time(k).unwrap();
        assert!((elapsed - expected).abs() < 1e-12, "segment {k}");
    }
    let n = 20_000;
    let slack = 1.0 + 1e-9;
    for k in 0..=n {
        let d = plan.evaluate(plan.end_time() * k as f64 / n as f64);
        assert!(d.twist.linear.norm() <= limits.translation_speed * slack);
        assert!(d.twist.angular.norm() <= limits.rotation_speed * slack);
        assert!(d.acceleration.linear.norm() <= limits.translation_acceleration * slack);
        assert!(d.acceleration.angular.norm() <= limits.rotation_acceleration * slack);
    }
    let last = plan.evaluate(plan.end_time()).x;
    assert!(
        last.max_abs_diff(&square()[4])
            .min(last.max_abs_diff(&-square()[4]))
            < 1e-15
    );
}
