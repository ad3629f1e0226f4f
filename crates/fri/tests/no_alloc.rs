//! The per-cycle path (parse, on_measurement, answer) allocates nothing.

use fri::{
    FriQuality, FriState, KrlConvention, Measurement, RemoteSession, SessionConfig, StanfordConfig,
};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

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

    let before = alloc_count::allocations_on_this_thread();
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
    let after = alloc_count::allocations_on_this_thread();
    assert_eq!(after - before, 0, "allocations in the cycle path");
}

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire (allocator not installed).
    let n = alloc_count::allocations_during(|| {
        std::hint::black_box(vec![0u8; 16]);
    });
    assert!(n > 0, "the counting allocator is not installed");
}
