//! Encoding a cycle's messages into warmed buffers allocates nothing.

mod common;

use telemetry::messages::{self, StampedTransform};
use telemetry::robot::{self, Transform};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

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
    let before = alloc_count::allocations_on_this_thread();
    let mut bytes = 0;
    for rec in &records {
        bytes += encode_cycle(&mut buf, rec);
    }
    let after = alloc_count::allocations_on_this_thread();
    assert!(bytes > 199 * 1000);
    assert_eq!(after - before, 0, "allocations while encoding");
}

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire (allocator not installed).
    let n = alloc_count::allocations_during(|| {
        std::hint::black_box(vec![0u8; 16]);
    });
    assert!(n > 0, "the counting allocator is not installed");
}
