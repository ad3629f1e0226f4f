//! The demo stops the daemon before the emulator: the daemon's hold and its exit from command
//! mode happen with the KRC and the box still there, so the end of a demo says nothing of a
//! silent robot or a waiting sensor, and the log's stop is in order.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

fn demo(extra: &[&str]) -> String {
    let logs = tempfile::tempdir().unwrap();
    let out = Command::new(BIN)
        .args(["demo", "--seconds", "3", "--stream", "127.0.0.1:0"])
        .args(extra)
        .arg("--log-dir")
        .arg(logs.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(stdout.contains("faults:            none"), "{stdout}");
    // The log ends with the stop: the controller's last state change is logged.
    let files = telemetry::naming::list_log_files(logs.path()).unwrap();
    let (items, report) = telemetry::read_all(&files[0]).unwrap();
    assert!(report.complete, "{report:?}");
    let stopped = items.iter().any(|i| {
        matches!(i, telemetry::LogItem::Event(e)
            if e.kind == telemetry::EventKind::ControllerStateChanged { from: 4, to: 5 })
    });
    assert!(stopped, "no stopping -> stopped in the log");
    stderr
}

#[test]
fn a_demo_ends_without_robot_silent_or_sensor_waiting() {
    for mode in [&["--lockstep"][..], &[][..]] {
        let stderr = demo(mode);
        for warning in ["robot silent", "sensor waiting"] {
            assert!(!stderr.contains(warning), "{mode:?}: {warning}: {stderr}");
        }
        assert!(stderr.contains("stopping -> stopped"), "{mode:?}: {stderr}");
    }
}

#[test]
fn the_move_and_push_demo_moves_the_desired_pose_and_replays_bit_exact() {
    let logs = tempfile::tempdir().unwrap();
    let out = Command::new(BIN)
        .args([
            "demo",
            "--lockstep",
            "--scenario",
            "move-and-push",
            "--seconds",
            "14",
        ])
        .args([
            "--move-by",
            "0,0.08,0",
            "--move-at",
            "2",
            "--move-duration",
            "8",
        ])
        .args(["--no-live", "--stream", "127.0.0.1:0", "--log-dir"])
        .arg(logs.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("move 1: 80.0 mm in 8.00 s"), "{stderr}");
    assert!(
        stdout.contains(
            "motion:            1 plans started, 1 reached their target, 0 ended by a fault"
        ),
        "{stdout}"
    );
    assert!(stdout.contains("faults:            none"), "{stdout}");
    let files = telemetry::naming::list_log_files(logs.path()).unwrap();
    // Lockstep: the log's time is simulated time, one sample time per cycle, so the log
    // plays at 1x, whatever the wall clock did.
    let (items, _) = telemetry::read_all(&files[0]).unwrap();
    let cycles: Vec<(u64, u64)> = items
        .iter()
        .filter_map(|i| match i {
            telemetry::LogItem::Cycle(r) => Some((r.cycle, r.stamp_ns)),
            _ => None,
        })
        .collect();
    let (first, last) = (cycles[0], cycles[cycles.len() - 1]);
    assert_eq!(
        last.1 - first.1,
        (last.0 - first.0) * 5_000_000,
        "{first:?} {last:?}"
    );
    let span_s = (last.1 - first.1) as f64 * 1e-9;
    // 14 s, then the stop (the hold and leaving command mode, about 2 s).
    assert!((14.0..17.0).contains(&span_s), "the log spans {span_s} s");
    let verify = Command::new(env!("CARGO_BIN_EXE_dq-lab"))
        .args(["replay", "--verify", "--quiet"])
        .arg(&files[0])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&verify.stdout);
    assert!(
        verify.status.success() && text.contains("bit-exact"),
        "{text}"
    );
}
