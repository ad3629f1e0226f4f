//! A reload (SIGHUP) refuses what `check-config` refuses, with the same message, and keeps the
//! running gains: a gain that overflows (once accepted, then faulting `non_finite` at the first
//! command cycle), a stale check that would never fire, and a configuration path that became a
//! FIFO (read without blocking).

use crate::daemon_common;

use std::time::Duration;

use daemon_common::u;

const LONG: Duration = Duration::from_secs(120);

#[test]
fn a_reload_refuses_out_of_range_values_and_non_regular_files() {
    let scenario_dir = tempfile::tempdir().unwrap();
    let mut rig = daemon_common::start_long_push(scenario_dir.path());
    rig.wait_for("commanding", LONG, |s| s["state"] == "commanding");
    let mut refusals = 0u64;
    for (from, to, named) in [
        (
            "stiffness_translation = 80.0",
            "stiffness_translation = 1e308",
            "admittance.stiffness_translation: every entry must be at most 1e6",
        ),
        (
            "stale_after_s = 0.02",
            "stale_after_s = 1e300",
            "sensor.stale_after_s: must be > 0 and at most 1 s",
        ),
    ] {
        assert!(rig.config_text.contains(from));
        rig.reload_with(&rig.config_text.replacen(from, to, 1));
        refusals += 1;
        let s = rig.wait_for("refusal", LONG, |s| {
            s["last_reload"]["accepted"] == false
                && s["last_reload"]["message"]
                    .as_str()
                    .is_some_and(|m| m.contains(named))
        });
        assert_eq!(u(&s["gain_updates"]), 0, "{s}");
        assert_eq!(s["gains"]["stiffness_translation_diag"][0], 80.0, "{s}");
        assert!(s["fault"].is_null(), "{s}");
    }
    assert_eq!(refusals, 2);
    // The configuration path replaced by a FIFO: refused at once, naming it.
    std::fs::remove_file(&rig.config_path).unwrap();
    let made = std::process::Command::new("mkfifo")
        .arg(&rig.config_path)
        .status()
        .unwrap();
    assert!(made.success());
    rig.signal("HUP");
    let s = rig.wait_for("FIFO refusal", LONG, |s| {
        s["last_reload"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("not a regular file (a FIFO)"))
    });
    assert_eq!(s["last_reload"]["accepted"], false);
    assert_eq!(s["state"], "commanding", "{s}");
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(60)).success());
}
