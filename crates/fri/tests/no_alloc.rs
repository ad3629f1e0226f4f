//! The per-cycle path (parse, on_measurement, answer) allocates nothing.
#![allow(unsafe_code)] // the counting global allocator below, this file only

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use fri::{
    FriQuality, FriState, KrlConvention, Measurement, RemoteSession, SessionConfig, StanfordConfig,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn cycle_path_does_not_allocate() {
    let mut session = RemoteSession::new(SessionConfig {
        convention: KrlConvention::Stanford(StanfordConfig::default()),
        ..SessionConfig::default()
    })
    .expect("valid");
    let mut template = Measurement::default();
    template.intf.desired_cmd_sample_time = 0.001;
    template.intf.quality = FriQuality::Perfect;
    template.robot.power = 0x7F;
    let mut rx = [0u8; 916];
    let mut tx = [0u8; 376];
    let q = [0.1; 7];
    session.request_command_mode().expect("stanford");

    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for i in 0..10_000u16 {
        template.head.send_seq_count = i.wrapping_add(1);
        template.intf.state = if i % 1000 < 500 {
            FriState::Monitor
        } else {
            FriState::Command
        };
        template.emit(&mut rx).expect("fits");
        let msr = Measurement::parse(&rx).expect("valid");
        let status = session.on_measurement(&msr);
        let command = if status.mode == fri::Mode::Command {
            Some(&q)
        } else {
            None
        };
        let _ = session.answer(command, &mut tx).expect("answer");
        let _ = Measurement::parse(&rx[..915]); // error path too
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(after - before, 0, "allocations in the cycle path");
}
