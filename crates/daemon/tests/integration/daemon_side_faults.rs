//! The side thread against the field's ordinary failures, with real processes on loopback:
//! a closed stderr, a closed stdout, a full log disk, a connection flood at the file-descriptor
//! limit, an oversized control-socket line, a control-socket path that is not a socket.

use crate::daemon_common;

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use daemon_common::{EXE, LONG_PUSH, Rig, RigOptions, u, write_scenario};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(120);

fn long_push_rig(dir: &Path, realtime_1ms: bool, edit: &dyn Fn(String) -> String) -> Rig {
    let scenario = write_scenario(dir, "long-push", LONG_PUSH);
    Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms,
        realtime_5ms: false,
        edit,
        emulator_toml: "",
        journal: None,
    })
}

/// Runs `EXE args` with stdout a pipe whose reader is already closed (so every write gets
/// EPIPE); returns (exit code, stderr). Bounded: killed after 60 s.
fn with_closed_stdout(args: &[&str], stdin: &str) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let mut child = Command::new(EXE)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    // The child may stop reading (and close stdin) as soon as its output fails.
    let _ = input.write_all(stdin.as_bytes());
    drop(input);
    exit_and_stderr(child)
}

/// Waits for `child` (killed after 60 s) and returns its exit code and its stderr (piped).
fn exit_and_stderr(mut child: std::process::Child) -> (Option<i32>, String) {
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status.code(), err)
}

fn log_file(status: &Value) -> PathBuf {
    PathBuf::from(
        status["log_files"][0]
            .as_str()
            .unwrap_or_else(|| panic!("no log file in {status}")),
    )
}

/// Issue 11, seen 3: with stderr a pipe whose reader has gone, a SIGHUP reload used to panic
/// the side thread (EPIPE in `eprintln!`). Now the message is dropped and counted, the daemon
/// keeps running, SIGTERM stops it with exit 0 and a complete log, and `replay` of that log
/// into a closed stdout exits 0 quietly.
#[test]
fn closed_stderr_then_sighup_and_sigterm() {
    let scenarios = tempfile::tempdir().unwrap();
    let mut rig = long_push_rig(scenarios.path(), false, &daemon_common::no_change);
    rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 200);
    drop(rig.daemon.stderr.take());
    rig.signal("HUP");
    let s = rig.wait_for("the reload's outcome", LONG, |s| {
        !s["last_reload"].is_null()
    });
    assert_eq!(s["last_reload"]["accepted"], true, "{s}");
    let cycles = u(&s["cycles"]);
    let s = rig.wait_for("cycling after the reload", LONG, |s| {
        u(&s["cycles"]) > cycles + 200
    });
    assert!(u(&s["diagnostics_dropped"]) >= 1, "{s}");
    let log = log_file(&s);
    rig.signal("TERM");
    let exit = rig.wait_exit(LONG);
    assert_eq!(exit.code(), Some(0), "{exit}");
    let (items, report) = telemetry::read_all(&log).unwrap();
    assert!(report.complete, "{report:?}");
    assert!(report.cycles > cycles, "{report:?}");
    assert!(!items.is_empty());

    let (code, err) = with_closed_stdout(&["replay", log.to_str().unwrap()], "");
    assert_eq!(code, Some(0), "replay: {err}");
    assert!(err.is_empty(), "replay: {err}");
}

/// Issue 11, seen 3: `dq-admittance status | head -1` panicked (exit 101). Every printing
/// command now exits 0 with nothing on stderr when stdout is closed.
#[test]
fn printing_commands_exit_quietly_on_a_closed_stdout() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = long_push_rig(scenarios.path(), false, &daemon_common::no_change);
    let socket = rig.socket.to_str().unwrap().to_owned();
    for args in [
        vec!["status", "--socket", &socket],
        vec!["status", "--socket", &socket, "--json"],
        vec!["clear-fault", "--socket", &socket],
    ] {
        let (code, err) = with_closed_stdout(&args, "");
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
    let config = rig.config_path.to_str().unwrap().to_owned();
    for args in [
        vec!["check-config", &config],
        vec!["check-config", &config, "--json"],
    ] {
        let (code, err) = with_closed_stdout(&args, "");
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// Unmounts (lazily) when dropped, so a failing test leaves no mount behind.
struct Mount(PathBuf);

impl Mount {
    /// A tmpfs of `size` (e.g. `"3m"`) at `at`, or why not.
    fn tmpfs(at: &Path, size: &str) -> Result<Self, String> {
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(at)
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if out.status.success() {
            Ok(Self(at.to_owned()))
        } else {
            Err(String::from_utf8_lossy(&out.stderr).trim().to_owned())
        }
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg("-l").arg(&self.0).status();
    }
}

/// Issue 11, seen 7: a full log disk was said once on stderr and status `log_error` stayed
/// null. Now status (JSON and human) shows it, it is logged once, the daemon keeps cycling,
/// SIGTERM exits 0 (docs/operations.md), and what reached the disk reads back.
#[test]
fn log_disk_full_is_in_status_and_control_goes_on() {
    let mnt_parent = tempfile::tempdir().unwrap();
    let mnt = mnt_parent.path().join("logs");
    std::fs::create_dir(&mnt).unwrap();
    // Declared before the rig: dropped after it, once the daemon is gone.
    let _mount = match Mount::tmpfs(&mnt, "3m") {
        Ok(m) => m,
        Err(why) => {
            println!("SKIPPED log_disk_full_is_in_status_and_control_goes_on: no tmpfs: {why}");
            return;
        }
    };
    let dir_line = format!("dir = \"{}\"", mnt.display());
    let edit = move |text: String| -> String {
        text.lines()
            .map(|l| {
                if l.starts_with("dir = ") {
                    dir_line.clone()
                } else {
                    l.to_owned()
                }
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let scenarios = tempfile::tempdir().unwrap();
    let mut rig = long_push_rig(scenarios.path(), false, &edit);
    let s = rig.wait_for("the log error", Duration::from_secs(300), |s| {
        !s["log_error"].is_null()
    });
    let error = s["log_error"].as_str().unwrap().to_owned();
    assert!(error.contains("logging stopped"), "{error}");
    let cycles = u(&s["cycles"]);
    rig.wait_for("cycling on without a log", LONG, |s| {
        u(&s["cycles"]) > cycles + 500
    });
    let out = Command::new(EXE)
        .args(["status", "--socket"])
        .arg(&rig.socket)
        .output()
        .unwrap();
    let human = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{human}");
    assert!(
        human.contains(&format!("log error:        {error}")),
        "{human}"
    );
    let log = log_file(&s);
    rig.signal("TERM");
    let exit = rig.wait_exit(LONG);
    let stderr = rig.daemon_stderr();
    assert_eq!(exit.code(), Some(0), "{exit}: {stderr}");
    // Warned once, when it happened (the exit's summary line is not a warning).
    let warnings = stderr
        .lines()
        .filter(|l| l.contains("warning:") && l.contains("logging stopped"))
        .count();
    assert_eq!(warnings, 1, "{stderr}");
    let (items, report) = telemetry::read_all(&log).unwrap();
    assert!(report.cycles > 100, "{report:?}");
    assert!(!items.is_empty());
}

fn status_field(status: &Value, key: &str) -> u64 {
    u(&status["control_socket"][key])
}

/// Issue 11, seen 5: with file descriptors exhausted, the accept loop spun on EMFILE (half a
/// CPU). Now a failed accept pauses (10-100 ms), so the failed accepts over the flood are at
/// most one per 10 ms of it (a spinning loop makes millions), the RT loop keeps cycling, and
/// once the flood is gone `status` answers again.
#[test]
fn fd_limit_in_a_connection_flood_does_not_spin() {
    use dq_admittance::side::control_socket::ACCEPT_BACKOFF_MIN as MIN_PAUSE;
    let scenarios = tempfile::tempdir().unwrap();
    let rig = long_push_rig(scenarios.path(), true, &daemon_common::no_change);
    let pid = rig.daemon.id();
    rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 500);
    let open = std::fs::read_dir(format!("/proc/{pid}/fd"))
        .unwrap()
        .count();
    let limit = open + 6;
    let ok = Command::new("prlimit")
        .arg(format!("--pid={pid}"))
        .arg(format!("--nofile={limit}:{limit}"))
        .status()
        .unwrap()
        .success();
    assert!(ok, "prlimit");
    let before = rig.status();
    assert_eq!(status_field(&before, "accept_errors"), 0, "{before}");
    // More than the limit leaves room for, fewer than the listen backlog (connect never waits).
    let flood_start = Instant::now();
    let flood: Vec<UnixStream> = (0..60)
        .map(|_| UnixStream::connect(&rig.socket).unwrap())
        .collect();
    std::thread::sleep(Duration::from_secs(1));
    drop(flood);
    // The status request itself holds one place.
    let after = rig.wait_for("status after the flood", LONG, |s| {
        status_field(s, "open") == 1
    });
    // Accepts can fail from the first connection to this answer, no longer.
    let window = flood_start.elapsed();
    println!(
        "control socket after the flood: {}",
        after["control_socket"]
    );
    let errors = status_field(&after, "accept_errors");
    let most = window.as_millis() / MIN_PAUSE.as_millis() + 1;
    assert!(
        (1..=most as u64).contains(&errors),
        "{errors} failed accepts in {window:?} (at most {most}): {after}"
    );
    // The RT loop went on (bounded by LONG only).
    let cycles = u(&after["cycles"]);
    rig.wait_for("cycling after the flood", LONG, |s| {
        u(&s["cycles"]) > cycles
    });
    assert!(after["fault"].is_null(), "{after}");
}

/// VmHWM (peak resident set) of `pid`, kB.
fn peak_rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap()
}

/// Issue 11, seen 5: one long line without a newline grew the daemon by its size (the 4096-byte
/// check ran after the whole line was read). Now at most the limit is buffered, the client
/// gets an error naming the limit, and the daemon goes on.
#[test]
fn ten_megabyte_line_is_refused_without_buffering_it() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = long_push_rig(scenarios.path(), false, &daemon_common::no_change);
    let pid = rig.daemon.id();
    rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 200);
    let peak_before = peak_rss_kb(pid);
    let stream = UnixStream::connect(&rig.socket).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut sender = stream.try_clone().unwrap();
    let writer = std::thread::spawn(move || {
        let chunk = vec![b'a'; 64 * 1024];
        let mut sent = 0usize;
        while sent < 10 << 20 {
            // The daemon closes early: EPIPE / ECONNRESET end the flood.
            if sender.write_all(&chunk).is_err() {
                break;
            }
            sent += chunk.len();
        }
        sent
    });
    let mut line = String::new();
    BufReader::new(&stream).read_line(&mut line).unwrap();
    let sent = writer.join().unwrap();
    let reply: Value = serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line:?}"));
    assert_eq!(reply["ok"], false, "{reply}");
    assert!(
        reply["error"].as_str().unwrap().contains("16384 bytes"),
        "{reply}"
    );
    let s = rig.status();
    assert_eq!(status_field(&s, "oversized"), 1, "{s}");
    let growth_kb = peak_rss_kb(pid).saturating_sub(peak_before);
    println!("peak RSS grew {growth_kb} kB over a {sent}-byte line");
    assert!(
        growth_kb < 4096,
        "peak RSS grew {growth_kb} kB for a {sent}-byte line"
    );
    let cycles = u(&s["cycles"]);
    rig.wait_for("cycling on", LONG, |s| u(&s["cycles"]) > cycles + 100);
}

/// Issue 11, seen 6: `control_socket.path` on an existing regular file deleted it. Now the
/// daemon refuses to start, naming the key, and the file (or directory) is left as it was.
#[test]
fn socket_path_on_a_regular_file_or_directory_refuses_to_start() {
    for make_dir in [false, true] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("control.sock");
        if make_dir {
            std::fs::create_dir(&path).unwrap();
        } else {
            std::fs::write(&path, "precious").unwrap();
        }
        let config = dir.path().join("dq-admittance.toml");
        std::fs::write(&config, daemon_common::config_text(dir.path())).unwrap();
        let child = Command::new(EXE)
            .arg("run")
            .arg("--config")
            .arg(&config)
            .args(["--fri-bind", "127.0.0.1:0"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (code, err) = exit_and_stderr(child);
        assert_eq!(code, Some(1), "{err}");
        let kind = if make_dir {
            "a directory"
        } else {
            "a regular file"
        };
        assert!(
            err.contains("control_socket.path") && err.contains(kind),
            "{err}"
        );
        if make_dir {
            assert!(path.is_dir());
        } else {
            assert_eq!(std::fs::read_to_string(&path).unwrap(), "precious");
        }
    }
}

/// Issue 11, seen 5: no connection cap and no idle timeout. Now a connection that sent a
/// request and then goes quiet is closed after 10 s (docs/operations.md); the cap, and the
/// 1 s a connection has for its first request, are in `daemon_untrusted`.
#[test]
fn idle_connections_are_closed_after_ten_seconds() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = long_push_rig(scenarios.path(), false, &daemon_common::no_change);
    let read_line = |stream: &mut BufReader<UnixStream>| -> Value {
        let mut line = String::new();
        stream.read_line(&mut line).unwrap();
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("{e}: {line:?}"))
    };
    let mut conns: Vec<BufReader<UnixStream>> = (0..16)
        .map(|_| {
            let mut c = UnixStream::connect(&rig.socket).unwrap();
            c.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
            writeln!(c, "{{\"cmd\":\"status\"}}").unwrap();
            BufReader::new(c)
        })
        .collect();
    for c in &mut conns {
        assert_eq!(read_line(c)["ok"], true);
    }
    let t0 = Instant::now();
    let closed: Vec<(Value, Duration)> = std::thread::scope(|scope| {
        let readers: Vec<_> = conns
            .iter_mut()
            .map(|c| scope.spawn(move || (read_line(c), t0.elapsed())))
            .collect();
        readers.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (reply, at) in &closed {
        assert!(
            reply["error"]
                .as_str()
                .is_some_and(|e| e.contains("no complete request for 10 s")),
            "{reply}"
        );
        assert!(
            *at >= Duration::from_millis(9500) && *at < Duration::from_secs(30),
            "closed after {at:?}"
        );
    }
    drop(conns);
    let s = rig.status();
    assert!(status_field(&s, "idle_closed") >= 16, "{s}");
}

/// Under systemd (`$JOURNAL_STREAM` naming stderr) each diagnostic line starts with its syslog
/// priority; otherwise it is a plain line naming the program and the level.
#[test]
fn journal_stream_gets_priority_prefixes() {
    use std::os::unix::fs::MetadataExt as _;
    let dir = tempfile::tempdir().unwrap();
    for journal in [true, false] {
        let path = dir.path().join(format!("stderr-{journal}"));
        let file = std::fs::File::create(&path).unwrap();
        let meta = file.metadata().unwrap();
        let ino = if journal { meta.ino() } else { meta.ino() + 1 };
        let status = Command::new(EXE)
            .args(["run", "--config"])
            .arg(dir.path().join("missing.toml"))
            .env("JOURNAL_STREAM", format!("{}:{ino}", meta.dev()))
            .stderr(file)
            .status()
            .unwrap();
        assert_eq!(status.code(), Some(2));
        let text = std::fs::read_to_string(&path).unwrap();
        let expected = if journal {
            "<3>"
        } else {
            "dq-admittance: error: "
        };
        assert!(text.starts_with(expected), "{text:?}");
        assert!(
            text.contains("missing.toml: cannot read the file"),
            "{text:?}"
        );
    }
}

/// Seen by the systemd smoke test: after an edit the daemon refused on reload (the old gains
/// kept, as it should), `dq-admittance status` refused too, because it validated the whole
/// file only to find the control socket. Now it needs only `control_socket.path`, and the
/// human status shows the state as a word, not as a JSON string.
#[test]
fn status_after_a_refused_edit_still_reaches_the_daemon() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = long_push_rig(scenarios.path(), false, &daemon_common::no_change);
    // Past the wait for the box (whose status line is a sentence, not a state word).
    rig.wait_for("commanding", LONG, |s| s["state"] == "commanding");
    let text = std::fs::read_to_string(&rig.config_path).unwrap();
    let bad = text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = -5.0",
    );
    assert_ne!(bad, text);
    rig.reload_with(&bad);
    rig.wait_for("the refused reload", LONG, |s| {
        s["last_reload"]["accepted"] == false
    });
    let out = Command::new(EXE)
        .args(["status", "--config"])
        .arg(&rig.config_path)
        .output()
        .unwrap();
    let human = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{human}{stderr}");
    let state = human.lines().find_map(|l| l.strip_prefix("state:"));
    assert!(
        state.is_some_and(|s| s.trim().chars().all(|c| c.is_ascii_lowercase() || c == '_')),
        "{human}"
    );
}
