//! The per-cycle paths allocate nothing: record decode, client datagram handling and a full
//! conditioner step (tare, gravity, mount, filter, deadband).
#![allow(unsafe_code)] // the counting allocator below; this file only

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use dq::types::Vector3;
use nalgebra::Rotation3;
use netft::{
    Calibration, ConditionerConfig, Deadband, DeadbandMode, RdtClient, RdtRecord, SensorMount,
    Status, TareTool, ToolLoad, WrenchConditioner,
};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator and only counts calls.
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

    let before = ALLOCATIONS.load(Ordering::Relaxed);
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
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    assert_eq!(ok, 1000);
    assert_eq!(after - before, 0, "allocations in the per-cycle paths");
}
