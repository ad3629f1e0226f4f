//! The supervisor trusts no FRI input, with the real daemon binary in real time against
//! fri-emulator through a man-in-the-middle on loopback UDP: the proxy forwards the
//! emulator's measurements to the daemon and its answers back, and on demand corrupts a
//! joint, rewrites the announced sample time, stops forwarding (a dead KRC) or lets a second
//! sender in. The daemon is also stopped with SIGSTOP to see that it notices its own stall.

use crate::daemon_common;

use std::net::{SocketAddr, UdpSocket};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use daemon_common::{EXE, LONG_PUSH, Rig, f, start_emulator, u, write_scenario};
use fri::Measurement;
use serde_json::Value;

const LONG: Duration = Duration::from_secs(120);
/// The proxy gives up after this long whatever the test does (every loop is bounded).
const PROXY_LIFETIME: Duration = Duration::from_secs(300);

/// One real-time rig of these tests at a time: each is an emulator cycling at 2.5-5 ms, a
/// daemon and a proxy, and side by side on 2 cores they would load the machine for the
/// suite's other timing-sensitive tests.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// What the proxy does to the measurements it forwards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Mode {
    /// Forward unchanged.
    Pass,
    /// Add `rad` to measured joint `joint` of every measurement.
    Offset { joint: usize, rad: f32 },
    /// Set measured joint `joint` to `value` in the next measurement only.
    Once { joint: usize, value: f32 },
    /// Write `intf.desiredMsrSampleTime = s` into every measurement.
    Announce { s: f32 },
    /// Forward nothing: the KRC is dead to the daemon.
    Drop,
}

pub(crate) struct Proxy {
    addr: SocketAddr,
    mode: Arc<Mutex<Mode>>,
    daemon: Arc<Mutex<Option<SocketAddr>>>,
    /// A copy of the last measurement forwarded (for the intruder).
    last: Arc<Mutex<Option<Measurement>>>,
    forwarded: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    /// Held for the test's life ([`ONE_AT_A_TIME`]; a panicked test's is taken over).
    _turn: std::sync::MutexGuard<'static, ()>,
}

impl Proxy {
    /// A proxy on 127.0.0.1 (port 0) in front of the emulator's FRI socket `krc`, holding
    /// the test's `turn`.
    fn start(krc: SocketAddr, turn: std::sync::MutexGuard<'static, ()>) -> Proxy {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(5)))
            .unwrap();
        let addr = socket.local_addr().unwrap();
        let mode = Arc::new(Mutex::new(Mode::Pass));
        let daemon = Arc::new(Mutex::new(None::<SocketAddr>));
        let last = Arc::new(Mutex::new(None));
        let forwarded = Arc::new(AtomicU64::new(0));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = std::thread::spawn({
            let (mode, daemon, last) = (mode.clone(), daemon.clone(), last.clone());
            let (forwarded, stop) = (forwarded.clone(), stop.clone());
            move || {
                let t0 = Instant::now();
                let mut buf = [0u8; 2048];
                let mut out = [0u8; 2048];
                while !stop.load(Ordering::Relaxed) && t0.elapsed() < PROXY_LIFETIME {
                    let Ok((n, from)) = socket.recv_from(&mut buf) else {
                        continue;
                    };
                    if from != krc {
                        // The daemon's answer: back to the KRC.
                        let _ = socket.send_to(&buf[..n], krc);
                        continue;
                    }
                    let Some(to) = *daemon.lock().unwrap() else {
                        continue;
                    };
                    let Ok(mut msr) = Measurement::parse(&buf[..n]) else {
                        continue;
                    };
                    let current = *mode.lock().unwrap();
                    match current {
                        Mode::Pass => {}
                        Mode::Offset { joint, rad } => msr.data.msr_jnt_pos[joint] += rad,
                        Mode::Once { joint, value } => {
                            msr.data.msr_jnt_pos[joint] = value;
                            *mode.lock().unwrap() = Mode::Pass;
                        }
                        Mode::Announce { s } => msr.intf.desired_msr_sample_time = s,
                        Mode::Drop => continue,
                    }
                    let n = msr.emit(&mut out).unwrap();
                    let _ = socket.send_to(&out[..n], to);
                    *last.lock().unwrap() = Some(msr);
                    forwarded.fetch_add(1, Ordering::Relaxed);
                }
            }
        });
        Proxy {
            addr,
            mode,
            daemon,
            last,
            forwarded,
            stop,
            thread: Some(thread),
            _turn: turn,
        }
    }

    fn set(&self, mode: Mode) {
        *self.mode.lock().unwrap() = mode;
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The emulator in real time at `emulator_dt` (s) under a long push, the daemon (`run`,
/// stderr to a file) accepting the robot at `robot_address` (`None`: the proxy's address),
/// and the proxy between them, in `mode` from the first measurement; `env` for the daemon.
pub(crate) fn start_with(
    mode: Mode,
    emulator_dt: f64,
    robot_address: Option<&str>,
    env: &[(&str, String)],
) -> (Rig, Proxy) {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write_scenario(dir.path(), "long-push", LONG_PUSH);
    let mut args: Vec<String> = vec!["--scenario".into(), scenario];
    for flag in [
        "--fri-bind",
        "--netft-bind",
        "--http-bind",
        "--netft-tcp-bind",
    ] {
        args.extend([flag.into(), "127.0.0.1:0".into()]);
    }
    args.extend(["--quiet".into(), "--duration".into(), "2000".into()]);
    args.extend(["--sample-time".into(), emulator_dt.to_string()]);
    let turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (emulator, bound) = start_emulator(&args);
    let proxy = Proxy::start(bound.fri, turn);
    proxy.set(mode);
    let text = daemon_common::config_text(dir.path());
    let config_path = dir.path().join("dq-admittance.toml");
    std::fs::write(&config_path, &text).unwrap();
    let robot = robot_address.map_or(proxy.addr.to_string(), str::to_owned);
    let stderr = std::fs::File::create(dir.path().join("stderr.log")).unwrap();
    let mut command = Command::new(EXE);
    command
        .envs(env.iter().map(|(k, v)| (k, v)))
        .stdout(Stdio::null())
        .stderr(stderr);
    let daemon = daemon_common::run_args(
        &mut command,
        &config_path,
        bound.netft,
        bound.http,
        &robot,
        "auto",
    )
    .spawn()
    .unwrap();
    let socket = dir.path().join("control.sock");
    let mut rig = Rig {
        emulator,
        daemon,
        dir,
        socket,
        config_path,
        config_text: text,
    };
    *proxy.daemon.lock().unwrap() = Some(rig.daemon_fri_bind());
    rig.emulator.connect(proxy.addr);
    (rig, proxy)
}

fn start_in(mode: Mode, emulator_dt: f64, robot_address: Option<&str>) -> (Rig, Proxy) {
    start_with(mode, emulator_dt, robot_address, &[])
}

pub(crate) fn start(emulator_dt: f64, robot_address: Option<&str>) -> (Rig, Proxy) {
    start_in(Mode::Pass, emulator_dt, robot_address)
}

pub(crate) fn commanding(rig: &Rig) -> Value {
    rig.wait_for("command mode with the push on", LONG, |s| {
        s["state"] == "commanding" && u(&s["command_cycles"]) > 400
    })
}

fn fault_kind(s: &Value) -> &str {
    s["fault"]["kind"].as_str().unwrap_or("none")
}

fn stderr_of(rig: &mut Rig) -> String {
    rig.daemon_stderr()
}

#[test]
fn a_joint_off_by_1_rad_or_at_1e30_faults_named_with_the_joint_and_holds() {
    let (mut rig, proxy) = start(0.005, None);
    let before = commanding(&rig);
    let step_before = f(&before["max_command_step_rad"]);
    proxy.set(Mode::Offset { joint: 3, rad: 1.0 });
    let faulted = rig.wait_for("a measured-joint fault", LONG, |s| s["state"] == "fault");
    let kind = fault_kind(&faulted);
    assert!(
        kind == "measured_velocity" || kind == "measured_tracking",
        "{faulted}"
    );
    eprintln!("1 rad on joint 3: fault {}", faulted["fault"]);
    assert_eq!(faulted["fault"]["joint"], 3, "{faulted}");
    assert!(
        f(&faulted["fault"]["value"]) > f(&faulted["fault"]["limit"]),
        "{faulted}"
    );
    // Held, not driven towards the corrupt value: no command step beyond what the push
    // already made (the limit per 5 ms cycle at 0.2 rad/s is 1 mrad).
    let later = rig.wait_for("the hold", LONG, |s| {
        u(&s["cycles"]) > u(&faulted["cycles"]) + 200
    });
    assert!(
        f(&later["max_command_step_rad"]) <= step_before.max(0.0011),
        "{later}"
    );
    assert_eq!(later["state"], "fault", "{later}");
    let stderr = stderr_of(&mut rig);
    let line = stderr
        .lines()
        .find(|l| l.contains(&format!("FAULT {kind} at cycle")))
        .unwrap_or_else(|| panic!("the journal names the fault: {stderr}"));
    assert!(line.contains(", joint 3, value "), "{line}");

    // Clean again: clear-fault resumes; then one measurement with a joint at 1e30.
    proxy.set(Mode::Pass);
    let reply = rig.request("clear-fault").unwrap();
    assert_eq!(reply["ok"], true, "{reply}");
    let resumed = rig.wait_for("commanding after clear-fault", LONG, |s| {
        s["state"] == "commanding" && s["fault"].is_null()
    });
    proxy.set(Mode::Once {
        joint: 2,
        value: 1e30,
    });
    let faulted = rig.wait_for("the 1e30 joint", LONG, |s| s["state"] == "fault");
    eprintln!("joint 2 at 1e30: fault {}", faulted["fault"]);
    assert_eq!(fault_kind(&faulted), "measured_position", "{faulted}");
    assert_eq!(faulted["fault"]["joint"], 2, "{faulted}");
    assert!(f(&faulted["fault"]["value"]) > 1e29, "{faulted}");
    assert_eq!(
        u(&faulted["faults_total"]),
        u(&resumed["faults_total"]) + 1,
        "{faulted}"
    );
}

#[test]
fn measurements_twice_as_fast_as_announced_fault_arrival_rate() {
    // The emulator runs at 2.5 ms; the proxy makes every measurement say 5 ms.
    let (rig, _proxy) = start_in(Mode::Announce { s: 0.005 }, 0.0025, None);
    let faulted = rig.wait_for("the arrival-rate fault", LONG, |s| {
        s["fault"]["kind"] == "arrival_rate"
    });
    eprintln!("2.5 ms announcing 5 ms: fault {}", faulted["fault"]);
    let mean = f(&faulted["fault"]["value"]);
    assert!(
        (mean - 0.0025).abs() < 0.0005,
        "mean period {mean}: {faulted}"
    );
    // The announced sample time as the KRC sends it (f32).
    assert_eq!(
        f(&faulted["fault"]["limit"]),
        f64::from(0.005f32),
        "{faulted}"
    );
    assert_eq!(faulted["untrusted"]["pacing"], "sample_time", "{faulted}");
    // It found the rate before the arm could go far: within a second of measurements.
    assert!(u(&faulted["fault"]["cycle"]) < 400, "{faulted}");
}

#[test]
fn a_dead_krc_behind_foreign_traffic_is_silent_and_the_sensor_is_still_serviced() {
    let (mut rig, proxy) = start(0.005, None);
    commanding(&rig);
    // An intruder on another loopback address replays the KRC's measurements every 5 ms
    // while the real KRC goes dead.
    let intruder = UdpSocket::bind("127.0.0.2:0").unwrap();
    let intruder_addr = intruder.local_addr().unwrap();
    let target = *proxy.daemon.lock().unwrap();
    let target = target.unwrap();
    let copy = proxy.last.lock().unwrap().unwrap();
    proxy.set(Mode::Drop);
    let t0 = Instant::now();
    let mut buf = [0u8; 2048];
    let mut msr = copy;
    let mut silent = None;
    while t0.elapsed() < Duration::from_secs(30) {
        msr.head.send_seq_count = msr.head.send_seq_count.wrapping_add(1);
        let n = msr.emit(&mut buf).unwrap();
        intruder.send_to(&buf[..n], target).unwrap();
        std::thread::sleep(Duration::from_millis(5));
        if t0.elapsed() > Duration::from_secs(2) {
            let s = rig.status();
            if s["robot"]["silent"] == true {
                silent = Some(s);
                break;
            }
        }
    }
    let s = silent.expect("the robot reported silent within 30 s despite the intruder");
    eprintln!(
        "dead KRC behind an intruder: silent after {:?}, robot {}, sensor {}, untrusted {}",
        t0.elapsed(),
        s["robot"],
        s["sensor"],
        s["untrusted"]
    );
    let senders = s["untrusted"]["foreign_senders"]
        .as_array()
        .unwrap()
        .clone();
    assert!(
        senders
            .iter()
            .any(|e| e["address"] == intruder_addr.to_string() && u(&e["datagrams"]) >= 1),
        "{s}"
    );
    assert!(u(&s["foreign_fri"]) > 100, "{s}");
    // The sensor link ran on its own schedule: records are fresh although no receive timed out.
    assert_eq!(s["sensor"]["state"], "streaming", "{s}");
    assert!(f(&s["sensor"]["last_record_age_ms"]) < 500.0, "{s}");
    let stderr = stderr_of(&mut rig);
    assert!(
        stderr.contains(&format!("FRI datagrams from {intruder_addr}")),
        "the journal warns of the foreign sender: {stderr}"
    );
    assert!(stderr.contains("robot silent"), "{stderr}");
    let _ = proxy.forwarded.load(Ordering::Relaxed);
}

#[test]
fn with_a_wrong_robot_address_the_sensor_streams_and_the_journal_names_the_sender() {
    let (mut rig, proxy) = start(0.005, Some("127.0.0.9"));
    let s = rig.wait_for("the sensor streaming and the sender listed", LONG, |s| {
        s["sensor"]["state"] == "streaming"
            && s["untrusted"]["foreign_senders"]
                .as_array()
                .is_some_and(|a| !a.is_empty())
    });
    assert_eq!(s["state"], "starting", "{s}");
    assert_eq!(
        s["untrusted"]["foreign_senders"][0]["address"],
        proxy.addr.to_string(),
        "{s}"
    );
    let stderr = stderr_of(&mut rig);
    assert!(
        stderr.contains(&format!("FRI datagrams from {}", proxy.addr)),
        "{stderr}"
    );
}

#[test]
fn with_an_ip_only_address_a_second_port_of_the_same_ip_is_foreign() {
    let (rig, proxy) = start(0.005, Some("127.0.0.1"));
    let before = commanding(&rig);
    assert_eq!(
        u(&before["robot"]["source_port"]),
        u64::from(proxy.addr.port()),
        "{before}"
    );
    let intruder = UdpSocket::bind("127.0.0.1:0").unwrap();
    let target = proxy.daemon.lock().unwrap().unwrap();
    let mut buf = [0u8; 2048];
    for _ in 0..400 {
        // Ahead of the KRC's sequence: would take the session over if it were accepted.
        let mut msr = proxy.last.lock().unwrap().unwrap();
        msr.head.send_seq_count = msr.head.send_seq_count.wrapping_add(1000);
        let n = msr.emit(&mut buf).unwrap();
        intruder.send_to(&buf[..n], target).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let after = rig.status();
    assert_eq!(after["state"], "commanding", "{after}");
    assert_eq!(
        u(&after["fri_resyncs"]),
        u(&before["fri_resyncs"]),
        "{after}"
    );
    assert!(
        u(&after["foreign_fri"]) >= u(&before["foreign_fri"]) + 400,
        "{after}"
    );
    let listed = after["untrusted"]["foreign_senders"].as_array().unwrap();
    let intruder_addr = intruder.local_addr().unwrap().to_string();
    assert!(
        listed.iter().any(|e| e["address"] == intruder_addr),
        "{after}"
    );
    // The KRC kept its answers: the emulator counted no answer missing for it.
    assert!(
        u(&after["lost_measurements"]) <= u(&before["lost_measurements"]) + 5,
        "{after}"
    );
}

/// SIGSTOP for `pause`, SIGCONT; returns the status once the daemon has seen the stall.
fn stop_for(rig: &Rig, pause: Duration) -> Value {
    let before = rig.status();
    rig.signal("STOP");
    std::thread::sleep(pause);
    rig.signal("CONT");
    rig.wait_for("the stall seen", LONG, |s| {
        u(&s["untrusted"]["stalls"]) > u(&before["untrusted"]["stalls"])
    })
}

#[test]
fn the_daemon_sees_its_own_stalls_and_names_the_fallback_they_cause() {
    let (mut rig, _proxy) = start(0.005, None);
    commanding(&rig);
    let s = stop_for(&rig, Duration::from_millis(200));
    let stall = &s["untrusted"]["last_stall"];
    eprintln!(
        "0.2 s SIGSTOP: {stall}, deadline misses {}",
        s["deadline_misses"]
    );
    assert!(u(&stall["gap_ms"]) >= 195, "{s}");
    assert!(u(&stall["missed_cycles"]) >= 35, "{s}");
    assert!(u(&s["deadline_misses"]) >= 35, "{s}");

    let s = stop_for(&rig, Duration::from_secs(3));
    let stall = &s["untrusted"]["last_stall"];
    eprintln!(
        "3 s SIGSTOP: {stall}, deadline misses {}",
        s["deadline_misses"]
    );
    assert!(u(&stall["gap_ms"]) >= 2990, "{s}");
    assert!(u(&stall["missed_cycles"]) >= 590, "{s}");
    // The KRC left command mode without its answers: the fallback fault, named as the
    // stall's consequence on the journal.
    let faulted = rig.wait_for("the fallback", LONG, |s| s["fault"]["kind"] == "fallback");
    assert!(u(&faulted["deadline_misses"]) >= 625, "{faulted}");
    rig.signal("TERM");
    assert!(rig.wait_exit(LONG).success());
    let stderr = stderr_of(&mut rig);
    assert!(stderr.contains("RT thread stalled for"), "{stderr}");
    assert!(
        stderr.contains("the KRC fell back out of command mode after the RT thread stalled"),
        "{stderr}"
    );
    // The log shows both stalls and the gaps they left, in the replay summary.
    let log = daemon_common::first_log(&rig);
    let text = daemon_common::replay_summary(&log);
    eprintln!("replay summary:\n{text}");
    assert!(text.contains("RT stalls:"), "{text}");
    assert!(text.contains("gaps:"), "{text}");
}
