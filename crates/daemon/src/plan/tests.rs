//! Plans from the shipped configuration at the arm's usual start: what passes, and every
//! refusal names what it refuses.

use dq::{DualQuaternion, Vector7};

use super::*;
use crate::config::Config;

const Q: [f64; 7] = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];

fn basis() -> (PlanBasis, DualQuaternion) {
    let config = Config::shipped().unwrap();
    let basis = PlanBasis::of(&config);
    let x = basis.robot.fk(&Vector7::from(Q));
    (basis, x)
}

fn point(translation_m: [f64; 3], time_s: Option<f64>) -> RequestWaypoint {
    RequestWaypoint {
        line: None,
        time_s,
        translation_m,
        rotation: None,
    }
}

fn request(
    source: RequestSource,
    relative: bool,
    waypoints: Vec<RequestWaypoint>,
) -> MotionRequest {
    MotionRequest {
        source,
        frame: Frame::Base,
        relative,
        waypoints,
        replace: false,
    }
}

#[test]
fn fifty_millimetres_in_two_seconds_passes_as_shipped_and_lands_where_asked() {
    let (basis, x) = basis();
    let r = request(
        RequestSource::Move,
        true,
        vec![point([0.05, 0.0, 0.0], Some(2.0))],
    );
    let plan = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).expect("accepted");
    let target = plan.waypoints[0].pose;
    let d = target.translation() - x.translation();
    assert!((d - dq::Vector3::new(0.05, 0.0, 0.0)).norm() < 1e-12);
    assert!(
        target.rotation().dot(&x.rotation()).abs() > 1.0 - 1e-12,
        "rotation kept"
    );
    assert_eq!(plan.report.duration_s, 2.0);
    assert!(plan.report.max_tracking_m < 0.01, "{:?}", plan.report);
}

#[test]
fn a_move_too_fast_for_the_limits_is_refused_with_the_limit_and_the_number() {
    let (basis, x) = basis();
    let r = request(
        RequestSource::Move,
        true,
        vec![point([0.2, 0.0, 0.0], Some(1.0))],
    );
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(
        e.contains("translation speed") && e.contains("0.375") && e.contains("0.1"),
        "{e}"
    );
}

#[test]
fn a_waypoint_outside_the_workspace_is_refused_naming_axis_and_bound() {
    let (basis, x) = basis();
    let mut w = point([0.0, 0.0, 1.4], None);
    w.line = Some(3);
    let r = request(RequestSource::Trajectory, false, vec![w]);
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(
        e.contains("waypoint 1 (line 3)") && e.contains("z = 1.4000 m") && e.contains("1.25"),
        "{e}"
    );
}

#[test]
fn a_plan_into_a_joint_limit_is_refused_with_its_time_and_joint() {
    let (basis, x) = basis();
    // Straight away from the shoulder: the elbow straightens into the singularity.
    let p = x.translation();
    let away = (p - dq::Vector3::new(0.0, 0.0, 0.31)).normalize();
    let target = p + away * 0.2;
    assert!(
        basis.motion.outside_workspace(&target).is_none(),
        "{target:?}"
    );
    let r = request(
        RequestSource::Move,
        false,
        vec![point([target.x, target.y, target.z], Some(20.0))],
    );
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(e.starts_with("at t = "), "{e}");
    assert!(e.contains("joint") || e.contains("singular"), "{e}");
}

#[test]
fn times_for_some_waypoints_only_are_refused() {
    let (basis, x) = basis();
    let p = x.translation();
    let r = request(
        RequestSource::Trajectory,
        false,
        vec![
            point([p.x, p.y, p.z + 0.01], Some(1.0)),
            point([p.x, p.y, p.z], None),
        ],
    );
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(e.contains("every waypoint or for none"), "{e}");
}

#[test]
fn a_limit_error_of_a_file_names_the_line() {
    let (basis, x) = basis();
    let p = x.translation();
    let mut a = point([p.x, p.y, p.z + 0.01], Some(1.0));
    a.line = Some(2);
    let mut b = point([p.x + 0.2, p.y, p.z + 0.01], Some(1.5));
    b.line = Some(3);
    let r = request(RequestSource::Trajectory, false, vec![a, b]);
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(e.starts_with("waypoint 2 (line 3):"), "{e}");
}

#[test]
fn the_tool_frame_moves_along_the_effector_axes() {
    let (basis, x) = basis();
    let mut r = request(
        RequestSource::Move,
        true,
        vec![point([0.0, 0.0, 0.03], None)],
    );
    r.frame = Frame::Tool;
    let plan = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).expect("accepted");
    let moved = plan.waypoints[0].pose.translation() - x.translation();
    let z_tool = x.rotation().rotation_matrix().column(2).into_owned();
    assert!((moved - z_tool * 0.03).norm() < 1e-12, "{moved:?}");
    // From the limits of x_d, slowed if the joints could not follow.
    assert!(plan.waypoints[0].time.is_nan() || plan.slowed_by > 1.0);
}

#[test]
fn a_non_unit_rotation_is_refused() {
    let (basis, x) = basis();
    let mut w = point([0.0, 0.0, 0.0], None);
    w.rotation = Some([1.0, 0.1, 0.0, 0.0]);
    let r = request(RequestSource::Move, true, vec![w]);
    let e = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(e.contains("norm"), "{e}");
}

#[test]
fn an_untimed_move_the_joints_cannot_follow_is_slowed_and_a_timed_one_refused() {
    let (mut basis, x) = basis();
    // Joint speed limits half the shipped: the shortest 50 mm move needs more.
    for v in &mut basis.safety.joint_velocity {
        *v *= 0.5;
    }
    let mut spec = *basis.gains.spec();
    spec.limits.joint_velocity *= 0.5;
    basis.gains = control::Gains::new(spec).unwrap();
    let r = request(
        RequestSource::Move,
        true,
        vec![point([0.05, 0.0, 0.0], None)],
    );
    let plan = plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).expect("slowed");
    assert!(plan.slowed_by > 1.0, "{}", plan.slowed_by);
    assert!(plan.waypoints[0].time.is_finite());
    let r = request(
        RequestSource::Move,
        true,
        vec![point([0.05, 0.0, 0.0], Some(1.1))],
    );
    let e = super::plan(&basis, &x, &Q, &control::Wrench::ZERO, &r).unwrap_err();
    assert!(
        e.contains("speed limit") && e.contains("longer --duration"),
        "{e}"
    );
}
