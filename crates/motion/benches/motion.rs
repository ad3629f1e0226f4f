//! Per-cycle costs of motion generation: evaluating a move, evaluating a multi-waypoint
//! trajectory, and one step of the streamed-reference filter.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dq::{DualQuaternion, Quaternion, Vector3};
use motion::{DEFAULT_NATURAL_FREQUENCY, Limits, Segment, StreamFilter, Trajectory, Waypoint};

fn pose(axis: [f64; 3], angle: f64, translation: [f64; 3]) -> DualQuaternion {
    DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&Vector3::from(axis).normalize(), angle),
        &Vector3::from(translation),
    )
}

fn bench(c: &mut Criterion) {
    let limits = Limits::default();
    let x0 = pose([0.3, -0.5, 0.8], 0.7, [0.5, -0.1, 0.6]);
    let x1 = x0 * pose([0.0, 1.0, 0.2], 0.4, [0.05, 0.03, -0.02]);
    let segment = Segment::from_limits(&x0, &x1, &limits).expect("valid");
    let mid = 0.37 * segment.duration();
    c.bench_function("segment_evaluate", |b| {
        b.iter(|| black_box(segment.evaluate(black_box(mid))))
    });

    let waypoints: [Waypoint; 16] = core::array::from_fn(|k| Waypoint {
        time: 3.0 * k as f64,
        pose: x0 * pose([0.0, 0.0, 1.0], 0.1 * k as f64, [0.01 * k as f64, 0.0, 0.0]),
    });
    let trajectory = Trajectory::<16>::timed(&waypoints, &limits).expect("valid");
    let t = 0.41 * trajectory.end_time();
    c.bench_function("trajectory16_evaluate", |b| {
        b.iter(|| black_box(trajectory.evaluate(black_box(t))))
    });

    let mut filter = StreamFilter::at_rest(&x0, &limits, DEFAULT_NATURAL_FREQUENCY).expect("valid");
    filter.set_target(&x1).expect("unit");
    for _ in 0..200 {
        black_box(filter.step(0.001).ok());
    }
    let moving = filter;
    c.bench_function("filter_step", |b| {
        b.iter(|| {
            let mut f = moving;
            black_box(f.step(black_box(0.001)).ok())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
