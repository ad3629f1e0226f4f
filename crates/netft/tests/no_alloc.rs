//! The per-cycle paths allocate nothing: record decode, client datagram handling and a full
//! conditioner step (tare, gravity, mount, filter, deadband).

use dq::types::Vector3;
use nalgebra::Rotation3;
use netft::{
    Calibration, ConditionerConfig, Deadband, DeadbandMode, RdtClient, RdtRecord, SensorMount,
    Status, TareTool, ToolLoad, WrenchConditioner,
};

// Counts allocations per thread (crates/alloc-count).
#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn per_cycle_paths_do_not_allocate() {
    let mut config = ConditionerConfig::new(Calibration::mini45_si_145_5());
    config.tool = ToolLoad {
        mass: 0.5,
        centre_of_mass: Vector3::new(0.01, 0.0, 0.04),
    };
    config.mount = SensorMount {
        rotation: Rotation3::from_euler_angles(0.0, 0.0, 0.5),
        translation: Vector3::new(0.0, 0.0, 0.02),
    };
    config.low_pass_cutoff_hz = Some(30.0);
    config.deadband = Some(Deadband::uniform(0.1, 0.005, DeadbandMode::Shrink));
    let mut conditioner = WrenchConditioner::new(config).unwrap();
    let mut client = RdtClient::new();
    let _ = client.start(netft::RdtRequest::start_realtime(0));
    let pose = Rotation3::from_euler_angles(0.2, -0.3, 0.4);

    let before = alloc_count::allocations_on_this_thread();
    conditioner.request_tare(50, TareTool::Attached);
    let mut ok = 0u32;
    for n in 1..=1000u32 {
        let record = RdtRecord {
            rdt_sequence: n,
            ft_sequence: n,
            status: Status(0),
            counts: [1_000_000, -20_000, -4_900_000, 10_000, 2_000, -300],
        };
        let bytes = record.to_bytes();
        let _ = RdtRecord::parse(&bytes);
        let _ = client.handle_datagram(&bytes);
        if conditioner
            .step(client.take_newest().as_ref(), &pose, 0.001)
            .is_ok()
        {
            ok += 1;
        }
    }
    let after = alloc_count::allocations_on_this_thread();
    assert_eq!(ok, 1000);
    assert_eq!(after - before, 0, "allocations in the per-cycle paths");
}

#[test]
fn counter_sees_allocations() {
    // Guards against a counter that can never fire (allocator not installed).
    let n = alloc_count::allocations_during(|| {
        std::hint::black_box(vec![0u8; 16]);
    });
    assert!(n > 0, "the counting allocator is not installed");
}
