//! A wall clock that is off or steps while the daemon runs (a process-wide offset, chrony or
//! NTP stepping it after boot), with the real daemon under libfaketime: the offset comes from
//! a file the test rewrites, the monotonic clock stays true, as under a real step.
//!
//! Needs libfaketime (`apt-get install faketime`); `.ci/run` installs it and runs these.

use std::path::Path;

use std::time::{Duration, Instant};

use super::daemon_untrusted_krc::{Mode, commanding, start_with};
use crate::daemon_common::{self, f, u};

const LONG: Duration = Duration::from_secs(120);
const LIBFAKETIME: &str = "/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1";

fn faked_clock(offset_file: &Path) -> Vec<(&'static str, String)> {
    vec![
        ("LD_PRELOAD", LIBFAKETIME.to_owned()),
        ("FAKETIME_TIMESTAMP_FILE", offset_file.display().to_string()),
        // Read the file at every call: the step happens when the test writes it.
        ("FAKETIME_NO_CACHE", "1".to_owned()),
        ("FAKETIME_DONT_FAKE_MONOTONIC", "1".to_owned()),
    ]
}

#[test]
#[ignore = "needs libfaketime (apt-get install faketime); .ci/run installs it and runs the ignored clock tests"]
fn clock_offset_and_steps_are_no_latency_no_age_and_no_stamp_jump() {
    assert!(Path::new(LIBFAKETIME).exists(), "{LIBFAKETIME} is missing");
    let dir = tempfile::tempdir().unwrap();
    let offset = dir.path().join("faketime");
    // The daemon's wall clock is an hour ahead of the kernel's stamps from the start.
    std::fs::write(&offset, "+3600\n").unwrap();
    let (mut rig, _proxy) = start_with(Mode::Pass, 0.005, None, &faked_clock(&offset));
    let start = commanding(&rig);
    // Streaming at once, not a start request re-sent every cycle; latencies of microseconds.
    let settled = rig.wait_for("a second more of commanding", LONG, |s| {
        u(&s["command_cycles"]) > u(&start["command_cycles"]) + 200
    });
    assert!(u(&settled["sensor"]["start_requests"]) <= 2, "{settled}");
    assert!(f(&settled["latency_us"]["max"]) < 100_000.0, "{settled}");
    assert!(
        f(&settled["sensor"]["last_record_age_ms"]) < 100.0,
        "{settled}"
    );

    // chrony steps the clock back by the hour.
    std::fs::write(&offset, "+0\n").unwrap();
    let stepped = rig.wait_for("the step seen", LONG, |s| {
        u(&s["untrusted"]["clock_steps"]) >= 1
    });
    let step = f(&stepped["untrusted"]["last_clock_step_s"]);
    assert!((step + 3600.0).abs() < 1.0, "step {step}: {stepped}");
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(500) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let after = rig.status();
    assert_eq!(after["state"], "commanding", "{after}");
    assert_eq!(after["robot"]["silent"], false, "{after}");
    assert!(f(&after["latency_us"]["max"]) < 100_000.0, "{after}");
    assert!(
        u(&after["sensor"]["start_requests"]) <= u(&settled["sensor"]["start_requests"]),
        "{after}"
    );
    assert!(f(&after["sensor"]["last_record_age_ms"]) < 100.0, "{after}");
    rig.signal("TERM");
    assert!(rig.wait_exit(LONG).success());
    let stderr = rig.daemon_stderr();
    assert!(
        stderr.contains("the wall clock was stepped by -3600"),
        "{stderr}"
    );

    // The log's stamps ran on: receive stamps span what the KRC's clock spans, not an hour
    // more or less, and the summary lists the step.
    let log = daemon_common::first_log(&rig);
    let text = daemon_common::replay_summary(&log);
    assert!(text.contains("wall clock steps: -3600"), "{text}");
    assert!(!text.contains("gaps:"), "{text}");
    let (items, _) = telemetry::read_all(&log).unwrap();
    let stamps: Vec<u64> = items
        .iter()
        .filter_map(|i| match i {
            telemetry::LogItem::Cycle(r) => Some(r.stamp_ns),
            _ => None,
        })
        .collect();
    assert!(
        stamps.windows(2).all(|w| w[1] >= w[0]),
        "stamps never go back"
    );
    let span_s = (stamps[stamps.len() - 1] - stamps[0]) as f64 * 1e-9;
    assert!(span_s < 600.0, "stamps span {span_s} s");
}
