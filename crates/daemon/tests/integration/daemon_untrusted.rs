//! The supervisor trusts no input, with the real daemon binary: a Net F/T web page that never
//! ends or dribbles, control-socket clients that send half a request and stall, and a tare
//! asked for before the sensor has sent anything.

use crate::daemon_common;

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::os::unix::net::UnixStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use daemon_common::{EXE, LONG_PUSH, u};
use serde_json::Value;

const LONG: Duration = Duration::from_secs(120);

/// `dq-admittance run` with the rig's config in `dir`, the box's web server at `http` and no
/// emulator (the daemon waits for the box); stderr into `dir/stderr.log`.
fn daemon_waiting_on(dir: &Path, http: SocketAddr) -> Child {
    let config = dir.join("dq-admittance.toml");
    std::fs::write(&config, daemon_common::config_text(dir)).unwrap();
    let stderr = std::fs::File::create(dir.join("stderr.log")).unwrap();
    Command::new(EXE)
        .arg("run")
        .arg("--config")
        .arg(&config)
        .args([
            "--fri-bind",
            "127.0.0.1:0",
            "--netft-http",
            &http.to_string(),
        ])
        .stderr(stderr)
        .spawn()
        .unwrap()
}

/// One request on the control socket at `socket`, or `None` (no daemon yet, no reply in 5 s).
fn request(socket: &Path, cmd: &str) -> Option<Value> {
    let mut stream = UnixStream::connect(socket).ok()?;
    stream.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    writeln!(stream, "{{\"cmd\":\"{cmd}\"}}").ok()?;
    let mut line = String::new();
    BufReader::new(stream).read_line(&mut line).ok()?;
    serde_json::from_str(&line).ok()
}

/// Polls `status` every 20 ms until `pred` holds; panics after `timeout`.
fn wait_status(
    socket: &Path,
    what: &str,
    timeout: Duration,
    pred: impl Fn(&Value) -> bool,
) -> Value {
    let t0 = Instant::now();
    loop {
        if let Some(s) = request(socket, "status").map(|r| r["status"].clone())
            && pred(&s)
        {
            return s;
        }
        assert!(t0.elapsed() < timeout, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `VmHWM` (peak resident set) and `VmRSS` of `pid`, kB.
fn memory_kb(pid: u32) -> (u64, u64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let field = |name: &str| {
        status
            .lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
            .unwrap()
    };
    (field("VmHWM:"), field("VmRSS:"))
}

/// A fake Net F/T web server on 127.0.0.1:0: serves an endless page (16 KiB writes until the
/// reader goes) until `dribble` is set, then a page that sends one byte every 200 ms.
struct BadBox {
    addr: SocketAddr,
    dribble: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    /// Bytes written to the endless pages, over all connections.
    sent: Arc<AtomicU64>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl BadBox {
    fn start() -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        listener.set_nonblocking(true).unwrap();
        let (dribble, stop, sent) = (
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicBool::new(false)),
            Arc::new(AtomicU64::new(0)),
        );
        let (d, s, n) = (dribble.clone(), stop.clone(), sent.clone());
        let thread = std::thread::spawn(move || {
            let t0 = Instant::now();
            // Bounded: until stopped, or 300 s.
            while !s.load(Ordering::Relaxed) && t0.elapsed() < Duration::from_secs(300) {
                match listener.accept() {
                    Ok((stream, _)) => Self::serve(stream, d.load(Ordering::Relaxed), &s, &n),
                    Err(_) => std::thread::sleep(Duration::from_millis(10)),
                }
            }
        });
        Self {
            addr,
            dribble,
            stop,
            sent,
            thread: Some(thread),
        }
    }

    fn serve(mut stream: TcpStream, dribble: bool, stop: &AtomicBool, sent: &AtomicU64) {
        stream.set_nonblocking(false).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut head = [0u8; 1024];
        let _ = stream.read(&mut head);
        if stream.write_all(b"HTTP/1.0 200 OK\r\n\r\n<netft>").is_err() {
            return;
        }
        if dribble {
            // Bounded: 100 bytes (20 s), or until the reader has gone.
            for _ in 0..100 {
                std::thread::sleep(Duration::from_millis(200));
                if stop.load(Ordering::Relaxed) || stream.write_all(b" ").is_err() {
                    return;
                }
            }
            return;
        }
        let chunk = [b'a'; 16 * 1024];
        // Bounded: 400 MB a page, or until the reader has gone.
        for _ in 0..(400 << 20) / chunk.len() {
            if stop.load(Ordering::Relaxed) || stream.write_all(&chunk).is_err() {
                return;
            }
            sent.fetch_add(chunk.len() as u64, Ordering::Relaxed);
        }
    }
}

impl Drop for BadBox {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Kills the child if the test fails before it stopped it.
struct Killed(Child);

impl Drop for Killed {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
        }
        let _ = self.0.wait();
    }
}

/// Issue "the supervisor trusts no input", 7: a 400 MB netftapi2.xml grew the daemon to 410 MB
/// before it was refused, and a page dribbling a byte at a time kept it `waiting` with no
/// error. Now the response is refused past 64 KiB and the whole read past 5 s, status and the
/// journal say which, memory stays small, and the daemon keeps retrying.
#[test]
fn an_endless_then_a_dribbling_calibration_page_is_refused_within_its_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let bad = BadBox::start();
    let socket = dir.path().join("control.sock");
    let mut daemon = Killed(daemon_waiting_on(dir.path(), bad.addr));
    let pid = daemon.0.id();
    let huge = format!("netftapi2.xml from {} is larger than 65536 bytes", bad.addr);
    let s = wait_status(&socket, "three refused endless pages", LONG, |s| {
        u(&s["waiting"]["attempts"]) >= 3
            && s["waiting"]["last_error"]
                .as_str()
                .is_some_and(|e| e.contains(&huge))
    });
    assert_eq!(s["state"], "waiting", "{s}");
    let (peak_kb, rss_kb) = memory_kb(pid);
    let sent = bad.sent.load(Ordering::Relaxed);
    println!(
        "after {} endless pages ({sent} bytes written to the daemon's socket): VmHWM {peak_kb} kB, VmRSS {rss_kb} kB",
        u(&s["waiting"]["attempts"])
    );
    assert!(peak_kb < 100 * 1024, "VmHWM {peak_kb} kB");

    bad.dribble.store(true, Ordering::Relaxed);
    let t0 = Instant::now();
    let late = format!(
        "netftapi2.xml from {} did not arrive within 5 s (",
        bad.addr
    );
    let s = wait_status(&socket, "a refused dribbling page", LONG, |s| {
        s["waiting"]["last_error"]
            .as_str()
            .is_some_and(|e| e.contains(&late))
    });
    // At most one backoff (5 s) and one deadline (5 s) after the switch, with slack.
    println!("dribbling page refused {:?} after the switch", t0.elapsed());
    assert!(t0.elapsed() < Duration::from_secs(30), "{:?}", t0.elapsed());
    assert_eq!(s["state"], "waiting", "{s}");
    let human = Command::new(EXE)
        .args(["status", "--socket"])
        .arg(&socket)
        .output()
        .unwrap();
    let human = String::from_utf8_lossy(&human.stdout);
    assert!(human.contains(&late), "{human}");
    let (peak_kb, _) = memory_kb(pid);
    assert!(peak_kb < 100 * 1024, "VmHWM {peak_kb} kB");

    let ok = Command::new("kill")
        .args(["-TERM", &pid.to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let t0 = Instant::now();
    let exit = loop {
        if let Some(e) = daemon.0.try_wait().unwrap() {
            break e;
        }
        assert!(t0.elapsed() < LONG, "daemon did not exit");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(exit.success(), "{exit}");
    let stderr = std::fs::read_to_string(dir.path().join("stderr.log")).unwrap();
    let warned = |what: &str| {
        stderr
            .lines()
            .filter(|l| l.contains("warning:") && l.contains(what))
            .count()
    };
    // Each reason warned of once (the retries within a minute are not repeated).
    assert_eq!(warned(&huge), 1, "{stderr}");
    assert!(warned(&late) >= 1, "{stderr}");
}

/// Spawns `dq-admittance ARGS --socket SOCKET`; returns its exit status and stdout.
fn cli(socket: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(EXE)
        .args(args)
        .arg("--socket")
        .arg(socket)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Connections that each sent half a request (`{"cmd":"sta`) and stall.
fn stallers(socket: &Path, n: usize) -> Vec<UnixStream> {
    (0..n)
        .map(|_| {
            let mut c = UnixStream::connect(socket).unwrap();
            c.write_all(b"{\"cmd\":\"sta").unwrap();
            c
        })
        .collect()
}

/// `dq-admittance ARGS` until it succeeds, at most `within` (each try is one CLI run).
fn cli_within(socket: &Path, args: &[&str], within: Duration) -> (String, Duration, u32) {
    let t0 = Instant::now();
    let mut tries = 0;
    loop {
        tries += 1;
        let (ok, out, err) = cli(socket, args);
        if ok {
            return (out, t0.elapsed(), tries);
        }
        assert!(
            t0.elapsed() < within,
            "{args:?} failed for {:?} ({tries} tries): {out}{err}",
            t0.elapsed()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Issue "the supervisor trusts no input", 8: 16 connections that each send half a request
/// and stall took every place for 10 s, and `status`, `tare`, `clear-fault` were refused. Now
/// a new connection takes the place of the oldest stalled one, stalled ones are closed 1 s
/// after connecting, and status counts both.
#[test]
fn stalled_clients_do_not_lock_the_operator_out() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = daemon_common::start_long_push(scenarios.path());
    rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 200);
    let socket = rig.socket.clone();
    let held = stallers(&socket, 20);
    let (out, took, tries) = cli_within(&socket, &["status"], Duration::from_secs(5));
    println!("status through 20 stalled connections: {took:?}, {tries} tries");
    assert!(out.contains("state:"), "{out}");
    let (out, took, tries) = cli_within(&socket, &["clear-fault"], Duration::from_secs(5));
    println!("clear-fault through 20 stalled connections: {took:?}, {tries} tries");
    assert!(out.contains("fault"), "{out}");
    // Again while every place is freshly stalled.
    let again = stallers(&socket, 20);
    let (_, took, _) = cli_within(&socket, &["tare"], Duration::from_secs(5));
    println!("tare through 20 more: {took:?}");
    // Each stalled connection is told why it was closed: evicted, or stalled for 1 s.
    let t0 = Instant::now();
    let mut closed = 0;
    for mut c in held.into_iter().chain(again) {
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut line = String::new();
        let _ = BufReader::new(&mut c).read_line(&mut line);
        if line.contains("took this one's place") || line.contains("within 1 s of connecting") {
            closed += 1;
        }
    }
    assert_eq!(closed, 40, "closed with a reason");
    assert!(t0.elapsed() < Duration::from_secs(10), "{:?}", t0.elapsed());
    let s = rig.status();
    let sock = &s["control_socket"];
    println!("control socket: {sock}");
    assert_eq!(u(&sock["stalled"]) + u(&sock["evicted"]), 40, "{sock}");
    assert!(u(&sock["evicted"]) >= 1, "{sock}");
    let human = rig.human_status();
    let line = human
        .lines()
        .find(|l| l.starts_with("control socket:"))
        .unwrap();
    assert!(
        line.contains(&format!("{} stalled", u(&sock["stalled"])))
            && line.contains(&format!("{} evicted", u(&sock["evicted"]))),
        "{line}"
    );
}

/// Connections that did send a request keep their place (the 10 s idle timeout): with every
/// place so held, one more is refused; a silent one is closed after 1 s.
#[test]
fn served_connections_keep_their_place_and_silent_ones_are_closed_after_a_second() {
    use dq_admittance::side::control_socket::{MAX_CONNECTIONS, OPERATOR_PLACES};
    let scenarios = tempfile::tempdir().unwrap();
    let rig = daemon_common::start_long_push(scenarios.path());
    rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 200);
    // The test runs as the daemon's user: its connections may use the operator's places.
    let places = (MAX_CONNECTIONS + OPERATOR_PLACES) as usize;
    let served: Vec<BufReader<UnixStream>> = (0..places)
        .map(|_| {
            let mut c = UnixStream::connect(&rig.socket).unwrap();
            c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            writeln!(c, "{{\"cmd\":\"status\"}}").unwrap();
            let mut r = BufReader::new(c);
            let mut line = String::new();
            r.read_line(&mut line).unwrap();
            assert!(line.contains("\"ok\":true"), "{line}");
            r
        })
        .collect();
    let mut one_more = UnixStream::connect(&rig.socket).unwrap();
    one_more
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut line = String::new();
    BufReader::new(&mut one_more).read_line(&mut line).unwrap();
    assert!(line.contains("too many connections (at most 16)"), "{line}");
    drop(served);
    // The daemon frees the places as it sees the connections close (a status request, which
    // takes a place itself, gets through once it has).
    // (A refused request's reply has no status: it must not read as 0 open.)
    rig.wait_for("the places freed", LONG, |s| {
        s["control_socket"]["open"].as_u64().is_some_and(|n| n <= 1)
    });
    // A silent one: closed 1 s after connecting (not 10 s).
    let t0 = Instant::now();
    let mut silent = UnixStream::connect(&rig.socket).unwrap();
    silent
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut line = String::new();
    BufReader::new(&mut silent).read_line(&mut line).unwrap();
    let took = t0.elapsed();
    assert!(line.contains("within 1 s of connecting"), "{line}");
    assert!(
        took >= Duration::from_millis(900) && took < Duration::from_secs(5),
        "{took:?}"
    );
    let s = rig.status();
    assert!(u(&s["control_socket"]["refused"]) >= 1, "{s}");
    assert!(u(&s["control_socket"]["operator_places"]) >= 1, "{s}");
}

/// Issue "the supervisor trusts no input", 10c: `tare` was accepted before any sensor record
/// had arrived. Now it is refused with the reason while the box is still booting (the
/// emulator's box ignores start requests for 600 s), and the daemon goes on.
#[test]
fn a_tare_before_any_sensor_record_is_refused() {
    let text = format!("{LONG_PUSH}[faults]\nsensor_boot_s = 600.0\n");
    let (rig, _dir) = crate::daemon_liveness::rig("booting-box", &text, 2000.0, false);
    rig.wait_for("the sensor link waiting", LONG, |s| {
        s["sensor"]["state"] == "waiting" && u(&s["sensor"]["start_requests"]) >= 2
    });
    let (ok, out, err) = cli(&rig.socket, &["tare"]);
    assert!(!ok, "{out}{err}");
    assert!(
        err.contains("no sensor record yet: tare needs the sensor streaming"),
        "{err}"
    );
    let reply = rig.request("tare").unwrap();
    assert_eq!(reply["ok"], false, "{reply}");
    let s = rig.status();
    assert_eq!(u(&s["tares"]), 0, "{s}");
}
