//! Per-cycle kinematics of the LWR4+ (flange effector): FK, pose Jacobian, J̇, and all three
//! together. Inputs are those of the DQ Robotics comparison in docs/performance.md: 1024
//! seeded configurations with q_j ∈ [-2.5, 2.5] rad and q̇_j ∈ [-1, 1] rad/s, cycled in order.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dq::Vector7;
use kinematics::Lwr4;

const SAMPLES: usize = 1024;

/// A small deterministic generator (xorshift64*), so the bench needs no extra dependency.
fn uniform_samples(seed: u64, half_width: f64) -> Vec<Vector7> {
    let mut state = seed;
    let mut next = move || {
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        let bits = state.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
        (bits as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * half_width
    };
    (0..SAMPLES)
        .map(|_| Vector7::from_fn(|_, _| next()))
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = Lwr4::with_flange();
    let qs = uniform_samples(0x5eed_0001, 2.5);
    let qds = uniform_samples(0x5eed_0002, 1.0);
    let mut group = c.benchmark_group("lwr4");

    let mut i = 0;
    group.bench_function("fk", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(robot.fk(black_box(&qs[i])))
        })
    });
    group.bench_function("pose_jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(robot.pose_jacobian(black_box(&qs[i])))
        })
    });
    group.bench_function("pose_jacobian_derivative", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(robot.pose_jacobian_derivative(black_box(&qs[i]), black_box(&qds[i])))
        })
    });
    group.bench_function("geometric_jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(robot.geometric_jacobian(black_box(&qs[i])))
        })
    });
    group.bench_function("fk_jacobians (FK + J + J_dot)", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(robot.fk_jacobians(black_box(&qs[i]), black_box(&qds[i])))
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
