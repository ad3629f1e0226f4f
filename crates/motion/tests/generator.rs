//! The generator: one source at a time, moves that end on their target, stops within the
//! acceleration limits, streams that time out, and the stream block after a stop.

mod common;

use common::*;
use dq::{DualQuaternion, Vector3};
use motion::{
    Activity, Change, DEFAULT_NATURAL_FREQUENCY, Generator, GeneratorSettings, Limits, Refusal,
    Source, Twist, Waypoint,
};

const DT: f64 = 0.005;

fn settings() -> GeneratorSettings {
    GeneratorSettings {
        limits: Limits::default(),
        natural_frequency: DEFAULT_NATURAL_FREQUENCY,
        stream_timeout_s: 0.2,
    }
}

fn start() -> DualQuaternion {
    pose([0.0, 0.0, 1.0], 0.3, [0.5, 0.0, 0.6])
}

fn shifted(x: &DualQuaternion, by: [f64; 3]) -> DualQuaternion {
    DualQuaternion::from_rotation_translation(x.p, &(x.translation() + Vector3::from(by)))
}

fn target(pose: DualQuaternion, time: f64) -> [Waypoint; 1] {
    [Waypoint { time, pose }]
}

/// Steps until `done` or `max` steps; the changes seen and the largest speed and
/// acceleration (translation) on the way.
fn run(
    g: &mut Generator,
    max: usize,
    mut done: impl FnMut(&Generator) -> bool,
) -> (Vec<Change>, f64, f64) {
    let (mut changes, mut v_max, mut a_max) = (Vec::new(), 0.0f64, 0.0f64);
    let mut v_prev = g.desired().twist.linear;
    for _ in 0..max {
        let (d, change) = g.step(DT).expect("valid dt");
        changes.extend(change);
        v_max = v_max.max(d.twist.linear.norm());
        a_max = a_max.max((d.twist.linear - v_prev).norm() / DT);
        v_prev = d.twist.linear;
        if done(g) {
            break;
        }
    }
    (changes, v_max, a_max)
}

#[test]
fn a_move_from_the_limits_ends_on_its_target_at_rest() {
    let x0 = start();
    let goal = shifted(&x0, [0.05, 0.0, 0.0]);
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    g.start_plan(&target(goal, f64::NAN), Source::Move, 7, false)
        .expect("within limits");
    let status = g.status();
    assert_eq!(status.activity, Activity::Moving);
    assert_eq!(status.source, Some(Source::Move));
    assert!(status.duration_s > 0.5, "{}", status.duration_s);
    let (changes, v_max, a_max) = run(&mut g, 10_000, Generator::is_idle);
    assert_eq!(changes, vec![Change::Finished(7)]);
    assert!(g.desired().x.max_abs_diff(&goal) < 1e-12);
    assert!(v_max <= 0.1 + 1e-9, "{v_max}");
    assert!(a_max <= 0.25 + 1e-3, "{a_max}");
}

#[test]
fn fifty_millimetres_in_two_seconds_is_accepted_with_the_defaults() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    g.start_plan(
        &target(shifted(&x0, [0.0, 0.05, 0.0]), 2.0),
        Source::Move,
        1,
        false,
    )
    .expect("accepted as shipped");
}

#[test]
fn a_second_motion_is_busy_unless_it_replaces_the_first() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    g.start_plan(
        &target(shifted(&x0, [0.05, 0.0, 0.0]), 2.0),
        Source::Move,
        1,
        false,
    )
    .expect("valid");
    run(&mut g, 100, |_| false);
    let other = shifted(&x0, [0.0, 0.0, 0.03]);
    assert_eq!(
        g.start_plan(&target(other, 2.0), Source::Trajectory, 2, false),
        Err(Refusal::Busy { running: "move" })
    );
    g.start_plan(&target(other, 2.0), Source::Trajectory, 2, true)
        .expect("replaces");
    assert_eq!(g.status().activity, Activity::Stopping);
    let (changes, v_max, a_max) = run(&mut g, 10_000, Generator::is_idle);
    assert_eq!(changes, vec![Change::Started(2), Change::Finished(2)]);
    assert!(g.desired().x.max_abs_diff(&other) < 1e-12);
    assert!(
        v_max <= 0.1 + 1e-9 && a_max <= 0.25 + 1e-3,
        "{v_max} {a_max}"
    );
}

#[test]
fn a_plan_over_the_limits_is_refused_naming_the_limit() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    let refusal = g
        .start_plan(
            &target(shifted(&x0, [0.3, 0.0, 0.0]), 1.0),
            Source::Move,
            1,
            false,
        )
        .expect_err("0.3 m in 1 s is too fast");
    let text = refusal.to_string();
    assert!(
        text.contains("translation speed") && text.contains("0.1"),
        "{text}"
    );
    assert!(g.is_idle());
}

#[test]
fn stop_brakes_a_move_to_rest_within_the_acceleration_limit() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    g.start_plan(
        &target(shifted(&x0, [0.1, 0.0, 0.0]), f64::NAN),
        Source::Move,
        3,
        false,
    )
    .expect("valid");
    run(&mut g, 200, |_| false);
    let speed = g.desired().twist.linear.norm();
    assert!(speed > 0.05, "moving at {speed}");
    g.stop();
    let (changes, _, a_max) = run(&mut g, 10_000, Generator::is_idle);
    assert_eq!(changes, vec![Change::AtRest]);
    assert!(a_max <= 0.25 + 1e-9, "{a_max}");
    // Braking from v at a: v² / 2a further at most.
    let travelled = (g.desired().x.translation() - x0.translation()).norm();
    assert!(travelled < 0.1, "{travelled}");
}

#[test]
fn a_stream_is_followed_within_the_limits_and_brakes_when_it_goes_silent() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    let (mut v_max, mut changes) = (0.0f64, Vec::new());
    // 30 Hz samples along x at 0.05 m/s for 2 s, then silence.
    for k in 0..1000 {
        if k < 400 && k % 7 == 0 {
            let t = k as f64 * DT;
            g.stream_sample(&shifted(&x0, [0.05 * t, 0.0, 0.0]), None)
                .expect("taken");
        }
        let (d, change) = g.step(DT).expect("valid");
        changes.extend(change);
        v_max = v_max.max(d.twist.linear.norm());
    }
    assert_eq!(changes, vec![Change::StreamSilent, Change::AtRest]);
    assert!(v_max <= 0.1 + 1e-12, "{v_max}");
    assert!(g.is_idle());
    let x = g.desired().x.translation().x - x0.translation().x;
    assert!((x - 0.1).abs() < 0.01, "ended {x} m along x");
}

#[test]
fn the_twist_of_a_stream_removes_the_lag() {
    let x0 = start();
    let lag = |with_twist: bool| {
        let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
        let v = 0.04;
        let twist = Twist {
            angular: Vector3::zeros(),
            linear: Vector3::new(v, 0.0, 0.0),
        };
        let mut error = 0.0f64;
        for k in 0..800 {
            let t = k as f64 * DT;
            if k % 7 == 0 {
                let sample = shifted(&x0, [v * t, 0.0, 0.0]);
                g.stream_sample(&sample, with_twist.then_some(&twist))
                    .expect("taken");
            }
            let (d, _) = g.step(DT).expect("valid");
            if k > 600 {
                let truth = x0.translation().x + v * (t + DT);
                error = error.max((d.x.translation().x - truth).abs());
            }
        }
        error
    };
    let (without, with) = (lag(false), lag(true));
    assert!(without > 0.01, "{without}");
    assert!(with < 1e-3, "{with}");
}

#[test]
fn after_a_stop_the_stream_must_pause_before_it_is_taken_again() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    let sample = shifted(&x0, [0.01, 0.0, 0.0]);
    g.stream_sample(&sample, None).expect("taken");
    run(&mut g, 10, |_| false);
    g.stop();
    for _ in 0..100 {
        // Samples that keep coming are refused and keep the block.
        assert!(matches!(
            g.stream_sample(&sample, None),
            Err(Refusal::StreamStopped { .. })
        ));
        run(&mut g, 5, |_| false);
    }
    run(&mut g, 60, |_| false);
    g.stream_sample(&sample, None)
        .expect("taken after a pause of the timeout");
}

#[test]
fn a_stream_is_busy_during_a_move_and_a_halt_ends_any_motion_at_once() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    g.start_plan(
        &target(shifted(&x0, [0.05, 0.0, 0.0]), 2.0),
        Source::Move,
        1,
        false,
    )
    .expect("valid");
    run(&mut g, 50, |_| false);
    assert_eq!(
        g.stream_sample(&x0, None),
        Err(Refusal::Busy { running: "move" })
    );
    let before = g.desired().x;
    g.halt();
    assert!(g.is_idle());
    assert_eq!(g.desired().x, before);
    assert_eq!(g.desired().twist, Twist::zero());
}

#[test]
fn identical_inputs_give_identical_bits() {
    let x0 = start();
    let drive = || {
        let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
        let mut out = Vec::new();
        for k in 0..600 {
            if k == 10 {
                g.start_plan(
                    &target(shifted(&x0, [0.02, 0.01, 0.0]), 1.0),
                    Source::Move,
                    1,
                    false,
                )
                .expect("valid");
            }
            if k == 150 {
                g.stop();
            }
            if k > 400 && k % 9 == 0 {
                let _ = g.stream_sample(&shifted(&x0, [0.0, 0.0, 0.001 * k as f64]), None);
            }
            out.push(g.step(DT).expect("valid").0.x.vec8());
        }
        out
    };
    assert_eq!(drive(), drive());
}

#[test]
fn a_plan_that_replaces_a_stream_blocks_it_until_it_pauses() {
    let x0 = start();
    let mut g = Generator::at_rest(&x0, &settings()).expect("valid");
    let sample = shifted(&x0, [0.01, 0.0, 0.0]);
    g.stream_sample(&sample, None).expect("taken");
    run(&mut g, 20, |_| false);
    g.start_plan(&target(x0, 1.0), Source::Move, 5, true)
        .expect("replaces the stream");
    // The stream keeps sending through the plan and after it: refused all along.
    let mut changes = Vec::new();
    for k in 0..600 {
        if k % 10 == 0 {
            assert!(g.stream_sample(&sample, None).is_err(), "taken at step {k}");
        }
        changes.extend(g.step(DT).expect("valid").1);
    }
    assert_eq!(changes, vec![Change::Started(5), Change::Finished(5)]);
    assert!(g.is_idle());
    // Once it has paused for longer than its timeout, it is taken again.
    run(&mut g, 60, |_| false);
    g.stream_sample(&x0, None).expect("taken after its pause");
}
