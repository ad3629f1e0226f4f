//! The moving desired pose in the core: a plan arrives waypoint by waypoint and moves `x_d`
//! in sample times; a second plan is refused unless it replaces; a fault ends the motion
//! and `clear-fault` does not resume it; a streamed sample is refused while a move runs.

use dq::DualQuaternion;
use telemetry::{EventKind, MotionInput, MotionInputKind, motion_change};

use super::test_support::{Driver, core};
use crate::rt::RtCommand;

fn commanding() -> Driver {
    let (core, _) = core();
    let mut d = Driver::new(core);
    for _ in 0..20 {
        d.cycle(true);
    }
    assert!(d.core.supervisor.fault().is_none());
    assert!(
        d.core.generator.is_some(),
        "command mode seeds the generator"
    );
    d
}

fn x_d(d: &Driver) -> DualQuaternion {
    d.core.x_d.expect("known in command mode")
}

fn shifted(x: &DualQuaternion, by: [f64; 3]) -> DualQuaternion {
    DualQuaternion::from_rotation_translation(x.p, &(x.translation() + dq::Vector3::from(by)))
}

fn waypoint(id: u32, index: u16, count: u16, time_s: f64, pose: &DualQuaternion) -> RtCommand {
    RtCommand::Motion(MotionInput {
        after_cycles: 0,
        kind: MotionInputKind::Waypoint,
        source: 1,
        replace: false,
        id,
        index,
        count,
        time_s,
        pose: pose.vec8().into(),
        twist: None,
    })
}

fn motion_changes(events: &super::EventList) -> Vec<u8> {
    events
        .iter()
        .filter_map(|e| match e.kind {
            EventKind::Motion { change, .. } => Some(change),
            _ => None,
        })
        .collect()
}

#[test]
fn a_move_takes_the_desired_pose_to_its_target_in_its_duration() {
    let mut d = commanding();
    let start = x_d(&d);
    let target = shifted(&start, [0.02, 0.0, 0.0]);
    let events = d.core.apply(waypoint(1, 0, 1, 1.0, &target));
    assert_eq!(motion_changes(&events), [motion_change::STARTED]);
    let logged = events
        .iter()
        .filter(|e| matches!(e.kind, EventKind::MotionInput(_)))
        .count();
    assert_eq!(logged, 1, "the input is logged as applied");
    let mut changes = Vec::new();
    // 1 s at 5 ms: 200 cycles.
    for k in 0..200 {
        let out = d.cycle_following();
        changes.extend(motion_changes(&out.events));
        if k == 100 {
            let half = x_d(&d).translation().x - start.translation().x;
            assert!((half - 0.01).abs() < 1e-3, "half-way at {half}");
        }
    }
    assert_eq!(
        changes,
        [motion_change::FINISHED],
        "{:?}",
        d.core.supervisor.fault()
    );
    assert!(x_d(&d).max_abs_diff(&target) < 1e-12);
    let output = d.core.controller.as_ref().unwrap().last_output();
    assert!(output.x_d.max_abs_diff(&target) < 1e-12);
    assert_eq!(d.core.counters().motion.plans_finished, 1);
}

#[test]
fn a_second_plan_is_refused_while_one_runs() {
    let mut d = commanding();
    let start = x_d(&d);
    d.core
        .apply(waypoint(1, 0, 1, 2.0, &shifted(&start, [0.02, 0.0, 0.0])));
    d.cycle(true);
    let events = d
        .core
        .apply(waypoint(2, 0, 1, 2.0, &shifted(&start, [0.0, 0.02, 0.0])));
    assert_eq!(motion_changes(&events), [motion_change::REFUSED]);
    let c = d.core.counters().motion;
    assert_eq!((c.plans_started, c.plans_refused), (1, 1));
    assert_eq!(c.last_refusal, Some((super::MotionRefusalKind::Busy, 2)));
}

#[test]
fn a_fault_ends_the_motion_and_clear_fault_does_not_resume_it() {
    let mut d = commanding();
    let start = x_d(&d);
    d.core
        .apply(waypoint(1, 0, 1, 2.0, &shifted(&start, [0.02, 0.0, 0.0])));
    for _ in 0..50 {
        d.cycle(true);
    }
    // The sensor goes quiet: a stale-sensor fault.
    let mut changes = Vec::new();
    for _ in 0..20 {
        changes.extend(motion_changes(&d.cycle(false).events));
    }
    assert!(d.core.supervisor.fault().is_some());
    assert_eq!(changes, [motion_change::FAULTED]);
    let stopped_at = x_d(&d);
    d.cycle(true);
    d.core.apply(RtCommand::ClearFault);
    for _ in 0..100 {
        d.cycle(true);
    }
    assert!(d.core.supervisor.fault().is_none(), "cleared");
    assert!(d.core.generator.as_ref().unwrap().is_idle());
    assert_eq!(x_d(&d), stopped_at, "x_d stays where the fault left it");
}

#[test]
fn a_streamed_sample_is_refused_during_a_move_and_taken_after_it() {
    let mut d = commanding();
    let start = x_d(&d);
    d.core
        .apply(waypoint(1, 0, 1, 0.5, &shifted(&start, [0.01, 0.0, 0.0])));
    d.core.apply(sample(1, &start));
    assert_eq!(d.core.counters().motion.samples_busy, 1);
    for _ in 0..120 {
        d.cycle(true);
    }
    let here = x_d(&d);
    let events = d.core.apply(sample(2, &shifted(&here, [0.0, 0.0, 0.005])));
    assert_eq!(motion_changes(&events), [motion_change::STARTED]);
    assert_eq!(d.core.counters().motion.samples_taken, 1);
    let mut changes = Vec::new();
    for _ in 0..400 {
        changes.extend(motion_changes(&d.cycle(true).events));
    }
    assert_eq!(
        changes,
        [motion_change::STREAM_SILENT, motion_change::AT_REST],
        "a stream that stops brakes to rest"
    );
}

#[test]
fn answering_ahead_a_move_runs_on_arrival_and_reaches_its_target() {
    let (core, _) = super::test_support::core_answering(crate::config::AnswerMode::Ahead);
    let mut d = Driver::new(core);
    for _ in 0..20 {
        d.cycle(true);
    }
    let ahead_before = d.core.counters().answered_ahead;
    assert!(ahead_before > 0, "answered ahead at rest");
    let start = x_d(&d);
    let target = shifted(&start, [0.0, 0.01, 0.0]);
    d.core.apply(waypoint(1, 0, 1, 0.5, &target));
    for _ in 0..100 {
        d.cycle_following();
    }
    assert!(x_d(&d).max_abs_diff(&target) < 1e-12);
    assert_eq!(d.core.counters().motion.plans_finished, 1);
    // At most the cycle after the end was prepared ahead again.
    assert!(d.core.counters().answered_ahead <= ahead_before + 1);
}

fn sample(seq: u32, x: &DualQuaternion) -> RtCommand {
    RtCommand::Motion(sample_input(seq, x))
}

fn sample_input(seq: u32, x: &DualQuaternion) -> MotionInput {
    MotionInput {
        after_cycles: 0,
        kind: MotionInputKind::StreamSample,
        source: 3,
        replace: false,
        id: seq,
        index: 0,
        count: 0,
        time_s: f64::from(seq) * 0.033,
        pose: x.vec8().into(),
        twist: None,
    }
}

#[test]
fn after_a_stop_a_stream_is_taken_again_once_it_paused_at_rest() {
    let mut d = commanding();
    let here = x_d(&d);
    d.core.apply(sample(1, &shifted(&here, [0.0, 0.0, 0.002])));
    for _ in 0..10 {
        d.cycle_following();
    }
    d.core.apply(RtCommand::Motion(MotionInput {
        kind: MotionInputKind::Stop,
        ..sample_input(0, &here)
    }));
    d.core.apply(sample(2, &here));
    assert_eq!(d.core.counters().motion.samples_stopped, 1);
    // At rest, with no samples for longer than the stream timeout (0.2 s = 40 cycles).
    for _ in 0..100 {
        d.cycle_following();
    }
    assert!(d.core.generator.as_ref().unwrap().is_idle());
    let events = d.core.apply(sample(3, &x_d(&d)));
    assert_eq!(motion_changes(&events), [motion_change::STARTED]);
    assert_eq!(d.core.counters().motion.samples_taken, 2);
}
