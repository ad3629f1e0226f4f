//! Numeric command-line arguments out of range are refused by clap (exit status 2, a message
//! naming the flag and the range) before anything runs; `demo --seconds 1e300` once panicked.

use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

/// Runs the binary; returns (exit status, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(BIN).args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn out_of_range_numbers_are_refused_naming_the_flag() {
    for (args, flag, range) in [
        (
            &["demo", "--seconds", "1e300"][..],
            "--seconds",
            "(0, 86400] s",
        ),
        (&["demo", "--seconds=-1"][..], "--seconds", "(0, 86400] s"),
        (&["demo", "--seconds", "nan"][..], "--seconds", "finite"),
        (
            &["experiment", "--samples", "0"][..],
            "--samples",
            "1..=100000",
        ),
        (
            &["experiment", "--duration", "1e300"][..],
            "--duration",
            "(0, 3600] s",
        ),
        (&["experiment", "--dt", "0"][..], "--dt", "(0, 0.1] s"),
        (&["experiment", "--sigma", "inf"][..], "--sigma", "finite"),
        (
            &["latency-floor", "--sample-time", "5"][..],
            "--sample-time",
            "[0.001, 0.1] s",
        ),
        (
            &["latency-floor", "--seconds", "1e300"][..],
            "--seconds",
            "(0, 86400] s",
        ),
        (&["latency-floor", "--cpu", "5000"][..], "--cpu", "0..=1023"),
        (
            &["latency-floor", "--priority", "200"][..],
            "--priority",
            "0..=99",
        ),
        (
            &["log-timing", "--skip-s=-3", "x.mcap"][..],
            "--skip-s",
            "[0, 86400] s",
        ),
    ] {
        let (code, err) = run(args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(range), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
