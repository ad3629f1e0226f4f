//! The hidden benchmark subcommands: `latency-floor` (the bare UDP echo) and `log-timing`
//! (the daemon's response times read back from an MCAP log).

use std::process::{Command, Output};
use std::time::{Duration, UNIX_EPOCH};

use serde_json::Value;
use telemetry::{CycleRecord, LogOptions, SessionLogWriter};

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dq-lab"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// `latency-floor` at 5 ms for `seconds`, unprivileged (no SCHED_FIFO, no mlockall), with
/// `extra` arguments, the report written to `json`; returns the output and the report.
fn echo_floor(seconds: &str, extra: &[&str], json: &std::path::Path) -> (Output, Option<Value>) {
    let mut args = vec![
        "latency-floor",
        "--sample-time",
        "0.005",
        "--seconds",
        seconds,
        "--priority",
        "0",
        "--sender-priority",
        "0",
        "--no-lock-memory",
        "--json",
        json.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = run(&args);
    let report = std::fs::read_to_string(json)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok());
    (out, report)
}

fn quantiles(v: &Value) -> (u64, u64, u64, f64, u64) {
    (
        v["p50"].as_u64().unwrap(),
        v["p99"].as_u64().unwrap(),
        v["p99_9"].as_u64().unwrap(),
        v["max"].as_f64().unwrap(),
        v["count"].as_u64().unwrap(),
    )
}

#[test]
fn the_echo_floor_answers_every_datagram_and_reports_both_figures() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("floor.json");
    // No SCHED_FIFO, pinning or mlockall: the test must pass unprivileged.
    let (out, report) = echo_floor("1", &[], &json);
    assert!(out.status.success(), "{out:?}");
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        stdout.starts_with("echo 1 s at 5 ms: response p50 "),
        "{stdout}"
    );
    let report = report.expect("the JSON report");
    let sent = report["sent"].as_u64().unwrap();
    let lost = report["lost"].as_u64().unwrap();
    assert_eq!(sent, 200);
    // How many miss their period depends on the machine's load: only the accounting is
    // asserted, and that something was answered.
    assert!(lost < sent, "{report:#}");
    let (p50, p99, p99_9, max, answered) = quantiles(&report["round_trip_us"]);
    assert_eq!(answered, sent - lost);
    assert!(0 < p50 && p50 <= p99 && p99 <= p99_9 && p99_9 as f64 <= max + 1.0);
    let (p50, _, _, _, responses) = quantiles(&report["response_us"]);
    assert!(responses >= answered && responses <= sent, "{report:#}");
    assert!(p50 > 0);
    let rt = &report["realtime"];
    assert_eq!(rt["sched_fifo"], false);
    assert_eq!(rt["mlockall"], false);
    assert_eq!(rt["warnings"].as_array().unwrap().len(), 0, "{rt}");
}

#[test]
fn log_timing_reads_every_cycle_and_leaves_out_the_warm_up() {
    let dir = tempfile::tempdir().unwrap();
    let start = UNIX_EPOCH + Duration::from_secs(1_800_000_000);
    let urdf = include_str!("../../../../config/lwr4plus.urdf");
    let config = include_str!("../../../../config/dq-admittance.toml");
    let mut w = SessionLogWriter::create_at(dir.path(), config, urdf, LogOptions::default(), start)
        .unwrap();
    // 1 ms cycles for 3 s: the first 0.5 s answered in 5 ms (a start-up backlog), then
    // 1..=100 µs in turn; 3 deadline misses in the warm-up, 7 in all.
    for i in 0..3000u64 {
        let mut r = CycleRecord {
            stamp_ns: 1_800_000_000_000_000_000 + i * 1_000_000,
            cycle: i,
            ..CycleRecord::default()
        };
        r.timing.receive_to_send_ns = if i < 500 {
            5_000_000
        } else {
            ((i % 100) as u32 + 1) * 1000 - 500
        };
        r.timing.compute_ns = 2_500;
        r.timing.deadline_misses = match i {
            0..100 => 0,
            100..2999 => 3,
            _ => 7,
        };
        w.write_cycle(&r).unwrap();
    }
    let files = w.finish().unwrap();
    let mut args = vec!["log-timing", "--skip-s", "0.5"];
    args.extend(files.iter().map(|f| f.to_str().unwrap()));
    let out = run(&args);
    assert!(out.status.success(), "{out:?}");
    let t: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(t["cycles"], 3000);
    assert_eq!(t["warm_up_cycles"], 500);
    assert_eq!(t["deadline_misses"], 7);
    assert_eq!(t["deadline_misses_after_warm_up"], 4);
    assert_eq!(quantiles(&t["response_us"]), (50, 99, 100, 99.5, 2500));
    assert_eq!(quantiles(&t["response_all_us"]).4, 3000);
    assert_eq!(quantiles(&t["response_all_us"]).3, 5000.0);
    assert_eq!(quantiles(&t["compute_us"]).0, 3);
    let bytes = t["bytes"].as_u64().unwrap();
    assert_eq!(bytes, std::fs::metadata(&files[0]).unwrap().len());
    assert!((t["bytes_per_cycle"].as_f64().unwrap() - bytes as f64 / 3000.0).abs() < 1e-9);
}

#[test]
fn log_timing_names_a_missing_file() {
    let out = run(&["log-timing", "/nonexistent/session.mcap"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(stderr.contains("/nonexistent/session.mcap"), "{stderr}");
}

#[test]
fn the_echo_floor_runs_the_idle_poller_on_the_responders_cpu() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("floor.json");
    // SCHED_IDLE and pinning need no privilege.
    let (out, report) = echo_floor("0.5", &["--cpu", "0", "--idle-poll"], &json);
    assert!(out.status.success(), "{out:?}");
    let report = report.expect("the JSON report");
    let rt = &report["realtime"];
    assert_eq!(rt["idle_poll"], true, "{rt}");
    assert_eq!(rt["affinity"], true, "{rt}");
    assert_eq!(report["sent"].as_u64(), Some(100));
    // Without a responder CPU there is nowhere to poll: a warning, not a failure.
    let (out, report) = echo_floor("0.1", &["--idle-poll"], &json);
    assert!(out.status.success(), "{out:?}");
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert!(
        stderr.contains("idle poller: needs the responder's CPU"),
        "{stderr}"
    );
    let report = report.expect("the JSON report");
    assert_eq!(report["realtime"]["idle_poll"], false);
}
