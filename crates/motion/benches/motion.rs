//! Per-cycle costs of motion generation: evaluating a move, evaluating a multi-waypoint
//! trajectory, and one step of the streamed-reference filter.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use dq::{DualQuaternion, Quaternion, Vector3};
use motion::{
    DEFAULT_NATURAL_FREQUENCY, Generator, GeneratorSettings, Limits, Segment, Source, StreamFilter,
    Trajectory, Waypoint,
};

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

    // The generator as the RT thread steps it (in place): a 16-waypoint plan, and a stream.
    // The copy each iteration starts from is made outside the timing (it is several kB).
    let settings = GeneratorSettings {
        limits,
        natural_frequency: DEFAULT_NATURAL_FREQUENCY,
        stream_timeout_s: 0.2,
    };
    let mut planned = Generator::at_rest(&x0, &settings).expect("valid");
    planned
        .start_plan(&waypoints[1..], Source::Trajectory, 1, false)
        .expect("valid");
    for _ in 0..5_000 {
        black_box(planned.step(0.001).ok());
    }
    c.bench_function("generator_step_trajectory16", |b| {
        b.iter_batched_ref(
            || planned,
            |g| black_box(g.step(black_box(0.001)).ok()),
            BatchSize::SmallInput,
        )
    });
    let mut streaming = Generator::at_rest(&x0, &settings).expect("valid");
    streaming.stream_sample(&x1, None).expect("taken");
    for _ in 0..200 {
        black_box(streaming.step(0.001).ok());
    }
    eprintln!(
        "size of a Generator: {} bytes",
        std::mem::size_of::<Generator>()
    );
    c.bench_function("generator_step_stream", |b| {
        b.iter_batched_ref(
            || streaming,
            |g| black_box(g.step(black_box(0.001)).ok()),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
