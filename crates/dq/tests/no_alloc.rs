//! Proves that the per-cycle functions allocate nothing, with a counting global allocator.

use std::hint::black_box;

use dq::{DualQuaternion, Quaternion, Vector3, Vector6, e_matrix_inv, q8, q8_dot};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire.
    let n = alloc_count::allocations_during(|| {
        black_box(vec![1.0_f64; 16]);
    });
    assert!(n >= 1);
}

#[test]
fn log_q8_and_friends_allocate_nothing() {
    let x = DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&Vector3::new(0.0, 0.6, 0.8), 2.5),
        &Vector3::new(0.3, -0.2, 0.9),
    );
    let tiny = DualQuaternion::from_rotation(Quaternion::from_axis_angle(&Vector3::z(), 1e-9));
    let ydot = Vector6::new(0.1, -0.2, 0.3, 0.4, -0.5, 0.6);
    let n = alloc_count::allocations_during(|| {
        for i in 0..1000 {
            let x = black_box(if i % 3 == 0 {
                tiny
            } else if i % 3 == 1 {
                x
            } else {
                -x
            });
            black_box(x.log());
            black_box(x.switched_log());
            black_box(q8(&x));
            black_box(q8_dot(&x, &ydot));
            black_box(e_matrix_inv(&x));
            black_box(x.log().exp());
        }
    });
    assert_eq!(n, 0, "{n} allocations in the per-cycle dq functions");
}
