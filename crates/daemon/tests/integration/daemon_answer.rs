//! `realtime.answer = "ahead"` with real processes: the daemon against fri-emulator in
//! lockstep over loopback, a reload and a tare (both drop the prepared command, so the cycles
//! after them answer as on arrival), then `replay --verify` reproduces the log bit for bit.

use crate::daemon_common;

use std::path::PathBuf;
use std::time::Duration;

use daemon_common::{Rig, RigOptions, u};

const LONG: Duration = Duration::from_secs(900);

fn ahead(text: String) -> String {
    let edited = text.replace("\nanswer = \"on_arrival\"\n", "\nanswer = \"ahead\"\n");
    assert_ne!(edited, text, "the shipped file sets realtime.answer");
    edited
}

#[test]
fn an_ahead_session_replays_bit_exact() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: None,
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &ahead,
        emulator_toml: "",
        journal: None,
    });
    rig.wait_for("command mode", LONG, |s| u(&s["command_cycles"]) > 300);
    let text = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 120.0",
    );
    rig.reload_with(&text);
    rig.wait_for("reload", LONG, |s| u(&s["gain_updates"]) == 1);
    let reply = rig.request("tare").expect("tare reply");
    assert_eq!(reply["ok"], true, "{reply}");
    let after = u(&rig.status()["command_cycles"]) + 300;
    let status = rig.wait_for("a while after", LONG, |s| u(&s["command_cycles"]) > after);
    assert_eq!(status["answer"], "ahead", "{status}");
    assert_eq!(u(&status["faults_total"]), 0, "{status}");
    // Only the first command-mode cycle, the two after the reload and the tare, and any
    // measurement lost in transit are answered on arrival.
    let lost = u(&status["lost_measurements"]);
    assert!(
        u(&status["answered_ahead"]) + 3 + lost >= u(&status["command_cycles"]),
        "{status}"
    );
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(120)).success());

    let mut files: Vec<PathBuf> = std::fs::read_dir(rig.dir.path().join("logs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(!files.is_empty());
    daemon_common::assert_replays_bit_exact(&files[0]);
}
