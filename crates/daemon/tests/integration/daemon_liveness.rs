//! Peer liveness against the emulator (lockstep, loopback UDP): a Net F/T box that boots late
//! or reboots mid-command, a robot that goes silent for 3 s, and stray or jumping FRI
//! sequence numbers. Scripted boot, reboot and silence windows pass in wall time in lockstep
//! (the daemon measures them on its own clock); everything else waits on the status with a
//! deadline.

use crate::daemon_common;

use std::time::Duration;

use daemon_common::{LONG_PUSH, Rig, RigOptions, f, no_change, u, write_scenario};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(120);

/// A lockstep rig under `scenario_text` (written into a temp dir kept alive by the rig).
/// Without `log`, the daemon writes no MCAP log (lockstep after the scripted window runs far
/// faster than real time, and the log is not what these tests look at).
pub(crate) fn rig(
    name: &str,
    scenario_text: &str,
    duration_s: f64,
    log: bool,
) -> (Rig, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write_scenario(dir.path(), name, scenario_text);
    let no_log = |t: String| t.replacen("enabled = true", "enabled = false", 1);
    let rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(duration_s),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: if log { &no_change } else { &no_log },
        emulator_toml: "",
        journal: None,
    });
    (rig, dir)
}

fn events(rig: &Rig) -> Vec<telemetry::EventKind> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(rig.dir.path().join("logs")).unwrap() {
        let (items, _) = telemetry::read_all(&entry.unwrap().path()).unwrap();
        for item in items {
            if let telemetry::LogItem::Event(e) = item {
                out.push(e.kind);
            }
        }
    }
    out
}

fn fault_kind(s: &Value) -> &str {
    s["fault"]["kind"].as_str().unwrap_or("none")
}

fn clear_fault_and_command(rig: &Rig) -> Value {
    let reply = rig.request("clear-fault").unwrap();
    assert_eq!(reply["ok"], true, "{reply}");
    let resumed = rig.wait_for("commanding after clear-fault", LONG, |s| {
        s["state"] == "commanding" && s["fault"].is_null()
    });
    // And it stays so: the sensor is back, no new stale fault.
    let later = rig.wait_for("200 more command cycles", LONG, |s| {
        u(&s["command_cycles"]) > u(&resumed["command_cycles"]) + 200
    });
    assert!(later["fault"].is_null(), "{later}");
    assert_eq!(later["state"], "commanding", "{later}");
    later
}

#[test]
fn a_sensor_box_that_boots_late_is_started_when_it_comes_up() {
    let text = format!("{LONG_PUSH}[faults]\nsensor_boot_s = 2.0\n");
    let (rig, _dir) = rig("late-box", &text, 2000.0, false);
    let waiting = rig.wait_for("the sensor link waiting", LONG, |s| {
        s["sensor"]["state"] == "waiting" && u(&s["sensor"]["start_requests"]) >= 2
    });
    assert!(
        waiting["sensor"]["last_record_age_ms"].is_null(),
        "{waiting}"
    );
    let up = rig.wait_for("the sensor streaming", LONG, |s| {
        s["sensor"]["state"] == "streaming"
    });
    assert!(u(&up["sensor"]["start_requests"]) >= 2, "{up}");
    assert_eq!(
        u(&up["sensor"]["stream_restarts"]),
        0,
        "the first start is no restart"
    );
    // The KRC entered command mode while the box was booting: held with a stale sensor,
    // which clear-fault now ends for good.
    let s = rig.status();
    if !s["fault"].is_null() {
        assert_eq!(fault_kind(&s), "sensor_stale", "{s}");
    }
    if s["state"] != "commanding" {
        clear_fault_and_command(&rig);
    }
    let human = rig.human_status();
    assert!(human.contains("sensor:           streaming"), "{human}");
}

#[test]
fn a_sensor_box_that_reboots_mid_command_faults_at_once_and_recovers_after_clear_fault() {
    let text = format!("{LONG_PUSH}[faults]\nsensor_reboot = [3.0, 5.0]\n");
    let (rig, _dir) = rig("reboot", &text, 2000.0, false);
    let during = rig.wait_for("a stale fault with the link waiting", LONG, |s| {
        fault_kind(s) == "sensor_stale"
            && s["sensor"]["state"] == "waiting"
            && u(&s["sensor"]["start_requests"]) >= 3
    });
    assert_eq!(during["state"], "fault", "{during}");
    // At once: the box stopped at 3 s, cycle 600 at 5 ms; stale_after_s is 4 cycles.
    let cycle = u(&during["fault"]["cycle"]);
    assert!((600..=610).contains(&cycle), "fault at cycle {cycle}");
    assert!(f(&during["sensor"]["waiting_for_s"]) > 0.0, "{during}");
    let human = rig.human_status();
    assert!(human.contains("sensor:           waiting for"), "{human}");
    assert!(human.contains("start requests sent"), "{human}");
    // clear-fault while the box is down: the stale fault comes back.
    let back = rig.wait_for("the new stream", LONG, |s| {
        s["sensor"]["state"] == "streaming" && u(&s["sensor"]["stream_restarts"]) == 1
    });
    assert!(f(&back["sensor"]["last_record_age_ms"]) < 1000.0, "{back}");
    let later = clear_fault_and_command(&rig);
    assert_eq!(u(&later["sensor"]["stream_restarts"]), 1, "{later}");
}

#[test]
fn a_robot_silent_for_3_s_is_reported_logged_and_followed_back_in_monitor_mode() {
    let text = format!("{LONG_PUSH}[faults]\nrobot_silence = [3.0, 6.0]\n");
    let (mut rig, _dir) = rig("silence", &text, 30.0, true);
    let silent = rig.wait_for("robot silence", LONG, |s| {
        s["robot"]["silent"] == true && f(&s["robot"]["silent_for_s"]) > 0.5
    });
    // `state` and the FRI fields are the last known ones, and marked so.
    assert_eq!(silent["state"], "commanding", "{silent}");
    assert_eq!(silent["fri_last_known"], true, "{silent}");
    assert_eq!(silent["fri_state"], "command", "last known: {silent}");
    let human = rig.human_status();
    assert!(
        human.contains("state:            robot silent for"),
        "{human}"
    );
    assert!(human.contains("(last state commanding)"), "{human}");
    assert!(human.contains("(last known,"), "{human}");
    // After the silence lockstep races on to the end of the run (then the emulator exits and
    // the daemon reports silence again), so the return is read from the counters.
    let back = rig.wait_for("the robot back", LONG, |s| {
        u(&s["robot"]["silences"]) >= 1 && u(&s["cycles"]) > 700
    });
    // The KRC fell back for lack of answers and resumed in monitor mode: the session follows
    // it there, and the fallback is latched as a fault (documented).
    assert_eq!(back["fri_state"], "monitor", "{back}");
    assert_eq!(fault_kind(&back), "fallback", "{back}");
    // 600 measurements never arrived: one resync, not 600 losses. (Deadline misses are not
    // asserted: besides the losses they count responses later than a sample time, which
    // depends on how loaded the machine is.)
    assert_eq!(u(&back["fri_resyncs"]), 1, "{back}");
    assert!(u(&back["lost_measurements"]) < 5, "{back}");
    rig.signal("TERM");
    let exit = rig.wait_exit(LONG);
    assert!(exit.success(), "{exit}: {}", rig.daemon_stderr());
    let kinds = events(&rig);
    let silences: Vec<_> = kinds
        .iter()
        .filter(|k| matches!(k, telemetry::EventKind::RobotSilent { .. }))
        .collect();
    assert!(!silences.is_empty(), "{kinds:?}");
    // The scripted silence, once (a stall of the loaded machine may add short ones).
    let backs: Vec<u64> = kinds
        .iter()
        .filter_map(|k| match k {
            telemetry::EventKind::RobotBack { silent_ms } => Some(*silent_ms),
            _ => None,
        })
        .filter(|ms| (2500..4000).contains(ms))
        .collect();
    assert_eq!(backs.len(), 1, "{kinds:?}");
}

#[test]
fn a_late_copy_and_a_sequence_jump_of_1000_are_counted_once_each() {
    let text =
        format!("{LONG_PUSH}[faults]\nfri_resend = [3.0, 1.0]\nfri_sequence_jump = [5.0, 1000]\n");
    // The jumped measurement is held back unanswered, so the lockstep emulator waits out its
    // 100 ms answer timeout and the Net F/T stream pauses with it; on a loaded machine the
    // first records after that can come later than the shipped 20 ms of `stale_after_s`,
    // which is not what this test is about.
    let edit = |t: String| {
        t.replacen("enabled = true", "enabled = false", 1).replacen(
            "stale_after_s = 0.02",
            "stale_after_s = 0.2",
            1,
        )
    };
    let dir = tempfile::tempdir().unwrap();
    let scenario = write_scenario(dir.path(), "stray", &text);
    let rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(30.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &edit,
        emulator_toml: "",
        journal: None,
    });
    let s = rig.wait_for("the copy and the jump", LONG, |s| {
        u(&s["stray_measurements"]) >= 1 && u(&s["fri_resyncs"]) >= 1 && u(&s["cycles"]) > 1400
    });
    assert_eq!(u(&s["stray_measurements"]), 1, "{s}");
    assert_eq!(u(&s["fri_resyncs"]), 1, "{s}");
    // No losses (deadline misses would also count late responses: machine-dependent).
    assert_eq!(u(&s["lost_measurements"]), 0, "{s}");
    assert!(s["fault"].is_null(), "{s}");
    assert!(u(&s["command_cycles"]) > 1000, "{s}");
    let human = rig.human_status();
    assert!(human.contains("1 resyncs, 1 stray measurements"), "{human}");
    let bound = daemon_common::fri_bind(&s).expect("fri_bind in the status");
    assert_ne!(bound.port(), 0, "{s}");
    assert!(
        human.contains(&format!("FRI socket:       {bound}\n")),
        "{human}"
    );
}

#[test]
fn sensor_restart_after_s_is_optional_and_range_checked() {
    use dq_admittance::config::Config;
    let dir = tempfile::tempdir().unwrap();
    let shipped = daemon_common::config_text(dir.path());
    let c = Config::from_toml_str(&shipped, "shipped").unwrap();
    assert_eq!(c.sensor.restart_after_s, 0.1);
    let without = shipped.replace("restart_after_s = 0.1\n", "");
    assert_ne!(without, shipped);
    let c = Config::from_toml_str(&without, "without").unwrap();
    assert_eq!(
        c.sensor.restart_after_s,
        dq_admittance::config::DEFAULT_RESTART_AFTER_S
    );
    for bad in ["0.001", "11.0", "-1.0", "nan", "1e300"] {
        let text = shipped.replace("restart_after_s = 0.1", &format!("restart_after_s = {bad}"));
        let e = Config::from_toml_str(&text, "bad").unwrap_err().to_string();
        assert!(e.contains("sensor.restart_after_s"), "{bad}: {e}");
    }
    let text = shipped.replace("restart_after_s = 0.1", "restart_after_s = 2.5");
    let c = Config::from_toml_str(&text, "ok").unwrap();
    assert_eq!(c.sensor.restart_after_s, 2.5);
}

#[test]
fn a_box_that_comes_back_with_another_calibration_latches_a_fault_naming_both() {
    let text = format!(
        "{LONG_PUSH}[faults]\nsensor_reboot = [3.0, 4.0]\nsensor_reboot_counts_per_force = 2500000.0\n"
    );
    let (rig, _dir) = rig("recalibrated", &text, 2000.0, false);
    let running = rig.wait_for("the stale fault of the reboot", LONG, |s| {
        fault_kind(s) == "sensor_stale"
    });
    assert!(running["sensor"].is_object(), "{running}");
    let s = rig.wait_for("the calibration fault", LONG, |s| {
        fault_kind(s) == "calibration"
    });
    assert_eq!(u(&s["sensor"]["stream_restarts"]), 1, "{s}");
    assert_eq!(f(&s["fault"]["value"]), 2_500_000.0, "{s}");
    let in_use = f(&s["fault"]["limit"]);
    assert!(in_use > 0.0 && in_use != 2_500_000.0, "{s}");
    // clear-fault cannot end it: only a restart takes the new calibration.
    let before = u(&rig.status()["faults_total"]);
    let reply = rig.request("clear-fault").unwrap();
    assert_eq!(reply["ok"], true, "{reply}");
    let after = rig.wait_for("the fault latched again", LONG, |s| {
        u(&s["faults_total"]) > before
    });
    assert_eq!(fault_kind(&after), "calibration", "{after}");
    assert_eq!(after["state"], "fault", "{after}");
}
