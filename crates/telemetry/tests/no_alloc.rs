//! Encoding a cycle's messages into warmed buffers allocates nothing.

#![allow(unsafe_code)] // the counting allocator below, in this test file only

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use telemetry::messages::{self, StampedTransform};
use telemetry::robot::{self, Transform};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the test thread is counted: the harness's own threads may allocate meanwhile.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn encode_cycle(buf: &mut Vec<u8>, rec: &telemetry::CycleRecord) -> usize {
    let mut total = 0;
    messages::controller_state(buf, rec);
    total += buf.len();
    let q = rec.measured_joints();
    messages::joint_state(buf, rec.stamp_ns, &robot::JOINT_NAMES, &q, &[], &q);
    total += buf.len();
    messages::wrench_stamped(
        buf,
        rec.stamp_ns,
        robot::REFERENCE_FRAME,
        &rec.sensor.wrench,
    );
    total += buf.len();
    messages::pose_stamped(
        buf,
        rec.stamp_ns,
        robot::BASE_FRAME,
        &Transform::from_vec8(&rec.output.x),
    );
    total += buf.len();
    let joints = robot::joint_transforms(&q);
    let tfs: [StampedTransform<'_>; 7] = core::array::from_fn(|i| StampedTransform {
        parent: if i == 0 {
            robot::BASE_FRAME
        } else {
            robot::LINK_NAMES[i - 1]
        },
        child: robot::LINK_NAMES[i],
        transform: joints[i],
    });
    messages::tf_message(buf, rec.stamp_ns, &tfs);
    total += buf.len();
    let ev = telemetry::Event {
        stamp_ns: rec.stamp_ns,
        cycle: rec.cycle,
        kind: telemetry::EventKind::Fault { flags: 3 },
    };
    messages::event(buf, &ev);
    total + buf.len()
}

#[test]
fn steady_state_encoding_does_not_allocate() {
    let mut buf = Vec::with_capacity(4096);
    let warm = common::cycle(0, 1_000_000);
    encode_cycle(&mut buf, &warm);
    let records: Vec<_> = (1..200).map(|i| common::cycle(i, 1_000_000)).collect();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(true));
    let mut bytes = 0;
    for rec in &records {
        bytes += encode_cycle(&mut buf, rec);
    }
    COUNTING.with(|c| c.set(false));
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert!(bytes > 199 * 1000);
    assert_eq!(after - before, 0, "allocations while encoding");
}
