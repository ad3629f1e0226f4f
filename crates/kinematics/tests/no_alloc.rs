//! FK, the Jacobians and J̇ must not touch the heap: they run every control cycle.

use std::hint::black_box;

use dq::Vector7;
use kinematics::Lwr4;

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn kinematics_do_not_allocate() {
    let robot = Lwr4::with_flange();
    let q = Vector7::from([0.1, -0.4, 0.9, 1.2, -0.3, 0.8, -1.5]);
    let qd = Vector7::from([0.5, -0.2, 0.3, 0.1, -0.7, 0.4, 0.9]);

    // The counter itself must see a deliberate allocation, or the test proves nothing.
    let before = alloc_count::allocations_on_this_thread();
    black_box(vec![1u8; 16]);
    assert!(
        alloc_count::allocations_on_this_thread() > before,
        "the counting allocator is not installed"
    );

    let before = alloc_count::allocations_on_this_thread();
    let mut sink = 0.0;
    for k in 0..1000 {
        let q = q.add_scalar(1e-3 * f64::from(k));
        sink += robot.fk(black_box(&q)).p.w;
        sink += robot.pose_jacobian(black_box(&q))[(0, 0)];
        sink += robot.pose_jacobian_derivative(black_box(&q), black_box(&qd))[(7, 6)];
        sink += robot.geometric_jacobian(black_box(&q))[(5, 3)];
        let (x, j, jd) = robot.fk_jacobians(black_box(&q), black_box(&qd));
        sink += x.d.z + j[(4, 2)] + jd[(3, 1)];
        sink += robot
            .chain()
            .try_fk_jacobians(&q, &qd)
            .map_or(0.0, |(x, _, _)| x.p.x);
    }
    black_box(sink);
    assert_eq!(
        alloc_count::allocations_on_this_thread() - before,
        0,
        "the kinematics allocated"
    );
}
