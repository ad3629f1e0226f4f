//! FK, the Jacobians and J̇ must not touch the heap: they run every control cycle.
#![allow(unsafe_code)] // the counting global allocator below needs `unsafe impl GlobalAlloc`

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::hint::black_box;

use dq::Vector7;
use kinematics::Lwr4;

thread_local! {
    /// Allocations made by this thread (other test threads do not disturb the count).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

struct CountingAllocator;

// SAFETY: forwards every call unchanged to the system allocator; it only bumps a counter.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

#[test]
fn kinematics_do_not_allocate() {
    let robot = Lwr4::with_flange();
    let q = Vector7::from([0.1, -0.4, 0.9, 1.2, -0.3, 0.8, -1.5]);
    let qd = Vector7::from([0.5, -0.2, 0.3, 0.1, -0.7, 0.4, 0.9]);

    // The counter itself must see a deliberate allocation, or the test proves nothing.
    let before = allocations();
    black_box(vec![1u8; 16]);
    assert!(
        allocations() > before,
        "the counting allocator is not installed"
    );

    let before = allocations();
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
    assert_eq!(allocations() - before, 0, "the kinematics allocated");
}
