//! Per-cycle dual-quaternion operations (the controller runs them every 1 ms).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dq::{DualQuaternion, Quaternion, Vector3, Vector6, e_matrix_inv, q8, q8_dot};

fn pose() -> DualQuaternion {
    DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&Vector3::new(0.36, -0.48, 0.8), 1.3),
        &Vector3::new(0.4, -0.1, 0.7),
    )
}

fn benches(c: &mut Criterion) {
    let x = pose();
    let y = pose().conj();
    let ydot = Vector6::new(0.1, -0.2, 0.3, 0.04, -0.05, 0.06);
    c.bench_function("product", |b| b.iter(|| black_box(x) * black_box(y)));
    c.bench_function("log", |b| b.iter(|| black_box(x).log()));
    c.bench_function("switched_log", |b| b.iter(|| black_box(-x).switched_log()));
    let g = x.log();
    c.bench_function("exp", |b| b.iter(|| black_box(g).exp()));
    c.bench_function("q8", |b| b.iter(|| q8(black_box(&x))));
    c.bench_function("q8_dot", |b| {
        b.iter(|| q8_dot(black_box(&x), black_box(&ydot)))
    });
    c.bench_function("e_matrix_inv", |b| b.iter(|| e_matrix_inv(black_box(&x))));
}

criterion_group!(dq_benches, benches);
criterion_main!(dq_benches);
