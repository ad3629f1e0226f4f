//! Numbers in the emulator's configuration and scenarios that would overflow a timer or make
//! the servo substep without end are refused naming the key; files that are not regular files
//! are refused by name without blocking.

use fri_emulator::config::EmulatorConfig;
use fri_emulator::scenario::Scenario;

#[test]
fn durations_timeouts_and_bandwidths_are_bounded() {
    for (text, key) in [
        ("[timing]\nduration_s = 1e300\n", "timing.duration_s"),
        (
            "[timing]\nlockstep_answer_timeout_s = 1e300\n",
            "timing.lockstep_answer_timeout_s",
        ),
        (
            "[servo]\nmodel = \"second_order\"\nbandwidth_hz = 1e12\n",
            "servo.bandwidth_hz",
        ),
    ] {
        let e = EmulatorConfig::from_toml(text).expect_err(text);
        assert!(e.to_string().starts_with(key), "{text}: {e}");
    }
    for (text, key) in [
        ("name = \"x\"\nduration_s = 1e300\n", "duration_s"),
        (
            "name = \"x\"\n[[world.wrench]]\nstart_s = 1.0\nend_s = 1e300\nramp_s = 0.5\nforce_n = [1.0, 0.0, 0.0]\n",
            "world.wrench.end_s",
        ),
    ] {
        let e = Scenario::from_toml(text).expect_err(text);
        assert!(e.to_string().starts_with(key), "{text}: {e}");
    }
}

#[test]
fn a_scenario_that_is_not_a_regular_file_is_refused() {
    let fifo =
        std::env::temp_dir().join(format!("fri-emulator-ranges-{}.toml", std::process::id()));
    let _ = std::fs::remove_file(&fifo);
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let e = Scenario::load(&fifo).unwrap_err();
    let _ = std::fs::remove_file(&fifo);
    assert!(e.to_string().contains("not a regular file (a FIFO)"), "{e}");
    let e = EmulatorConfig::load(std::path::Path::new("/dev/zero")).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
}

/// The command line's numbers out of range: exit 2, naming the flag and its range, before
/// anything binds.
#[test]
fn out_of_range_flags_are_refused_naming_the_flag() {
    for (args, flag, range) in [
        (["--duration", "1e300"], "--duration", "(0, 604800] s"),
        (["--sample-time", "0"], "--sample-time", "[0.001, 0.1] s"),
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_fri-emulator"))
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(flag) && err.contains(range), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
