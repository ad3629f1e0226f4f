//! Evaluating a segment or a trajectory and stepping the stream filter allocate nothing.

mod common;

use common::*;
use motion::{
    DEFAULT_NATURAL_FREQUENCY, Generator, GeneratorSettings, Limits, Segment, Source, StreamFilter,
    Trajectory, Waypoint,
};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn evaluation_and_filter_steps_allocate_nothing() {
    let (x0, x1) = start_and_target();
    let limits = Limits {
        translation_speed: 1.0,
        rotation_speed: 2.0,
        ..Limits::default()
    };
    let segment = Segment::with_duration(&x0, &x1, 4.0, &limits).expect("valid");
    let waypoints = [0.0, 4.0, 8.0].map(|time| Waypoint {
        time,
        pose: if time == 4.0 { x1 } else { x0 },
    });
    let trajectory = Trajectory::<4>::timed(&waypoints, &limits).expect("valid");
    let mut filter = StreamFilter::at_rest(&x0, &limits, DEFAULT_NATURAL_FREQUENCY).expect("valid");
    let mut generator = Generator::at_rest(
        &x0,
        &GeneratorSettings {
            limits,
            natural_frequency: DEFAULT_NATURAL_FREQUENCY,
            stream_timeout_s: 0.2,
        },
    )
    .expect("valid");
    let mut acc = 0.0;
    let n = alloc_count::allocations_during(|| {
        for k in 0..10_000 {
            let t = k as f64 * 0.001;
            acc += segment.evaluate(t).x.p.w;
            acc += trajectory.evaluate(t).x_ddot.d.x;
            if k % 33 == 0 {
                let target = if k % 66 == 0 { x1 } else { x0 };
                filter.set_target(&target).expect("unit");
            }
            if k == 9_000 {
                filter.stop();
            }
            acc += filter.step(0.001).map(|d| d.x.p.w).unwrap_or(0.0);
            match k {
                100 => {
                    let _ = generator.start_plan(&waypoints[1..2], Source::Move, 1, false);
                }
                3_000 => generator.stop(),
                k if k > 5_000 && k % 33 == 0 => {
                    let _ = generator.stream_sample(&x1, None);
                }
                _ => {}
            }
            acc += generator.step(0.001).map(|(d, _)| d.x.p.w).unwrap_or(0.0);
        }
    });
    assert!(acc.is_finite());
    assert_eq!(n, 0, "{n} allocations in 10 000 cycles");
}

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire (allocator not installed).
    let n = alloc_count::allocations_during(|| {
        std::hint::black_box(vec![0u8; 16]);
    });
    assert!(n > 0, "the counting allocator is not installed");
}
