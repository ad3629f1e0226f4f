//! The daemon against the emulator over real loopback UDP, in lockstep.

mod daemon_common;

use std::time::Duration;

use daemon_common::{Rig, RigOptions, f, no_change, u};

const LONG: Duration = Duration::from_secs(900);

/// Samples `(cycle, displacement_x, force_x, rotation)` until the emulator ends.
fn record_until_emulator_exits(rig: &mut Rig) -> Vec<(u64, f64, f64, f64)> {
    let t0 = std::time::Instant::now();
    let mut samples = Vec::new();
    while matches!(rig.emulator.try_wait(), Ok(None)) {
        assert!(t0.elapsed() < LONG, "emulator did not finish");
        if let Some(s) = rig.try_status() {
            samples.push((
                u(&s["cycles"]),
                f(&s["displacement_m"][0]),
                f(&s["force_n"][0]),
                f(&s["rotation_rad"]),
            ));
            assert!(s["fault"].is_null(), "unexpected fault: {s}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    samples
}

#[test]
fn push_release_settles_at_the_stiffness_displacement_and_returns() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: Some(40.0),
        stanford: false,
        realtime_1ms: false,
        edit: &no_change,
    });
    let samples = record_until_emulator_exits(&mut rig);
    // Push 8 N from 1 s to 21 s (cycle = t / 5 ms); settled by 19.5..20.9 s.
    let settled: Vec<_> = samples.iter().filter(|s| (3900..4180).contains(&s.0)).collect();
    assert!(!settled.is_empty(), "no samples in the settled window: {} samples", samples.len());
    for (cycle, dx, fx, _) in &settled {
        let predicted = fx / 80.0;
        assert!(*fx > 7.0, "cycle {cycle}: force {fx}");
        assert!(*dx > 0.0, "moved against the force");
        assert!((dx - predicted).abs() <= 0.05 * predicted, "cycle {cycle}: {dx} m vs F/K = {predicted} m");
    }
    // Released at 21 s; 19 s later (5 time constants) back at x_d.
    let last = samples.last().unwrap();
    assert!(last.0 > 7800, "ran to {}", last.0);
    assert!(last.1.abs() < 0.005, "did not return: {last:?}");
    let status = rig.status();
    assert!(f(&status["max_command_step_rad"]) < 0.2 * 0.005 * 1.01, "{status}");
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(60)).success());
}

#[test]
fn sigterm_leaves_command_mode_and_exits_zero() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: None,
        stanford: true,
        realtime_1ms: false,
        edit: &no_change,
    });
    rig.wait_for("command mode", LONG, |s| s["fri_state"] == "command" && u(&s["command_cycles"]) > 300);
    rig.signal("TERM");
    let exit = rig.wait_exit(Duration::from_secs(120));
    let stderr = rig.daemon_stderr();
    assert!(exit.success(), "{exit}: {stderr}");
    assert!(stderr.contains("SIGTERM"), "{stderr}");
    let logs: Vec<_> = std::fs::read_dir(rig.dir.path().join("logs")).unwrap().collect();
    assert!(!logs.is_empty(), "no log written");
}

#[test]
fn sighup_new_stiffness_changes_displacement_without_a_jump_and_bad_file_is_refused() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: Some(40.0),
        stanford: false,
        realtime_1ms: false,
        edit: &no_change,
    });
    // Settled under 8 N at K = 80 (x ≈ 0.1 m) by ~15 s.
    let before = rig.wait_for("settled push", LONG, |s| u(&s["cycles"]) > 3000);
    let dx_before = f(&before["displacement_m"][0]);
    // K = 160: settles at half the displacement.
    let text = rig.config_text.replace("stiffness_translation = 80.0", "stiffness_translation = 160.0");
    std::fs::write(&rig.config_path, text).unwrap();
    rig.signal("HUP");
    let applied = rig.wait_for("reload", LONG, |s| u(&s["gain_updates"]) == 1);
    assert_eq!(applied["last_reload"]["accepted"], true, "{applied}");
    let after = rig.wait_for("re-settled", LONG, |s| u(&s["cycles"]) > 4150);
    let (dx, fx) = (f(&after["displacement_m"][0]), f(&after["force_n"][0]));
    assert!(dx < 0.75 * dx_before, "{dx} vs {dx_before}");
    assert!((dx - fx / 160.0).abs() < 0.1 * fx / 160.0, "{dx} vs {}", fx / 160.0);
    assert!(f(&after["max_command_step_rad"]) < 0.2 * 0.005 * 1.01, "jump: {after}");
    assert_eq!(after["gains"]["stiffness_translation_diag"][0], 160.0);

    // An invalid file: refused, named, old gains kept.
    let bad = rig.config_text.replace("stiffness_translation = 80.0", "stiffness_translation = -1.0");
    std::fs::write(&rig.config_path, bad).unwrap();
    rig.signal("HUP");
    let refused = rig.wait_for("refusal", LONG, |s| s["last_reload"]["accepted"] == false);
    let message = refused["last_reload"]["message"].as_str().unwrap();
    assert!(message.contains("admittance.stiffness_translation"), "{message}");
    assert_eq!(u(&refused["gain_updates"]), 1);
    assert_eq!(refused["gains"]["stiffness_translation_diag"][0], 160.0);
    // A restart-only key: refused and named.
    let restart = rig.config_text.replace("stiffness_translation = 80.0", "stiffness_translation = 160.0")
        .replace("law = \"aclog\"", "law = \"acim\"");
    std::fs::write(&rig.config_path, restart).unwrap();
    rig.signal("HUP");
    let refused = rig.wait_for("restart refusal", LONG, |s| {
        s["last_reload"]["message"].as_str().is_some_and(|m| m.contains("admittance.law"))
    });
    assert_eq!(refused["last_reload"]["accepted"], false);
}

#[test]
#[ignore = "60 s of wall time at 1 ms; run on a quiet machine: cargo test -p dq-admittance --test daemon_loopback -- --ignored"]
fn realtime_60_s_at_1_ms_reports_latency_and_misses() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: Some(60.0),
        stanford: false,
        realtime_1ms: true,
        edit: &no_change,
    });
    let t0 = std::time::Instant::now();
    while matches!(rig.emulator.try_wait(), Ok(None)) {
        assert!(t0.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(100));
    }
    let s = rig.status();
    let l = &s["latency_us"];
    println!(
        "60 s at 1 ms: {} cycles, response p50 {} us p99 {} us p99.9 {} us max {} us, {} deadline misses, {} lost",
        s["cycles"], l["p50"], l["p99"], l["p99_9"], l["max"], s["deadline_misses"], s["lost_measurements"]
    );
    assert!(u(&s["cycles"]) > 50_000, "{s}");
    assert!(u(&l["p99"]) > 0);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(30)).success());
}
