//! The session log as standard tools see it: a daemon session over loopback (with a reload)
//! and the committed fixture are in log-time order across channels (the rule of `mcap doctor
//! --strict-message-order`, as `telemetry::check_order` applies it), publish no pose with an
//! invalid quaternion, and record the configuration in force.

use crate::daemon_common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use daemon_common::{Rig, RigOptions, no_change, u};
use telemetry::schemas;

const LONG: Duration = Duration::from_secs(900);
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/lockstep-push-release-1s.mcap"
);

fn log_files(dir: &Path) -> Vec<PathBuf> {
    telemetry::naming::list_log_files(dir).unwrap()
}

fn assert_in_order(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let report = telemetry::check_order(&bytes);
    assert!(
        report.is_clean(),
        "{}: {} problems, first: {:#?}",
        path.display(),
        report.problem_count,
        report.problems
    );
    assert!(report.statistics_checked, "{}: {report:?}", path.display());
    assert!(report.messages > 100, "{report:?}");
}

/// The last `n` little-endian `f64`s of a CDR message (a `PoseStamped` ends with its
/// orientation `x y z w`).
fn trailing_f64s(data: &[u8], n: usize) -> Vec<f64> {
    data[data.len() - 8 * n..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

#[test]
fn the_committed_fixture_is_in_log_time_order() {
    assert_in_order(Path::new(FIXTURE));
}

#[test]
fn a_session_log_is_in_order_with_set_poses_only_and_the_config_in_force() {
    let mut rig = Rig::start(RigOptions {
        scenario: "push-release",
        duration_s: None,
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: None,
    });
    rig.wait_for("command mode", LONG, |s| u(&s["command_cycles"]) > 300);
    let status = rig.status();
    let fri_bound = status["fri_bind"].as_str().unwrap().to_owned();
    // A reload: its event (stamped by the side thread) and config snapshot join the order.
    let text = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 120.0",
    );
    rig.reload_with(&text);
    rig.wait_for("reload", LONG, |s| u(&s["gain_updates"]) == 1);
    let after = u(&rig.status()["command_cycles"]) + 200;
    rig.wait_for("a while after", LONG, |s| u(&s["command_cycles"]) > after);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(120)).success());

    let files = log_files(&rig.dir.path().join("logs"));
    assert!(!files.is_empty());
    let mut poses = 0;
    let mut tf_sizes = std::collections::BTreeSet::new();
    let mut configs = Vec::new();
    for path in &files {
        assert_in_order(path);
        let bytes = std::fs::read(path).unwrap();
        for msg in mcap::MessageStream::new(&bytes).unwrap() {
            let msg = msg.unwrap();
            let topic = msg.channel.topic.as_str();
            if topic.starts_with("/lwr/pose/") {
                let q = trailing_f64s(&msg.data, 4);
                let norm: f64 = q.iter().map(|v| v * v).sum();
                assert!((norm - 1.0).abs() < 1e-6, "{topic}: quaternion {q:?}");
                poses += 1;
            } else if topic == schemas::TOPIC_TF {
                // CDR header (4 bytes), then the number of transforms.
                let n = u32::from_le_bytes(msg.data[4..8].try_into().unwrap());
                tf_sizes.insert(n);
            } else if topic == schemas::TOPIC_CONFIG {
                configs.push(telemetry::messages::decode_string(&msg.data).unwrap());
            }
        }
    }
    assert!(poses > 100, "{poses} pose messages");
    // Links only before command mode; with the reference and desired frames after.
    assert_eq!(tf_sizes.into_iter().collect::<Vec<_>>(), [7, 9]);

    // The config in force: the file's text with the command-line overrides written in, the
    // FRI address as bound; a replay can read it.
    assert!(configs.len() >= 2, "{} snapshots", configs.len());
    for logged in [&configs[0], configs.last().unwrap()] {
        let table: toml::Table = logged.parse().unwrap();
        let network = table["network"].as_table().unwrap();
        assert_eq!(network["fri_bind"].as_str(), Some(fri_bound.as_str()));
        // `--robot-address` names the emulator's address, port included.
        let robot = network["robot_address"].as_str().unwrap();
        assert!(robot.starts_with("127.0.0.1:"), "{robot}");
        // The file says 192.168.1.1; `--netft` points at the emulator.
        let sensor = network["sensor_address"].as_str().unwrap();
        assert!(sensor.starts_with("127.0.0.1:"), "{sensor}");
        // Comments are kept.
        assert!(logged.contains("\n# "), "{logged}");
    }
    assert!(
        configs
            .last()
            .unwrap()
            .contains("stiffness_translation = 120.0")
    );
    daemon_common::assert_replays_bit_exact(&files[0]);
}
