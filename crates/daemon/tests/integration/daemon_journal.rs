//! Under systemd the daemon's diagnostics are native journal entries with their priority and
//! fields: a real daemon against the emulator, its entries received on a datagram socket that
//! stands in for journald's and parsed by the protocol's wire format.

use crate::daemon_common;

use std::os::unix::net::UnixDatagram;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use daemon_common::{Rig, RigOptions, no_change, u, write_scenario};

const LONG: Duration = Duration::from_secs(120);

/// A shove beyond the wrench limit (the shipped 80 N) at 1 s (a `force` fault), then nothing for a long time.
const SHOVE: &str =
    "name = \"shove\"\n[[world.wrench]]\nstart_s = 1.0\nend_s = 1.5\nforce_n = [150.0, 0.0, 0.0]\n";

type Entry = Vec<(String, String)>;

fn field<'a>(entry: &'a Entry, name: &str) -> Option<&'a str> {
    entry
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
}

fn priority(entry: &Entry) -> u8 {
    field(entry, "PRIORITY")
        .and_then(|p| p.parse().ok())
        .unwrap_or(u8::MAX)
}

/// Receives entries until `stop` (the socket's queue is short: it must be read as they come).
fn receive(socket: UnixDatagram, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Vec<Entry>> {
    socket
        .set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    std::thread::spawn(move || {
        let mut entries = Vec::new();
        let mut buf = vec![0u8; 1 << 16];
        // Bounded: the test stops it, and at most 10 minutes in any case.
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(600) {
            match socket.recv(&mut buf) {
                Ok(n) => entries.push(diag::journal::parse_entry(&buf[..n]).unwrap()),
                Err(_) if stop.load(Ordering::Relaxed) => break,
                Err(_) => {}
            }
        }
        entries
    })
}

#[test]
fn faults_reach_the_journal_as_errors_with_their_fields_and_routine_is_below_warning() {
    let journal_dir = tempfile::tempdir().unwrap();
    let socket_path = journal_dir.path().join("socket");
    let server = UnixDatagram::bind(&socket_path).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let reader = receive(server, stop.clone());

    let scenario = write_scenario(journal_dir.path(), "shove", SHOVE);
    let mut rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        // Paced in real time: a lockstep emulator would run through its 2000 s while the test
        // waits on a busy machine, and commands (the clear) act only while cycles run.
        realtime_1ms: true,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: Some(&socket_path),
    });
    let s = rig.wait_for("the force fault", LONG, |s| {
        s["fault"]["kind"].as_str() == Some("force")
    });
    let fault_cycle = u(&s["fault"]["cycle"]);
    let edited = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 60.0",
    );
    assert_ne!(edited, rig.config_text, "the shipped stiffness changed");
    rig.reload_with(&edited);
    rig.wait_for("the reload", LONG, |s| {
        s["last_reload"]["accepted"].as_bool() == Some(true)
    });
    // A clear while the shove goes on would fault again at once.
    rig.wait_for("the shove to end", LONG, |s| {
        s["force_n"]
            .as_array()
            .is_some_and(|f| f.iter().all(|v| v.as_f64().is_some_and(|v| v.abs() < 1.0)))
    });
    rig.request("clear-fault").expect("clear-fault answered");
    rig.wait_for("the clear", LONG, |s| s["fault"].is_null());
    rig.signal("TERM");
    assert!(rig.wait_exit(LONG).success());
    stop.store(true, Ordering::Relaxed);
    let entries = reader.join().unwrap();

    let fault = entries
        .iter()
        .find(|e| field(e, "FAULT_KIND") == Some("force") && priority(e) == 3)
        .unwrap_or_else(|| panic!("no fault entry: {entries:?}"));
    assert_eq!(field(fault, "SYSLOG_IDENTIFIER"), Some("dq-admittance"));
    assert_eq!(
        field(fault, "CYCLE"),
        Some(fault_cycle.to_string().as_str())
    );
    assert!(
        field(fault, "MESSAGE")
            .unwrap()
            .starts_with("FAULT force at cycle")
    );
    let notice = |prefix: &str| {
        entries
            .iter()
            .find(|e| field(e, "MESSAGE").is_some_and(|m| m.starts_with(prefix)))
            .map(priority)
    };
    assert_eq!(notice("reload:"), Some(5), "{entries:?}");
    assert_eq!(notice("fault force cleared"), Some(5), "{entries:?}");
    assert_eq!(
        notice("controller monitor -> commanding"),
        Some(5),
        "{entries:?}"
    );
    assert_eq!(notice("running"), Some(6), "{entries:?}");
    // `journalctl -p warning` lists the fault; of the rest, only a machine without real-time
    // scheduling adds its warning, and a busy one may pause the lockstep emulator for longer
    // than the 5 sample times after which a robot is reported silent, or the daemon itself
    // for 100 ms or more (real warnings both).
    for e in entries.iter().filter(|e| priority(e) <= 4) {
        let m = field(e, "MESSAGE").unwrap_or_default();
        assert!(
            field(e, "FAULT_KIND").is_some()
                || m.starts_with("real time not available")
                || m.starts_with("robot silent")
                || m.starts_with("RT thread stalled"),
            "a warning that is not a fault: {e:?}"
        );
    }
    // Nothing fell back to the stream.
    assert!(!rig.daemon_stderr().contains("FAULT"));
}
