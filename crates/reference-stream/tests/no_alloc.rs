//! Parsing and emitting allocate nothing, on success and on every error path.

mod common;

use reference_stream::{Sample, sequence_newer};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn parse_and_emit_do_not_allocate() {
    let bad = [
        common::golden_with(0, b"XQRS"),
        common::golden_with(4, &[7, 0]),
        common::golden_with(6, &[2, 0]),
        common::golden_with(12, &[1]),
        common::golden_with(16, &f64::NAN.to_le_bytes()),
        common::golden_with(6, &[0, 0]),
    ];
    let mut out = [0u8; 128];
    let mut sample = common::golden();
    let before = alloc_count::allocations_on_this_thread();
    for i in 0..10_000u32 {
        sample.sequence = i;
        sample.emit(&mut out).expect("fits");
        let back = Sample::parse(&out).expect("valid");
        assert!(sequence_newer(back.sequence.wrapping_add(1), back.sequence));
        let _ = back.rotation_norm_error();
        for b in &bad {
            assert!(Sample::parse(b).is_err());
        }
        assert!(Sample::parse(&out[..127]).is_err());
        assert!(sample.emit(&mut out[..10]).is_err());
    }
    let after = alloc_count::allocations_on_this_thread();
    assert_eq!(after - before, 0, "allocations in parse / emit");
}
