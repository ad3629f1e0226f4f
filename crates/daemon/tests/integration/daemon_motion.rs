//! Moves, trajectories, stops and refusals through the real CLI against the daemon and the
//! emulator (lockstep, loopback UDP), and the session replayed bit for bit.

use crate::daemon_common;

use std::process::{Command, Output};
use std::time::Duration;

use daemon_common::{EXE, Rig, RigOptions, f, first_log, u, write_scenario};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(300);

fn cli(rig: &Rig, args: &[&str]) -> Output {
    Command::new(EXE)
        .args(args)
        .arg("--socket")
        .arg(&rig.socket)
        .output()
        .unwrap()
}

fn text(out: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

fn desired(status: &Value) -> [f64; 3] {
    let t = &status["motion"]["desired_pose"]["translation_m"];
    [f(&t[0]), f(&t[1]), f(&t[2])]
}

fn quiet_rig(dir: &std::path::Path, push: bool) -> Rig {
    let scenario = if push {
        daemon_common::LONG_PUSH
    } else {
        "name = \"quiet\"\n"
    };
    let scenario = write_scenario(dir, "motion", scenario);
    let rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &daemon_common::no_change,
        emulator_toml: "",
        journal: None,
    });
    rig.wait_for("command mode", LONG, |s| {
        s["state"] == "commanding" && !s["motion"]["desired_pose"].is_null()
    });
    rig
}

fn wait_idle(rig: &Rig) -> Value {
    rig.wait_for("the motion to end", LONG, |s| {
        s["motion"]["activity"] == "idle"
    })
}

#[test]
fn moves_trajectories_stops_and_refusals_replay_bit_exact() {
    let scenarios = tempfile::tempdir().unwrap();
    let mut rig = quiet_rig(scenarios.path(), false);
    let start = desired(&rig.status());

    // A 50 mm move in 2 s, accepted as shipped; --wait returns when it is there.
    let out = cli(
        &rig,
        &["move", "--by", "0.05,0,0", "--duration", "2", "--wait"],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("move 1: 50.0 mm in 2.00 s"),
        "{}",
        text(&out)
    );
    let s = rig.status();
    let at = desired(&s);
    assert!(
        (at[0] - start[0] - 0.05).abs() < 1e-9,
        "{at:?} from {start:?}"
    );
    assert_eq!(u(&s["motion"]["last_finished"]), 1, "{s}");
    // The arm followed: compliant, no contact, it stands within a millimetre of x_d.
    let shift = &s["displacement_m"];
    assert!(f(&shift[0]).abs() < 1e-3, "{shift}");

    // Refusals exit 1 and say why.
    let out = cli(&rig, &["move", "--by", "0.3,0,0", "--duration", "1"]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert!(
        text(&out).contains("translation speed") && text(&out).contains("limit of 0.1"),
        "{}",
        text(&out)
    );
    let out = cli(&rig, &["move", "--to", "0,0,1.5"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out).contains("workspace box"), "{}", text(&out));

    // Another motion runs: refused unless --replace; tare is refused while moving; stop
    // brings it to rest.
    let out = cli(&rig, &["move", "--by", "0,0.03,0", "--duration", "60"]);
    assert!(out.status.success(), "{}", text(&out));
    let out = cli(&rig, &["move", "--by", "0,0,0.01"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("another motion is running (move 2"),
        "{}",
        text(&out)
    );
    let out = cli(&rig, &["tare"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("tare needs the arm still"),
        "{}",
        text(&out)
    );
    let out = cli(&rig, &["stop"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("stopping move 2"), "{}", text(&out));
    let s = wait_idle(&rig);
    assert_eq!(
        u(&s["motion"]["last_finished"]),
        1,
        "the stopped move did not finish"
    );

    // A replacing move takes over after the brake.
    let out = cli(&rig, &["move", "--by", "0,0.02,0", "--duration", "30"]);
    assert!(out.status.success());
    let out = cli(
        &rig,
        &[
            "move",
            "--by",
            "0,0,-0.01",
            "--duration",
            "1",
            "--replace",
            "--wait",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(u(&rig.status()["motion"]["last_finished"]), 4);

    // A reload during a move ramps the new gains in; the move goes on to its target.
    let out = cli(&rig, &["move", "--by", "0,-0.02,0", "--duration", "4"]);
    assert!(out.status.success(), "{}", text(&out));
    let updates = u(&rig.status()["gain_updates"]);
    let stiffer = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 120.0",
    );
    assert_ne!(stiffer, rig.config_text);
    rig.reload_with(&stiffer);
    let s = rig.wait_for("the reload applied", LONG, |s| {
        u(&s["gain_updates"]) > updates
    });
    assert_eq!(s["motion"]["activity"], "moving", "the move goes on: {s}");
    let s = wait_idle(&rig);
    assert_eq!(u(&s["motion"]["last_finished"]), 5, "{s}");

    // A trajectory from a file, validated whole: a bad line is named and nothing moves.
    let dir = tempfile::tempdir().unwrap();
    let here = desired(&rig.status());
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "time_s,x,y,z\n1.0,0.5,0,0.6\n2.0,0.5,zero,0.6\n").unwrap();
    let out = cli(&rig, &["trajectory", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(text(&out).contains("line 3"), "{}", text(&out));
    let good = dir.path().join("square.csv");
    let [x, y, z] = here;
    std::fs::write(
        &good,
        format!(
            "# a 20 mm square in the base x-z plane\ntime_s,x,y,z\n1.0,{},{y},{z}\n2.0,{},{y},{}\n3.0,{x},{y},{}\n4.0,{x},{y},{z}\n",
            x + 0.02,
            x + 0.02,
            z + 0.02,
            z + 0.02
        ),
    )
    .unwrap();
    let out = cli(&rig, &["trajectory", good.to_str().unwrap(), "--wait"]);
    assert!(out.status.success(), "{}", text(&out));
    let s = rig.status();
    let back = desired(&s);
    assert!(
        (0..3).all(|i| (back[i] - here[i]).abs() < 1e-9),
        "{back:?} {here:?}"
    );
    assert_eq!(u(&s["motion"]["plans_finished"]), 4, "{s}");

    // The session replays bit for bit, the motions with it.
    rig.signal("TERM");
    assert!(rig.wait_exit(LONG).success());
    let log = first_log(&rig);
    daemon_common::assert_replays_bit_exact(&log);
    let summary = daemon_common::replay_summary(&log);
    assert!(
        summary.contains("motion:           5 moves, 1 trajectories (9 waypoints in all), 1 stops"),
        "{summary}"
    );
}

#[test]
fn a_fault_ends_a_move_and_clear_fault_does_not_resume_it() {
    // A 60 N shove at 40 s of emulated time, over a 40 N limit: a `force` fault in the
    // middle of a 120 s move.
    let dir = tempfile::tempdir().unwrap();
    let scenario = write_scenario(
        dir.path(),
        "shove",
        "name = \"shove\"\n[[world.wrench]]\nstart_s = 40.0\nend_s = 40.5\nforce_n = [60.0, 0.0, 0.0]\n",
    );
    let limit = |t: String| t.replace("max_force_n = 80.0", "max_force_n = 40.0");
    let rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &limit,
        emulator_toml: "",
        journal: None,
    });
    rig.wait_for("command mode", LONG, |s| s["state"] == "commanding");
    let out = cli(&rig, &["move", "--by", "0,0,0.04", "--duration", "120"]);
    assert!(out.status.success(), "{}", text(&out));
    let s = rig.wait_for("the force fault", LONG, |s| s["state"] == "fault");
    assert_eq!(s["fault"]["kind"], "force", "{s}");
    assert_eq!(s["motion"]["activity"], "idle", "{s}");
    assert_eq!(u(&s["motion"]["ended_by_fault"]), 1);
    let stopped_at = desired(&s);
    // Refused while faulted, naming the fault.
    let out = cli(&rig, &["move", "--by", "0,0,0.01"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains("a fault is latched (force)"),
        "{}",
        text(&out)
    );
    // After the shove: clear-fault resumes control, not the move.
    rig.wait_for("the shove over", LONG, |s| f(&s["force_n"][0]).abs() < 5.0);
    let reply = rig.request("clear-fault").unwrap();
    assert_eq!(reply["ok"], true, "{reply}");
    rig.wait_for("commanding again", LONG, |s| s["state"] == "commanding");
    let cycles = u(&rig.status()["cycles"]);
    rig.wait_for("200 cycles more", LONG, |s| u(&s["cycles"]) > cycles + 200);
    let s = rig.status();
    assert_eq!(s["motion"]["activity"], "idle", "{s}");
    assert_eq!(desired(&s), stopped_at, "x_d stays where the fault left it");
    assert_eq!(u(&s["motion"]["plans_finished"]), 0);
}
