//! Test support: a counting global allocator, so tests can prove a per-cycle path allocates
//! nothing.
//!
//! Install it in a test binary and measure a closure:
//!
//! ```ignore
//! #[global_allocator]
//! static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;
//!
//! assert_eq!(alloc_count::allocations_during(|| hot_path()), 0);
//! ```
//!
//! Counts are per thread, so the test harness's other threads cannot disturb a measurement.
//! Allocations and reallocations are counted; frees are not (a free without an allocation in
//! the same window cannot happen on a path that keeps its buffers).
#![allow(unsafe_code)] // `GlobalAlloc` is an unsafe trait; this crate is only that impl.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // Const-initialised and without a destructor, so touching it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// A global allocator that forwards to [`System`] and counts allocations per thread.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

fn count() {
    // `try_with`: the thread-local may already be gone while a thread is being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only a
// const-initialised thread-local `Cell` (no allocation, no destructor).
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Allocations made on this thread so far (only meaningful with [`CountingAllocator`]
/// installed as the global allocator).
pub fn allocations_on_this_thread() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// Runs `f` and returns how many allocations it made on this thread.
pub fn allocations_during(f: impl FnOnce()) -> usize {
    let before = allocations_on_this_thread();
    f();
    allocations_on_this_thread() - before
}
