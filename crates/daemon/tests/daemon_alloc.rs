//! No heap operation on the RT thread: over more than 10 000 cycles against the emulator
//! (lockstep and real time, loopback), counted by `alloc-count` wherever
//! `dq_admittance::rt::in_rt_loop()` holds; and the rehearsal (the dry run of a cycle that
//! warms the caches) driven directly, since the real loop rehearses only when it has time.

mod daemon_common;

use std::net::{IpAddr, Ipv4Addr};
use std::time::{Duration, Instant};

use dq_admittance::config::Config;
use dq_admittance::rt::core::{CycleCore, CycleInput};
use dq_admittance::rt::{KrlChoice, RobotFilter, RtSettings};
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};
use fri::{FriQuality, FriState, Measurement};

#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

/// Heap operations on the RT thread (inside its loop) so far.
fn rt_heap_operations() -> u64 {
    // Registered once per process; later calls find it in place.
    let _ = alloc_count::count_where(dq_admittance::rt::in_rt_loop);
    alloc_count::counted_where()
}

/// Runs the daemon in-process against the emulator (lockstep at 5 ms, or real time at 1 ms)
/// until `cycles` cycles; returns the final counters and the RT thread's heap operations.
/// `answer` is `realtime.answer`'s value.
fn run_counted(
    realtime_1ms: bool,
    answer: &str,
    cycles: u64,
) -> (dq_admittance::rt::MonitorSnapshot, u64) {
    let dir = tempfile::tempdir().unwrap();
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
        "--netft-tcp-bind",
        "127.0.0.1:0",
        "--quiet",
        "--duration",
        "55",
    ]
    .map(String::from)
    .to_vec();
    if realtime_1ms {
        args.extend(["--sample-time".into(), "0.001".into()]);
    } else {
        args.push("--lockstep".into());
    }
    let (mut emulator, bound) = daemon_common::start_emulator(&args);
    let mut text = daemon_common::config_text(dir.path());
    if realtime_1ms {
        text = text.replace("sample_time_s = 0.005", "sample_time_s = 0.001");
    } else {
        text = daemon_common::lockstep_pacing(&text);
    }
    text = text.replace(
        "\nanswer = \"on_arrival\"\n",
        &format!("\nanswer = \"{answer}\"\n"),
    );
    let config = Config::from_toml_str(&text, "test").unwrap();
    let overrides = Overrides {
        fri_bind: Some("127.0.0.1:0".parse().unwrap()),
        netft: Some(bound.netft),
        netft_http: Some(bound.http),
        robot: Some((bound.fri.ip(), Some(bound.fri.port()))),
        ..Overrides::default()
    };
    let config = overrides.apply(config);
    let before = rt_heap_operations();
    let daemon = launch(LaunchOptions {
        config_path: None,
        config,
        config_text: text,
        overrides,
    })
    .unwrap();
    emulator.connect(daemon.fri_addr.expect("the daemon's FRI address"));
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
    let operations = rt_heap_operations() - before;
    daemon.shutdown();
    let _ = emulator.stop();
    let _ = daemon.wait();
    (snapshot, operations)
}

#[test]
fn rt_loop_does_not_allocate_over_10000_cycles() {
    let (snapshot, operations) = run_counted(false, "on_arrival", 10_500);
    assert!(snapshot.command_cycles > 10_000, "{snapshot:?}");
    assert_eq!(snapshot.fault_bits, 0, "{snapshot:?}");
    assert_eq!(operations, 0, "heap operations on the RT thread");
}

#[test]
fn rt_loop_answering_ahead_does_not_allocate_over_10000_cycles() {
    let (snapshot, operations) = run_counted(false, "ahead", 10_500);
    assert!(snapshot.command_cycles > 10_000, "{snapshot:?}");
    assert!(snapshot.answered_ahead > 10_000, "{snapshot:?}");
    assert_eq!(snapshot.fault_bits, 0, "{snapshot:?}");
    assert_eq!(operations, 0, "heap operations on the RT thread");
}

/// In real time the loop also waits for each measurement (and rehearses when it has time
/// before one is due: how often depends on the machine, so the rehearsal has its own test).
#[test]
fn rt_loop_does_not_allocate_in_real_time() {
    let (snapshot, operations) = run_counted(true, "on_arrival", 3_000);
    assert!(snapshot.command_cycles > 0, "{snapshot:?}");
    assert_eq!(operations, 0, "heap operations on the RT thread");
}

/// A measurement in `state` (quality PERFECT, drives on, 5 ms), numbered `seq`.
fn measurement(seq: u16, state: FriState) -> Measurement {
    let q = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];
    let mut msr = Measurement::default();
    msr.head.send_seq_count = seq;
    msr.intf.state = state;
    msr.intf.quality = FriQuality::Perfect;
    msr.intf.desired_msr_sample_time = 0.005;
    msr.intf.desired_cmd_sample_time = 0.005;
    msr.robot.power = 0x7f;
    msr.data.msr_jnt_pos = q;
    msr.data.cmd_jnt_pos = q;
    msr
}

/// Both branches of the rehearsal (before command mode, and with the controller running)
/// allocate nothing; driven on this thread, so the count is exact.
#[test]
fn rehearsing_a_cycle_allocates_nothing() {
    let config = Config::shipped().unwrap();
    let mut core = CycleCore::new(RtSettings {
        config,
        robot: RobotFilter {
            ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: None,
        },
        krl: KrlChoice::Auto,
        calibration: netft::Calibration::mini45_si_145_5(),
    })
    .unwrap();
    let mut tx = [0u8; 512];
    let mut scratch = [0u8; 512];
    let mut step = |core: &mut CycleCore, seq: u16, state: FriState| {
        let msr = measurement(seq, state);
        let sample = netft::RdtRecord {
            rdt_sequence: u32::from(seq),
            ft_sequence: u32::from(seq),
            ..netft::RdtRecord::default()
        };
        let outcome = core.step(
            &CycleInput {
                msr: &msr,
                sample: Some(sample),
                sensor_lost_total: 0,
                rx_ns: u64::from(seq) * 5_000_000,
            },
            &mut tx,
        );
        (msr, outcome)
    };
    let (monitor_msr, _) = step(&mut core, 1, FriState::Monitor);
    let before_command =
        alloc_count::allocations_during(|| core.rehearse(&monitor_msr, &mut scratch));
    assert_eq!(before_command, 0, "rehearsal in monitor mode");
    // Command mode: the controller runs once the tare at start has its samples.
    let mut commanding = None;
    for seq in 2..400 {
        let (msr, outcome) = step(&mut core, seq, FriState::Command);
        if outcome.commanded {
            commanding = Some(msr);
            break;
        }
    }
    let msr = commanding.expect("the core reached command mode within 400 cycles");
    let n = alloc_count::allocations_during(|| {
        for _ in 0..100 {
            core.rehearse(&msr, &mut scratch);
        }
    });
    assert_eq!(n, 0, "rehearsals in command mode");
}
