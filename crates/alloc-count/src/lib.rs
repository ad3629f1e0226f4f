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
//!
//! A thread the test does not run itself (e.g. a daemon's RT thread) is measured with
//! [`count_where`]: a predicate, registered once, that says whether the calling thread is in
//! the section to watch; every heap operation made where it holds, frees included, is added
//! to one process-wide count ([`counted_where`]).
//!
//! ```ignore
//! alloc_count::count_where(dq_admittance::rt::in_rt_loop);
//! let before = alloc_count::counted_where();
//! // ... run the loop ...
//! assert_eq!(alloc_count::counted_where() - before, 0);
//! ```
#![allow(unsafe_code)] // `GlobalAlloc` is an unsafe trait; this crate is only that impl.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

thread_local! {
    // Const-initialised and without a destructor, so touching it never allocates.
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

/// A global allocator that forwards to [`System`] and counts allocations per thread.
#[derive(Debug, Clone, Copy, Default)]
pub struct CountingAllocator;

/// The predicate of [`count_where`] (set once; reading it never allocates nor locks).
static WATCHED: OnceLock<fn() -> bool> = OnceLock::new();
/// Heap operations made where [`WATCHED`] held.
static COUNTED_WHERE: AtomicU64 = AtomicU64::new(0);

fn count() {
    // `try_with`: the thread-local may already be gone while a thread is being torn down.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
    count_if_watched();
}

fn count_if_watched() {
    if WATCHED.get().is_some_and(|watched| watched()) {
        COUNTED_WHERE.fetch_add(1, Ordering::Relaxed);
    }
}

// SAFETY: every call is forwarded unchanged to the system allocator; counting touches only a
// const-initialised thread-local `Cell` (no allocation, no destructor), a `OnceLock` read and
// a relaxed atomic add.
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
        count_if_watched();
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

/// From now on, counts every heap operation (allocation, reallocation or free) made on any
/// thread while `predicate` holds on it, e.g. "this is the RT thread inside its loop". The
/// predicate runs inside the allocator: it must neither allocate nor block (a `const`
/// thread-local flag read with `try_with` is the intended kind). Returns false, and changes
/// nothing, if a predicate was already registered (one per process).
pub fn count_where(predicate: fn() -> bool) -> bool {
    WATCHED.set(predicate).is_ok()
}

/// Heap operations counted so far where the [`count_where`] predicate held (0 before one is
/// registered).
pub fn counted_where() -> u64 {
    COUNTED_WHERE.load(Ordering::Relaxed)
}
