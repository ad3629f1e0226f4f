//! The streamed-reference filter: a 30 Hz stream becomes a smooth 1 kHz reference within the
//! limits and converges; `stop` brakes within the acceleration limits; bad input is refused.

mod common;

use common::*;
use dq::{DualQuaternion, Quaternion};
use motion::{DEFAULT_NATURAL_FREQUENCY, Desired, FilterMode, Limits, MotionError, StreamFilter};

const DT: f64 = 0.001;
/// Slack on the limits for rounding in `(v_next - v) / dt`.
const SLACK: f64 = 1.0 + 1e-6;

#[derive(Default, Debug)]
struct Peaks {
    speed: f64,
    rotation_speed: f64,
    acceleration: f64,
    rotation_acceleration: f64,
}

impl Peaks {
    fn update(&mut self, d: &Desired) {
        self.speed = self.speed.max(d.twist.linear.norm());
        self.rotation_speed = self.rotation_speed.max(d.twist.angular.norm());
        self.acceleration = self.acceleration.max(d.acceleration.linear.norm());
        self.rotation_acceleration = self
            .rotation_acceleration
            .max(d.acceleration.angular.norm());
    }

    fn assert_within(&self, l: &Limits) {
        assert!(self.speed <= l.translation_speed * SLACK, "{self:?}");
        assert!(self.rotation_speed <= l.rotation_speed * SLACK, "{self:?}");
        assert!(
            self.acceleration <= l.translation_acceleration * SLACK,
            "{self:?}"
        );
        assert!(
            self.rotation_acceleration <= l.rotation_acceleration * SLACK,
            "{self:?}"
        );
    }
}

fn filter_at(x: &DualQuaternion) -> StreamFilter {
    StreamFilter::at_rest(x, &Limits::default(), DEFAULT_NATURAL_FREQUENCY).expect("valid")
}

/// The streamed pose at time `t`: a circle of radius 0.15 m at 0.6 rad/s (0.09 m/s, close
/// to the speed limit) with a turn about z, sent as the negative pose every other sample.
fn circle(start: &DualQuaternion, t: f64, sample: usize) -> DualQuaternion {
    let (s, c) = (0.6 * t).sin_cos();
    let x = *start * pose([0.0, 0.0, 1.0], 0.3 * s, [0.15 * (c - 1.0), 0.15 * s, 0.0]);
    if sample % 2 == 1 { -x } else { x }
}

#[test]
fn a_30_hz_stream_becomes_a_smooth_reference_within_the_limits_and_converges() {
    let (x0, _) = start_and_target();
    let mut filter = filter_at(&x0);
    let mut peaks = Peaks::default();
    let mut previous = *filter.desired();
    let mut largest_step = 0.0f64;
    let mut sample = 0;
    let mut last_target = x0;
    for k in 1..=20_000 {
        let t = k as f64 * DT;
        // A new sample every 1/30 s for 10 s, then the stream holds its last pose.
        if t <= 10.0 && (t * 30.0).floor() as usize >= sample {
            last_target = circle(&x0, sample as f64 / 30.0, sample);
            filter.set_target(&last_target).expect("unit");
            sample += 1;
        }
        let d = filter.step(DT).expect("valid dt");
        peaks.update(&d);
        largest_step = largest_step.max(d.x.max_abs_diff(&previous.x));
        previous = d;
    }
    peaks.assert_within(&Limits::default());
    // Continuous in sign despite the alternating samples: steps of at most v dt.
    assert!(largest_step < 1e-3, "{largest_step}");
    // 10 s after the last sample the reference sits on it.
    let end = filter.desired();
    let error = end
        .x
        .max_abs_diff(&last_target)
        .min(end.x.max_abs_diff(&-last_target));
    assert!(error < 1e-9, "{error:e}");
    assert!(end.twist.linear.norm() < 1e-9);
}

#[test]
fn a_large_step_is_taken_at_the_limits_and_settles_with_little_overshoot() {
    let (x0, x1) = start_and_target();
    let mut filter = filter_at(&x0);
    filter.set_target(&x1).expect("unit");
    let mut peaks = Peaks::default();
    let (p0, p1) = (x0.translation(), x1.translation());
    let direction = (p1 - p0).normalize();
    let mut furthest = 0.0f64;
    for _ in 0..30_000 {
        let d = filter.step(DT).expect("valid");
        peaks.update(&d);
        furthest = furthest.max((d.x.translation() - p0).dot(&direction));
    }
    let limits = Limits::default();
    peaks.assert_within(&limits);
    assert!(peaks.speed > 0.99 * limits.translation_speed, "{peaks:?}");
    let overshoot = furthest - (p1 - p0).norm();
    assert!(overshoot < 2e-3, "overshoot {overshoot} m");
    assert!(filter.desired().x.max_abs_diff(&x1) < 1e-9);
}

#[test]
fn stop_decelerates_to_rest_within_the_limits_and_holds() {
    let (x0, x1) = start_and_target();
    let limits = Limits::default();
    let mut filter = filter_at(&x0);
    filter.set_target(&x1).expect("unit");
    for _ in 0..1500 {
        filter.step(DT).expect("valid");
    }
    let moving = *filter.desired();
    let v = moving.twist.linear.norm();
    assert!(v > 0.09, "{v}");
    filter.stop();
    assert_eq!(filter.mode(), FilterMode::Stopping);
    let w = moving.twist.angular.norm();
    let mut peaks = Peaks::default();
    let (mut steps, mut translation_steps) = (0, 0);
    let mut translation_rest = moving.x.translation();
    while !filter.is_at_rest() {
        let d = filter.step(DT).expect("valid");
        peaks.update(&d);
        steps += 1;
        if d.twist.linear.norm() > 0.0 {
            translation_steps = steps + 1;
            translation_rest = d.x.translation();
        }
        assert!(steps < 10_000, "never came to rest");
    }
    peaks.assert_within(&limits);
    // Each channel at its acceleration limit: v / a seconds and v² / 2a metres, to a step.
    let expected = v / limits.translation_acceleration;
    assert!(
        (translation_steps as f64 * DT - expected).abs() <= 2.0 * DT,
        "{translation_steps} steps"
    );
    let expected = expected.max(w / limits.rotation_acceleration);
    assert!(
        (steps as f64 * DT - expected).abs() <= 2.0 * DT,
        "{steps} steps"
    );
    let braking = (translation_rest - moving.x.translation()).norm();
    let expected = v * v / (2.0 * limits.translation_acceleration);
    assert!(
        (braking - expected).abs() < v * 2.0 * DT,
        "{braking} vs {expected}"
    );
    // And then it holds, short of the target.
    let rest = filter.desired().x;
    for _ in 0..100 {
        assert_eq!(filter.step(DT).expect("valid").x, rest);
    }
    // A new target resumes following.
    filter.set_target(&x1).expect("unit");
    assert_eq!(filter.mode(), FilterMode::Following);
    filter.step(DT).expect("valid");
    assert!(!filter.is_at_rest());
}

#[test]
fn the_output_derivatives_are_those_of_the_twist() {
    let (x0, x1) = start_and_target();
    let mut filter = filter_at(&x0);
    filter.set_target(&x1).expect("unit");
    let mut previous = *filter.desired();
    for _ in 0..500 {
        let d = filter.step(DT).expect("valid");
        // ω = vec3(2 ṙ r*) and ẋ = d/dt x to first order in dt.
        let omega = (d.x_dot.p * d.x.p.conj()).scale(2.0).vec3();
        assert!((omega - d.twist.angular).amax() < 1e-12);
        let slope = difference(&previous.x, &d.x, DT);
        assert!(
            slope.max_abs_diff(&d.x_dot) < 1e-3,
            "{}",
            slope.max_abs_diff(&d.x_dot)
        );
        // The pose stays unit.
        assert!(d.x.is_unit(1e-12));
        previous = d;
    }
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let (x0, _) = start_and_target();
    let mut filter = filter_at(&x0);
    let before = filter;
    assert_eq!(
        filter.set_target(&x0.scale(2.0)),
        Err(MotionError::NotUnitPose { index: 0 })
    );
    let nan = DualQuaternion::new(Quaternion::new(f64::NAN, 0.0, 0.0, 0.0), Quaternion::ZERO);
    assert_eq!(
        filter.set_target(&nan),
        Err(MotionError::NonFinitePose { index: 0 })
    );
    for dt in [0.0, -DT, f64::NAN] {
        assert!(matches!(
            filter.step(dt),
            Err(MotionError::InvalidParameter { .. })
        ));
    }
    assert_eq!(filter, before);
    assert!(StreamFilter::at_rest(&x0, &Limits::default(), 0.0).is_err());
    let bad = Limits {
        translation_speed: -1.0,
        ..Limits::default()
    };
    assert!(StreamFilter::at_rest(&x0, &bad, 5.0).is_err());
}
