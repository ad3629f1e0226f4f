//! `dq-lab demo` prints the live view's address (port 0: the one the OS picked) and serves the
//! session's topics there, as a Foxglove app sees them.

#[path = "../../../daemon/tests/daemon_common/foxglove_client.rs"]
mod foxglove_client;

use std::io::{BufRead as _, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use foxglove_client::{FoxgloveClient, addr_of};
use telemetry::messages::{decode_controller_state, decode_string};
use telemetry::schemas::{self, CHANNELS};

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

#[test]
fn demo_prints_the_live_address_and_serves_the_topics() {
    let logs = tempfile::tempdir().unwrap();
    let mut child = Command::new(BIN)
        .args([
            "demo",
            "--lockstep",
            "--seconds",
            "600",
            "--live",
            "127.0.0.1:0",
            "--stream",
            "127.0.0.1:0",
        ])
        .arg("--log-dir")
        .arg(logs.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let line = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("a first line from the demo");
    let url = line
        .strip_prefix("live view: ")
        .and_then(|l| l.strip_suffix(" (Foxglove: Open connection)"))
        .unwrap_or_else(|| panic!("not the live view's line: {line:?}"));
    let addr = addr_of(url);
    assert!(addr.ip().is_loopback() && addr.port() != 0, "{line}");
    let mut client = FoxgloveClient::connect(addr, CHANNELS.len());
    client.subscribe(&[
        schemas::TOPIC_CONTROLLER_STATE,
        schemas::TOPIC_ROBOT_DESCRIPTION,
    ]);
    let (mut state, mut urdf) = (None, None);
    for _ in 0..400 {
        let Some(d) = client.next_data(Duration::from_secs(1)) else {
            continue;
        };
        match d.subscription {
            1 => state = Some(decode_controller_state(&d.payload).unwrap()),
            2 => urdf = Some(decode_string(&d.payload).unwrap()),
            _ => {}
        }
        if state.is_some() && urdf.is_some() {
            break;
        }
    }
    let state = state.expect("a controller state");
    assert!(state.stamp_ns > 0);
    assert!(urdf.expect("the robot description").contains("<robot"));
    // SIGINT: the daemon in the demo stops in order, the demo ends and says what it served.
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let mut summary = Vec::new();
    while let Ok(line) = rx.recv_timeout(Duration::from_secs(60)) {
        summary.push(line);
    }
    let status = child.wait().unwrap();
    assert!(status.success(), "{status}: {summary:?}");
    assert!(
        summary
            .iter()
            .any(|l| l.starts_with("live view:") && l.contains("1 connections")),
        "{summary:?}"
    );
}
