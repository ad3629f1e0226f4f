//! No heap allocation on the RT thread over more than 10 000 cycles against the emulator
//! (lockstep, loopback): a counting global allocator counts only where
//! `dq_admittance::rt::in_rt_loop()` holds.
#![allow(unsafe_code)]

mod daemon_common;

use std::alloc::{GlobalAlloc, Layout, System};

use std::net::UdpSocket;

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use dq_admittance::config::Config;
use dq_admittance::rt::KrlChoice;
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};

struct Counting;

static RT_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// SAFETY: forwards to the system allocator; the count is a relaxed atomic add.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if dq_admittance::rt::in_rt_loop() {
            RT_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if dq_admittance::rt::in_rt_loop() {
            RT_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if dq_admittance::rt::in_rt_loop() {
            RT_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as ours.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Runs the daemon in-process against the emulator (lockstep at 5 ms, or real time at 1 ms)
/// until `cycles` cycles; returns the final counters and the RT thread's heap operations.
fn run_counted(realtime_1ms: bool, cycles: u64) -> (dq_admittance::rt::MonitorSnapshot, u64) {
    let dir = tempfile::tempdir().unwrap();
    let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
    let daemon_addr = probe.local_addr().unwrap();
    drop(probe);
    let mut args: Vec<String> = [
        "--scenario",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../config/scenarios/push-release.toml"
        ),
        "--fri-bind",
        "127.0.0.1:0",
        "--netft-bind",
        "127.0.0.1:0",
        "--http-bind",
        "127.0.0.1:0",
        "--quiet",
        "--duration",
        "55",
    ]
    .map(String::from)
    .to_vec();
    args.extend(["--remote".into(), daemon_addr.to_string()]);
    if realtime_1ms {
        args.extend(["--sample-time".into(), "0.001".into()]);
    } else {
        args.push("--lockstep".into());
    }
    let (mut emulator, bound) = daemon_common::Emulator::start(&args);
    let addr = |key: &str| -> std::net::SocketAddr {
        match key {
            "fri" => bound.fri,
            "netft" => bound.netft,
            _ => bound.http,
        }
    };
    let mut text = daemon_common::config_text(dir.path());
    if realtime_1ms {
        text = text.replace("sample_time_s = 0.005", "sample_time_s = 0.001");
    }
    let config = Config::from_toml_str(&text, "test").unwrap();
    let overrides = Overrides {
        fri_bind: Some(daemon_addr),
        netft: Some(addr("netft")),
        netft_http: Some(addr("http")),
        ..Overrides::default()
    };
    let config = overrides.apply(config);
    let before = RT_ALLOCATIONS.load(Ordering::Relaxed);
    let daemon = launch(LaunchOptions {
        config_path: None,
        config,
        config_text: text,
        overrides,
        robot_port: Some(addr("fri").port()),
        krl: KrlChoice::Auto,
    })
    .unwrap();
    let t0 = Instant::now();
    while daemon.snapshot().cycles < cycles {
        assert!(
            t0.elapsed() < Duration::from_secs(900),
            "too slow: {:?}",
            daemon.snapshot()
        );
        assert!(
            emulator.running(),
            "emulator ended early: {:?}",
            daemon.snapshot()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let snapshot = daemon.snapshot();
    let allocations = RT_ALLOCATIONS.load(Ordering::Relaxed) - before;
    daemon.shutdown();
    let _ = emulator.stop();
    let _ = daemon.wait();
    (snapshot, allocations)
}

#[test]
fn rt_loop_does_not_allocate_over_10000_cycles() {
    let (snapshot, allocations) = run_counted(false, 10_500);
    assert!(snapshot.command_cycles > 10_000, "{snapshot:?}");
    assert_eq!(snapshot.fault_bits, 0, "{snapshot:?}");
    assert_eq!(allocations, 0, "heap operations on the RT thread");
}

/// In real time the loop also rehearses each cycle before its measurement is due (in
/// lockstep the next measurement is always already there): that path allocates nothing
/// either.
#[test]
fn rt_loop_does_not_allocate_in_real_time_with_rehearsals() {
    let (snapshot, allocations) = run_counted(true, 3_000);
    assert!(snapshot.rehearsals > 1_000, "{snapshot:?}");
    assert_eq!(allocations, 0, "heap operations on the RT thread");
}
