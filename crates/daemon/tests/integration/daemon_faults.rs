//! Faults against the emulator (lockstep, loopback UDP).

use crate::daemon_common;

use std::time::Duration;

use daemon_common::{Rig, RigOptions, no_change, u};

const LONG: Duration = Duration::from_secs(900);

fn run_scenario(scenario: &str, duration_s: f64) -> (Rig, serde_json::Value) {
    run_with(scenario, duration_s, &no_change)
}

fn run_with(
    scenario: &str,
    duration_s: f64,
    edit: &dyn Fn(String) -> String,
) -> (Rig, serde_json::Value) {
    run_with_emulator(scenario, duration_s, edit, "")
}

fn run_with_emulator(
    scenario: &str,
    duration_s: f64,
    edit: &dyn Fn(String) -> String,
    emulator_toml: &str,
) -> (Rig, serde_json::Value) {
    let rig = Rig::start(RigOptions {
        scenario,
        duration_s: Some(duration_s),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit,
        emulator_toml,
        journal: None,
    });
    let t0 = std::time::Instant::now();
    while rig.emulator.running() {
        assert!(t0.elapsed() < LONG);
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = rig.status();
    (rig, status)
}

#[test]
fn sensor_dropout_latches_a_stale_fault_and_holds() {
    let (rig, s) = run_scenario("sensor-dropout", 6.0);
    assert_eq!(s["fault"]["kind"], "sensor_stale", "{s}");
    assert_eq!(s["state"], "fault");
    // Held: clear-fault resumes (bumplessly) while the emulator is gone we only check the reply.
    let reply = rig.request("clear-fault").unwrap();
    assert_eq!(reply["ok"], true, "{reply}");
}

#[test]
fn wrench_beyond_limit_latches_a_force_fault() {
    // The scenario's 60 N shove against a 40 N limit.
    let limit = |t: String| t.replace("max_force_n = 80.0", "max_force_n = 40.0");
    let (_rig, s) = run_with("wrench-beyond-limit", 5.0, &limit);
    assert_eq!(s["fault"]["kind"], "force", "{s}");
    assert_eq!(s["fault"]["limit"], 40.0);
    assert!(s["fault"]["value"].as_f64().unwrap() > 40.0);
    assert_eq!(s["state"], "fault");
}

#[test]
fn packet_loss_and_malformed_datagrams_are_counted_and_control_goes_on() {
    // Mild enough for the KRC to stay at PERFECT quality and enter command mode (the shipped
    // network-faults scenario keeps it at OK, below the auto program's start gate).
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mild-faults.toml");
    std::fs::write(
        &path,
        "name = \"mild\"\n[faults]\nfri_loss_rate = 0.004\nfri_corrupt_rate = 0.004\nnetft_loss_rate = 0.02\nnetft_corrupt_rate = 0.01\n",
    )
    .unwrap();
    let (_rig, s) = run_scenario(path.to_str().unwrap(), 12.0);
    assert!(u(&s["lost_measurements"]) > 0, "{s}");
    assert!(u(&s["malformed_fri"]) > 0, "{s}");
    assert!(u(&s["malformed_netft"]) > 0, "{s}");
    assert!(u(&s["deadline_misses"]) >= u(&s["lost_measurements"]));
    assert!(u(&s["command_cycles"]) > 1000, "{s}");
    assert!(u(&s["sensor_losses"]) > 0, "{s}");
    assert!(s["fault"].is_null(), "{s}");
}

#[test]
fn foreign_datagrams_are_ignored() {
    let (_rig, s) = run_scenario("foreign-and-garbage", 6.0);
    assert!(u(&s["foreign_fri"]) > 0, "{s}");
    assert!(u(&s["foreign_netft"]) > 0, "{s}");
    assert!(u(&s["malformed_fri"]) > 0, "{s}");
    assert!(
        s["fault"].is_null(),
        "a foreign packet reached the controller: {s}"
    );
}

#[test]
fn a_krc_sample_time_other_than_the_configured_one_is_refused() {
    // The KRL program opened FRI at 10 ms; the gains are tuned (and dt taken) for 5 ms.
    let (_rig, s) = run_with_emulator(
        "push-release",
        3.0,
        &no_change,
        "[timing]\nsample_time_s = 0.01\n",
    );
    assert_eq!(s["fault"]["kind"], "sample_time", "{s}");
    assert!(
        (s["fault"]["value"].as_f64().unwrap() - 0.01).abs() < 1e-6,
        "{s}"
    );
    assert_eq!(s["fault"]["limit"], 0.005);
    assert_eq!(s["state"], "fault");
    // Held from the start: the admittance never moved the arm despite the push.
    let moved = s["max_displacement_m"].as_f64().unwrap_or(0.0);
    assert!(moved < 1e-3, "the arm moved {moved} m");
}
