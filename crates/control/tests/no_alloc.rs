//! One controller cycle (outer + FK/J/J̇ + inner) allocates nothing.
#![allow(unsafe_code)]

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::*;
use control::{ControlInput, Controller, Gains, Wrench};
use dq::{Vector3, Vector7};
use kinematics::Lwr4;

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged, only counting calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ten_thousand_cycles_allocate_nothing() {
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let x_d = robot.fk(&Vector7::from(Q0)) * pose([0.2, 0.4, 1.0], 0.6, [0.04, -0.03, 0.02]);
    let mut c = Controller::new(robot, Q0, Some(x_d)).expect("valid");
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut acc = 0.0;
    for k in 0..10_000 {
        let t = k as f64 * DT;
        let w = Wrench::new(
            Vector3::new((0.5 * t).sin() * 4.0, 1.0, -2.0),
            Vector3::new(0.0, 0.1, 0.0),
        );
        let out = c.step(
            &ControlInput {
                q_measured: c.q_cmd(),
                wrench_base: w,
                dt: DT,
            },
            &gains,
        );
        acc += out.energy.total;
    }
    let after = ALLOCATIONS.load(Ordering::SeqCst);
    assert!(acc.is_finite());
    assert_eq!(
        after - before,
        0,
        "{} allocations in 10 000 cycles",
        after - before
    );
}
