//! The daemon against the emulator over real loopback UDP, in lockstep.

use crate::daemon_common;

use std::time::Duration;

use daemon_common::{Rig, RigOptions, f, no_change, u};

const LONG: Duration = Duration::from_secs(900);

/// Every cycle record of the session logs in `dir`, in order.
fn log_records(dir: &std::path::Path) -> Vec<telemetry::CycleRecord> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let (items, _) = telemetry::read_all(&f).unwrap();
        out.extend(items.into_iter().filter_map(|i| match i {
            telemetry::LogItem::Cycle(c) => Some(c),
            _ => None,
        }));
    }
    out
}

/// `(KRC time s, p - p_d in the base frame, conditioned force)` of command-mode records.
fn displacements(records: &[telemetry::CycleRecord]) -> Vec<(f64, dq::Vector3, [f64; 3])> {
    records
        .iter()
        .filter(|r| r.output.x_d[..4].iter().map(|v| v * v).sum::<f64>() > 0.5)
        .map(|r| {
            let x = dq::DualQuaternion::from_vec8(&dq::Vector8::from(r.output.x));
            let x_d = dq::DualQuaternion::from_vec8(&dq::Vector8::from(r.output.x_d));
            let w = r.sensor.wrench;
            (
                f64::from(r.fri.timestamp),
                x.translation() - x_d.translation(),
                [w[0], w[1], w[2]],
            )
        })
        .collect()
}

#[test]
fn push_release_settles_at_the_stiffness_displacement_and_returns() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: Some(40.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: None,
    });
    let t0 = std::time::Instant::now();
    while rig.emulator.running() {
        assert!(t0.elapsed() < LONG, "emulator did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    let status = rig.status();
    assert!(status["fault"].is_null(), "{status}");
    assert!(
        f(&status["max_command_step_rad"]) <= 0.2 * 0.005 * 1.001,
        "{status}"
    );
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(60)).success());
    let samples = displacements(&log_records(&rig.dir.path().join("logs")));
    // 8 N along x from 1 s to 21 s (B/K = 3.75 s): settled over 19.0..20.4 s (the release ramp starts at 20.5 s).
    let settled: Vec<_> = samples
        .iter()
        .filter(|s| (19.0..20.4).contains(&s.0))
        .collect();
    assert!(
        settled.len() > 200,
        "{} settled samples of {}",
        settled.len(),
        samples.len()
    );
    for (t, d, force) in &settled {
        let predicted = force[0] / 80.0;
        assert!(force[0] > 7.0, "t {t}: force {force:?}");
        assert!(
            (d.x - predicted).abs() <= 0.05 * predicted,
            "t {t}: {} m vs F/K = {predicted} m",
            d.x
        );
        assert!(
            d.y.abs() < 0.1 * d.x && d.z.abs() < 0.1 * d.x,
            "t {t}: not along the force: {d:?}"
        );
    }
    // Released at 21 s; 18 s later (about 5 time constants) back at x_d.
    let end: Vec<_> = samples.iter().filter(|s| s.0 > 39.0).collect();
    assert!(!end.is_empty());
    for (t, d, _) in end {
        assert!(d.norm() < 0.005, "t {t}: still displaced {d:?}");
    }
}

/// SIGTERM in command mode: decelerate to a hold, get the KRC out of command mode, flush the
/// log, exit 0. The log's last cycle must show the KRC in monitor mode, with both KRL
/// conventions (Stanford: asked for; auto: the loop stops answering at the hold and the KRC
/// leaves command mode by its own timing supervision).
fn sigterm_leaves_command_mode_and_exits_zero(stanford: bool) {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: None,
        stanford,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: None,
    });
    rig.wait_for("command mode", LONG, |s| {
        s["fri_state"] == "command" && u(&s["command_cycles"]) > 300
    });
    rig.signal("TERM");
    let exit = rig.wait_exit(Duration::from_secs(120));
    let stderr = rig.daemon_stderr();
    assert!(exit.success(), "{exit}: {stderr}");
    assert!(stderr.contains("SIGTERM"), "{stderr}");
    let records = log_records(&rig.dir.path().join("logs"));
    let last = records.last().expect("no cycle logged");
    assert_eq!(
        last.fri.state,
        fri::FriState::Monitor.to_wire(),
        "the KRC was still in command mode at the last logged cycle {}",
        last.cycle
    );
    // At a hold: the last command-mode step is at most the final half-step of the
    // deceleration (well below 1e-4 rad per cycle, 0.02 rad/s at 5 ms).
    let commanding: Vec<_> = records
        .iter()
        .filter(|r| r.fri.state == fri::FriState::Command.to_wire())
        .collect();
    let tail = &commanding[commanding.len().saturating_sub(2)..];
    let step = tail
        .windows(2)
        .flat_map(|w| {
            (0..7).map(|j| {
                (w[1].output.joint_position_command[j] - w[0].output.joint_position_command[j])
                    .abs()
            })
        })
        .fold(0.0, f64::max);
    assert!(
        step < 1e-4,
        "the arm was still moving ({step} rad per cycle) when command mode ended"
    );
}

#[test]
fn sigterm_leaves_command_mode_and_exits_zero_stanford_krl() {
    sigterm_leaves_command_mode_and_exits_zero(true);
}

#[test]
fn sigterm_leaves_command_mode_and_exits_zero_auto_krl() {
    sigterm_leaves_command_mode_and_exits_zero(false);
}

#[test]
fn sighup_new_stiffness_changes_displacement_without_a_jump_and_bad_file_is_refused() {
    let scenario_dir = tempfile::tempdir().unwrap();
    let mut rig = daemon_common::start_long_push(scenario_dir.path());
    let krc_t = |s: &serde_json::Value| f(&s["krc_time_s"]);
    let settled = |s: &serde_json::Value, k: f64| {
        let (dx, fx) = (f(&s["displacement_m"][0]), f(&s["force_n"][0]));
        assert!(fx > 7.0, "{s}");
        assert!(
            (dx - fx / k).abs() <= 0.05 * fx / k,
            "{dx} m vs F/K = {} m: {s}",
            fx / k
        );
        dx
    };
    // Settled at K = 80 after 5 time constants (B/K = 3.75 s).
    let before = rig.wait_for("settled push", LONG, |s| krc_t(s) > 25.0);
    let dx_before = settled(&before, 80.0);
    let text = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 160.0",
    );
    rig.reload_with(&text);
    let applied = rig.wait_for("reload", LONG, |s| u(&s["gain_updates"]) == 1);
    assert_eq!(applied["last_reload"]["accepted"], true, "{applied}");
    assert_eq!(applied["gains"]["stiffness_translation_diag"][0], 160.0);
    let t_reload = krc_t(&applied);
    // K = 160: half the displacement, B/K = 1.9 s.
    let after = rig.wait_for("re-settled", LONG, |s| krc_t(s) > t_reload + 15.0);
    let dx_after = settled(&after, 160.0);
    assert!(
        (dx_after / dx_before - 0.5).abs() < 0.05,
        "{dx_after} vs {dx_before}"
    );
    assert!(after["fault"].is_null(), "{after}");
    // Ramped, never stepped: the command moved less than the velocity limit allows per cycle.
    assert!(
        f(&after["max_command_step_rad"]) <= 0.2 * 0.005 * 1.001,
        "jump: {after}"
    );

    // An invalid file: refused, named, old gains kept.
    let bad = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = -1.0",
    );
    rig.reload_with(&bad);
    let refused = rig.wait_for("refusal", LONG, |s| s["last_reload"]["accepted"] == false);
    let message = refused["last_reload"]["message"].as_str().unwrap();
    assert!(
        message.contains("admittance.stiffness_translation"),
        "{message}"
    );
    assert_eq!(u(&refused["gain_updates"]), 1);
    assert_eq!(refused["gains"]["stiffness_translation_diag"][0], 160.0);
    // A restart-only key: refused and named.
    let restart = rig
        .config_text
        .replace(
            "stiffness_translation = 80.0",
            "stiffness_translation = 160.0",
        )
        .replace("law = \"aclog\"", "law = \"acim\"");
    rig.reload_with(&restart);
    let refused = rig.wait_for("restart refusal", LONG, |s| {
        s["last_reload"]["message"]
            .as_str()
            .is_some_and(|m| m.contains("admittance.law"))
    });
    assert_eq!(refused["last_reload"]["accepted"], false);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(60)).success());
}

#[test]
#[ignore = "60 s of wall time at 1 ms; run on a quiet machine: cargo test -p dq-admittance --test integration -- --ignored realtime_60_s"]
fn realtime_60_s_at_1_ms_reports_latency_and_misses() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: Some(60.0),
        stanford: false,
        realtime_1ms: true,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: None,
    });
    let t0 = std::time::Instant::now();
    while rig.emulator.running() {
        assert!(t0.elapsed() < Duration::from_secs(120));
        std::thread::sleep(Duration::from_millis(100));
    }
    let s = rig.status();
    let l = &s["latency_us"];
    println!(
        "60 s at 1 ms: {} cycles, response p50 {} us p99 {} us p99.9 {} us max {} us, {} deadline misses, {} lost",
        s["cycles"],
        l["p50"],
        l["p99"],
        l["p99_9"],
        l["max"],
        s["deadline_misses"],
        s["lost_measurements"]
    );
    assert!(u(&s["cycles"]) > 50_000, "{s}");
    assert!(u(&l["p99"]) > 0);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(30)).success());
}

/// `dq-admittance tare` (the control socket) while the arm is free: a 3 N sensor offset reads
/// as a force before, and is gone after the tare; the tare is logged as requested and done.
#[test]
fn tare_on_request_removes_the_sensor_offset() {
    let scenarios = tempfile::tempdir().unwrap();
    let scenario = daemon_common::write_scenario(
        scenarios.path(),
        "still",
        "name = \"still\"\ndescription = \"no contact\"\nduration_s = 600.0\n",
    );
    let mut rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: None,
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "[sensor]\nforce_offset_n = [3.0, 0.0, 0.0]\n",
        journal: None,
    });
    let force_norm = |s: &serde_json::Value| {
        (0..3)
            .map(|i| f(&s["force_n"][i]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let before = rig.wait_for("command mode with the offset", LONG, |s| {
        s["fri_state"] == "command" && u(&s["command_cycles"]) > 200
    });
    // The shipped deadband ("shrink", 0.5 N per axis of the sensor) takes 0.5 N off the
    // 3 N along the sensor's x.
    assert!(
        (force_norm(&before) - 2.5).abs() < 0.2,
        "offset before the tare: {}",
        before["force_n"]
    );
    let reply = rig.request("tare").expect("no reply to tare");
    assert_eq!(reply["ok"], true, "{reply}");
    let after = rig.wait_for("the tare", LONG, |s| u(&s["tares"]) >= 1);
    let settled = rig.wait_for("200 more cycles", LONG, |s| {
        u(&s["command_cycles"]) > u(&after["command_cycles"]) + 200
    });
    assert!(
        force_norm(&settled) < 0.3,
        "force after the tare: {}",
        settled["force_n"]
    );
    rig.signal("TERM");
    let exit = rig.wait_exit(Duration::from_secs(120));
    assert!(exit.success(), "{exit}: {}", rig.daemon_stderr());
    let mut requested = 0;
    let mut done = 0;
    for entry in std::fs::read_dir(rig.dir.path().join("logs")).unwrap() {
        let (items, _) = telemetry::read_all(&entry.unwrap().path()).unwrap();
        for item in items {
            if let telemetry::LogItem::Event(e) = item {
                match e.kind {
                    telemetry::EventKind::TareRequested { samples, .. } => {
                        assert_eq!(samples, 200);
                        requested += 1;
                    }
                    telemetry::EventKind::Tare { .. } => done += 1,
                    _ => {}
                }
            }
        }
    }
    assert_eq!((requested, done), (1, 1), "tare events in the log");
}
