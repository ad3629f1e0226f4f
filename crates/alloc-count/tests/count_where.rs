//! The counter of `count_where`: heap operations on another thread, counted only while the
//! predicate holds there.

use std::cell::Cell;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

thread_local! {
    static WATCHED: Cell<bool> = const { Cell::new(false) };
}

fn watched() -> bool {
    WATCHED.try_with(Cell::get).unwrap_or(false)
}

#[test]
fn counts_allocations_and_frees_only_where_the_predicate_holds() {
    assert!(alloc_count::count_where(watched));
    assert!(
        !alloc_count::count_where(|| true),
        "one predicate per process"
    );
    let before = alloc_count::counted_where();
    std::thread::spawn(|| {
        // Not watched: not counted.
        black_box(vec![1u8; 64]);
        WATCHED.with(|w| w.set(true));
        // One allocation, one reallocation, one free.
        let mut v: Vec<u8> = Vec::with_capacity(8);
        v.extend_from_slice(&[0u8; 64]);
        drop(black_box(v));
        WATCHED.with(|w| w.set(false));
        black_box(vec![2u8; 64]);
    })
    .join()
    .unwrap();
    assert_eq!(alloc_count::counted_where() - before, 3);
}
