//! The session log's directory deleted under a running daemon (issue "the supervisor trusts
//! no input", 9), and every part of a rotated log in `status` (10a), with the real daemon and
//! the emulator on loopback.

use crate::daemon_common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use daemon_common::{EXE, LONG_PUSH, Rig, RigOptions, u, write_scenario};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(120);

fn log_files(s: &Value) -> Vec<PathBuf> {
    s["log_files"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(PathBuf::from)
                .collect()
        })
        .unwrap_or_default()
}

fn says(s: &Value, what: &str) -> bool {
    s["log_error"].as_str().is_some_and(|e| e.contains(what))
}

/// A log rotated every second: status lists every part (JSON and human). Then `rm -rf` of
/// the log directory: status shows the log error within 3 s (the check runs every second),
/// the daemon makes the directory again and logs into a new file, which reads back, and the
/// journal and the exit's summary say part of the log was lost.
#[test]
fn a_deleted_log_directory_is_reported_at_once_and_logging_resumes() {
    let scenarios = tempfile::tempdir().unwrap();
    let scenario = write_scenario(scenarios.path(), "long-push", LONG_PUSH);
    let edit = |t: String| t.replace("rotate_duration_s = 600", "rotate_duration_s = 1");
    let mut rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &edit,
        emulator_toml: "",
        journal: None,
    });
    let s = rig.wait_for("three parts", LONG, |s| log_files(s).len() >= 3);
    assert!(s["log_error"].is_null(), "{s}");
    let human = rig.human_status();
    for f in log_files(&s) {
        assert!(human.contains(&f.display().to_string()), "{f:?} in {human}");
    }

    let logs = rig.dir.path().join("logs");
    std::fs::remove_dir_all(&logs).unwrap();
    let t0 = Instant::now();
    let s = rig.wait_for("the log error", LONG, |s| says(s, "log lost"));
    let took = t0.elapsed();
    println!("log loss in status after {took:?}: {}", s["log_error"]);
    assert!(took < Duration::from_secs(3), "{took:?}");
    let human = rig.human_status();
    assert!(human.contains("log error:        log file "), "{human}");

    let s = rig.wait_for("logging resumed", LONG, |s| says(s, "logging resumed in "));
    let resumed: Vec<PathBuf> = log_files(&s).into_iter().filter(|p| p.exists()).collect();
    assert!(!resumed.is_empty(), "{s}");
    let cycles = u(&s["cycles"]);
    rig.wait_for("cycles logged after the resume", LONG, |s| {
        u(&s["cycles"]) > cycles + 500
    });
    rig.signal("TERM");
    let exit = rig.wait_exit(LONG);
    assert_eq!(exit.code(), Some(0), "{exit}");
    let stderr = rig.daemon_stderr();
    let lost_lines = stderr
        .lines()
        .filter(|l| l.contains("error:") && l.contains("log lost"))
        .count();
    assert_eq!(lost_lines, 1, "{stderr}");
    assert!(stderr.contains("log: resumed in "), "{stderr}");
    assert!(
        stderr
            .lines()
            .any(|l| l.contains("the session log is incomplete") && l.contains("log lost")),
        "{stderr}"
    );
    // What was logged after the resume reads back, and `replay` summarises it.
    let files = telemetry::naming::list_log_files(&logs).unwrap();
    assert!(!files.is_empty());
    let (items, report) = telemetry::read_all(&files[0]).unwrap();
    assert!(report.complete, "{report:?}");
    assert!(report.cycles > 0, "{report:?}");
    assert!(
        items
            .iter()
            .any(|i| matches!(i, telemetry::LogItem::Config(_))),
        "the resumed file starts with the config"
    );
    let out = std::process::Command::new(EXE)
        .args(["replay", "--quiet"])
        .arg(&files[0])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
}
