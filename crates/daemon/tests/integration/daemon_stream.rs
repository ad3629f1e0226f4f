//! The streamed reference against the real daemon and the emulator in real time: the
//! repository's Python client streams a circle, the desired pose follows it smoothly within
//! the limits; bad datagrams are refused and counted; `stop` brakes a stream that goes on,
//! whose samples are then refused; the session replays bit for bit.

use crate::daemon_common;

use std::net::{SocketAddr, UdpSocket};
use std::process::Command;
use std::time::Duration;

use daemon_common::{EXE, Rig, RigOptions, f, first_log, u, write_scenario};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(300);
const TOOLS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tools/python");

fn stream_port(status: &Value) -> SocketAddr {
    status["motion"]["stream"]["listening"]
        .as_str()
        .and_then(|a| a.parse().ok())
        .unwrap_or_else(|| panic!("not listening: {status}"))
}

fn list(v: &Value) -> String {
    let items: Vec<String> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|x| format!("{}", f(x)))
        .collect();
    items.join(",")
}

fn circle(port: u16, status: &Value, duration_s: f64) -> Command {
    let pose = &status["motion"]["desired_pose"];
    let mut c = Command::new("python3");
    c.arg(format!("{TOOLS}/stream_circle.py"))
        .args(["--port", &port.to_string()])
        .arg(format!("--center={}", list(&pose["translation_m"])))
        .arg(format!("--rotation={}", list(&pose["rotation"])))
        .args(["--radius", "0.02", "--period", "4", "--rate", "30"])
        .args(["--duration", &duration_s.to_string()]);
    c
}

#[test]
fn a_streamed_circle_is_followed_refusals_are_counted_and_the_session_replays() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write_scenario(dir.path(), "quiet", "name = \"quiet\"\n");
    let mut rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: true,
        edit: &daemon_common::no_change,
        emulator_toml: "",
        journal: None,
    });
    let s = rig.wait_for("command mode", LONG, |s| {
        s["state"] == "commanding" && !s["motion"]["desired_pose"].is_null()
    });
    let port = stream_port(&s).port();

    // One turn of a 20 mm circle at 30 Hz, 4 s.
    let out = circle(port, &s, 4.0).output().expect("python3 runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let after = rig.wait_for("the stream to end", LONG, |s| {
        s["motion"]["activity"] == "idle" && u(&s["motion"]["stream"]["taken"]) > 0
    });
    let stream = &after["motion"]["stream"];
    let taken = u(&stream["taken"]);
    assert!(
        taken >= 100,
        "{stream}\nstate {}, fault {}, untrusted {}",
        after["state"],
        after["fault"],
        after["untrusted"]
    );
    assert_eq!(u(&stream["refused"]["malformed"]), 0, "{stream}");
    assert_eq!(u(&stream["refused"]["non_unit"]), 0, "{stream}");
    assert_eq!(u(&stream["refused"]["over_limit"]), 0, "{stream}");

    // Bad datagrams: refused, counted, named (from another sender: after the stream's
    // timeout, so the stream's lock on its sender has ended).
    std::thread::sleep(Duration::from_millis(400));
    let sender = UdpSocket::bind("127.0.0.1:0").unwrap();
    let target: SocketAddr = ([127, 0, 0, 1], port).into();
    sender.send_to(b"not a sample", target).unwrap();
    let mut sample = reference_stream::Sample {
        sequence: 1,
        time_s: 1.0,
        translation_m: [0.0, 0.0, 0.6],
        rotation: [1.01, 0.0, 0.0, 0.0],
        twist: None,
    };
    let mut buf = [0u8; reference_stream::SAMPLE_LEN];
    sample.emit(&mut buf).unwrap();
    sender.send_to(&buf, target).unwrap();
    let s = rig.wait_for("both refusals counted", LONG, |s| {
        let r = &s["motion"]["stream"]["refused"];
        u(&r["malformed"]) == 1 && u(&r["non_unit"]) == 1
    });
    let last = s["motion"]["stream"]["last_refusal"].as_str().unwrap_or("");
    assert!(last.contains("norm"), "{last}");
    // A jump of 0.5 m in 10 ms from a fresh stream's first sample: over the limits.
    std::thread::sleep(Duration::from_millis(400));
    let here = &s["motion"]["desired_pose"];
    sample.rotation = [
        f(&here["rotation"][0]),
        f(&here["rotation"][1]),
        f(&here["rotation"][2]),
        f(&here["rotation"][3]),
    ];
    let p = &here["translation_m"];
    sample.translation_m = [f(&p[0]), f(&p[1]), f(&p[2])];
    sample.sequence = 10;
    sample.time_s = 100.0;
    sample.emit(&mut buf).unwrap();
    sender.send_to(&buf, target).unwrap();
    sample.sequence = 11;
    sample.time_s = 100.01;
    sample.translation_m[0] += 0.5;
    sample.emit(&mut buf).unwrap();
    sender.send_to(&buf, target).unwrap();
    rig.wait_for("the jump refused", LONG, |s| {
        u(&s["motion"]["stream"]["refused"]["over_limit"]) == 1
    });

    // `stop` while a stream goes on: it brakes, and the stream's samples are refused until
    // it pauses.
    std::thread::sleep(Duration::from_millis(400));
    let s = rig.status();
    let mut python = circle(port, &s, 3.0).spawn().expect("python3 runs");
    rig.wait_for("streaming", LONG, |s| {
        s["motion"]["activity"] == "streaming"
    });
    std::thread::sleep(Duration::from_millis(500));
    let out = Command::new(EXE)
        .args(["stop", "--socket"])
        .arg(&rig.socket)
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("stopping a stream"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let s = rig.wait_for("stream samples refused after the stop", LONG, |s| {
        u(&s["motion"]["stream"]["refused_by_rt"]["stream_stopped"]) > 10
    });
    assert_ne!(s["motion"]["activity"], "streaming", "{s}");
    assert!(python.wait().unwrap().success());

    // The other two sources in the same session: a move and a trajectory.
    rig.wait_for("at rest", LONG, |s| s["motion"]["activity"] == "idle");
    std::thread::sleep(Duration::from_millis(400));
    let run = |args: &[&str]| {
        let out = Command::new(EXE)
            .args(args)
            .arg("--socket")
            .arg(&rig.socket)
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}: {out:?}");
    };
    run(&["move", "--by", "0,0,0.01", "--duration", "1", "--wait"]);
    let file = dir.path().join("back.toml");
    std::fs::write(
        &file,
        "frame = \"tool\"\n[[waypoint]]\ntranslation_m = [0.01, 0.0, 0.0]\n[[waypoint]]\ntranslation_m = [0.0, 0.0, 0.0]\n",
    )
    .unwrap();
    run(&["trajectory", file.to_str().unwrap(), "--wait"]);

    rig.signal("TERM");
    assert!(rig.wait_exit(LONG).success());
    let log = first_log(&rig);
    daemon_common::assert_replays_bit_exact(&log);
    let summary = daemon_common::replay_summary(&log);
    let line = summary
        .lines()
        .find(|l| l.starts_with("motion:"))
        .unwrap_or_default();
    assert!(
        line.contains("1 moves, 1 trajectories") && line.contains("streamed samples"),
        "{summary}"
    );
    eprintln!("{line}");

    // The desired pose went round the circle: up to its diameter from where it started, and
    // never faster than the limit.
    let (items, _) = telemetry::read_all(&log).unwrap();
    let poses: Vec<(u64, dq::Vector3)> = items
        .iter()
        .filter_map(|i| match i {
            telemetry::LogItem::Cycle(r) if r.output.state == 2 => {
                let x = dq::DualQuaternion::from_vec8(&dq::Vector8::from(r.output.x_d));
                Some((r.stamp_ns, x.translation()))
            }
            _ => None,
        })
        .collect();
    let start = poses[0].1;
    let reach = poses
        .iter()
        .map(|(_, p)| (p - start).norm())
        .fold(0.0, f64::max);
    assert!((0.035..0.045).contains(&reach), "reach {reach}");
    let dt = 0.005;
    let speed = poses
        .windows(2)
        .map(|w| (w[1].1 - w[0].1).norm() / dt)
        .fold(0.0, f64::max);
    assert!(speed <= 0.1 + 1e-6, "peak desired speed {speed} m/s");
}
