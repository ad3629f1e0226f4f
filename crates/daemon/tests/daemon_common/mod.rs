//! Shared rig for the loopback tests: the daemon (`dq-admittance run`) as a child process and
//! the emulator (the fri-emulator library, lockstep or real time) on a thread of the test,
//! talking over UDP and HTTP on 127.0.0.1 with OS-picked ports.
#![allow(dead_code, unreachable_pub)]

use std::io::{BufRead as _, BufReader};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fri_emulator::io::Bound;

use serde_json::Value;

pub mod foxglove_client;

pub const EXE: &str = env!("CARGO_BIN_EXE_dq-admittance");
const SHIPPED: &str = include_str!("../../../../config/dq-admittance.toml");
const SCENARIOS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/scenarios/");

/// The emulator running on a thread of the test (`fri-emulator`'s own command line), bound
/// and serving but sending nothing until [`Emulator::connect`] names the daemon's address.
pub type Emulator = fri_emulator::io::InProcess;

/// Starts the emulator with these command-line arguments (no `--remote`: see
/// [`Emulator::connect`]); returns it and the addresses it bound.
pub fn start_emulator(args: &[String]) -> (Emulator, Bound) {
    let argv = std::iter::once("fri-emulator".to_owned()).chain(args.iter().cloned());
    let settings = fri_emulator::cli::settings_from(argv).expect("emulator arguments");
    Emulator::start(settings).expect("the emulator starts")
}

pub struct Rig {
    pub emulator: Emulator,
    pub daemon: Child,
    pub dir: tempfile::TempDir,
    pub socket: PathBuf,
    pub config_path: PathBuf,
    pub config_text: String,
}

pub struct RigOptions<'a> {
    pub scenario: &'a str,
    pub duration_s: Option<f64>,
    pub stanford: bool,
    /// Real time at 1 ms instead of lockstep at 5 ms.
    pub realtime_1ms: bool,
    /// Real time at 5 ms instead of lockstep (more slack than 1 ms on a busy machine).
    pub realtime_5ms: bool,
    pub edit: &'a dyn Fn(String) -> String,
    /// Extra emulator configuration (TOML tables), e.g. a sensor offset.
    pub emulator_toml: &'a str,
    /// Run the daemon as under systemd: its stderr a file in the rig's directory that
    /// `$JOURNAL_STREAM` names, native journal entries to the datagram socket at this path.
    pub journal: Option<&'a std::path::Path>,
}

/// A push along base x that lasts the whole run (8 N from 1 s).
pub const LONG_PUSH: &str = "name = \"long-push\"\n[[world.wrench]]\nstart_s = 1.0\nend_s = 2000.0\nramp_s = 0.5\nforce_n = [8.0, 0.0, 0.0]\n";

/// Writes a scenario file `NAME.toml` into `dir`; returns its path as a string for
/// [`RigOptions::scenario`].
pub fn write_scenario(dir: &std::path::Path, name: &str, text: &str) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_owned()
}

/// A lockstep rig under [`LONG_PUSH`] (scenario file written into `scenario_dir`), the shipped
/// config unchanged: the push-and-reload tests' common start.
pub fn start_long_push(scenario_dir: &std::path::Path) -> Rig {
    let scenario = write_scenario(scenario_dir, "long-push", LONG_PUSH);
    Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &no_change,
        emulator_toml: "",
        journal: None,
    })
}

/// The daemon's config for the rig: the shipped file, no real-time requirement, files in `dir`.
pub fn config_text(dir: &std::path::Path) -> String {
    SHIPPED
        .replace("require = true", "require = false")
        .replace(
            "robot_address = \"192.168.0.20\"",
            "robot_address = \"127.0.0.1\"",
        )
        .replace(
            "path = \"/run/dq-admittance/control.sock\"",
            &format!("path = \"{}\"", dir.join("control.sock").display()),
        )
        .replace(
            "dir = \"/var/log/dq-admittance\"",
            &format!("dir = \"{}\"", dir.join("logs").display()),
        )
        // Tests run side by side: the OS picks the live view's port (status says which).
        .replace("\nbind = \"127.0.0.1:8765\"", "\nbind = \"127.0.0.1:0\"")
        // And the streamed reference's.
        .replace(
            "stream_bind = \"127.0.0.1:30300\"",
            "stream_bind = \"127.0.0.1:0\"",
        )
}

/// `text` with `realtime.pacing = "lockstep"`: the emulator in lockstep sends measurements
/// far faster than the sample time they announce.
pub fn lockstep_pacing(text: &str) -> String {
    let shipped = "\npacing = \"sample_time\"\n";
    assert!(
        text.contains(shipped),
        "the config sets realtime.pacing as shipped"
    );
    text.replacen(shipped, "\npacing = \"lockstep\"\n", 1)
}

/// `command` as `dq-admittance run` with the config at `config`, the box's RDT and web
/// addresses, the robot's address and the KRL convention, the FRI port picked by the OS.
pub fn run_args<'c>(
    command: &'c mut Command,
    config: &std::path::Path,
    netft: SocketAddr,
    http: SocketAddr,
    robot: &str,
    krl: &str,
) -> &'c mut Command {
    command
        .arg("run")
        .arg("--config")
        .arg(config)
        .args(["--fri-bind", "127.0.0.1:0"])
        .args(["--netft", &netft.to_string()])
        .args(["--netft-http", &http.to_string()])
        .args(["--robot-address", robot, "--krl", krl])
}

impl Rig {
    pub fn start(o: RigOptions<'_>) -> Rig {
        let dir = tempfile::tempdir().unwrap();
        let mut args: Vec<String> = vec!["--scenario".into()];
        args.push(if o.scenario.contains('/') {
            o.scenario.to_owned()
        } else {
            format!("{SCENARIOS}{}.toml", o.scenario)
        });
        for flag in [
            "--fri-bind",
            "--netft-bind",
            "--http-bind",
            "--netft-tcp-bind",
        ] {
            args.extend([flag.into(), "127.0.0.1:0".into()]);
        }
        args.push("--quiet".into());
        if o.realtime_1ms {
            args.extend(["--sample-time".into(), "0.001".into()]);
        } else if o.realtime_5ms {
            args.extend(["--sample-time".into(), "0.005".into()]);
        } else {
            args.push("--lockstep".into());
        }
        if o.stanford || !o.emulator_toml.is_empty() {
            let mut toml = o.emulator_toml.to_owned();
            if o.stanford {
                toml.push_str("\n[krl]\nconvention = \"stanford\"\n");
            }
            let path = dir.path().join("emulator.toml");
            std::fs::write(&path, toml).unwrap();
            args.extend(["--config".into(), path.display().to_string()]);
        }
        if let Some(d) = o.duration_s {
            args.extend(["--duration".into(), d.to_string()]);
        }
        let (emulator, bound) = start_emulator(&args);
        let (fri, netft, http) = (bound.fri, bound.netft, bound.http);
        let mut text = (o.edit)(config_text(dir.path()));
        if o.realtime_1ms {
            text = text.replace("sample_time_s = 0.005", "sample_time_s = 0.001");
        } else if o.realtime_5ms {
        } else {
            text = lockstep_pacing(&text);
        }
        let config_path = dir.path().join("dq-admittance.toml");
        std::fs::write(&config_path, &text).unwrap();
        let mut command = Command::new(EXE);
        match o.journal {
            Some(socket) => {
                use std::os::unix::fs::MetadataExt as _;
                let file = std::fs::File::create(dir.path().join("stderr.log")).unwrap();
                let meta = file.metadata().unwrap();
                command
                    .env("JOURNAL_STREAM", format!("{}:{}", meta.dev(), meta.ino()))
                    .env("DQ_JOURNAL_SOCKET", socket)
                    .stderr(file);
            }
            None => {
                command.stderr(Stdio::piped());
            }
        }
        let krl = if o.stanford { "stanford" } else { "auto" };
        let daemon = run_args(
            &mut command,
            &config_path,
            netft,
            http,
            &fri.to_string(),
            krl,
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
        // The daemon bound its FRI port itself; its status says which (then the emulator
        // starts cycling towards it).
        let fri_bind = rig.daemon_fri_bind();
        rig.emulator.connect(fri_bind);
        rig
    }

    /// The FRI address the daemon bound (port 0 resolved), once its status says it (at most
    /// 60 s); panics with its stderr if it exits first.
    pub fn daemon_fri_bind(&mut self) -> SocketAddr {
        let t0 = Instant::now();
        loop {
            if let Some(a) = self.try_status().and_then(|s| fri_bind(&s)) {
                return a;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "daemon did not come up"
            );
            if let Ok(Some(s)) = self.daemon.try_wait() {
                panic!("daemon exited early: {s}: {}", self.daemon_stderr());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    pub fn daemon_stderr(&mut self) -> String {
        let mut s = std::fs::read_to_string(self.dir.path().join("stderr.log")).unwrap_or_default();
        if let Some(mut e) = self.daemon.stderr.take() {
            use std::io::Read as _;
            let _ = e.read_to_string(&mut s);
        }
        s
    }

    pub fn request(&self, cmd: &str) -> Option<Value> {
        use std::io::Write as _;
        let mut stream = std::os::unix::net::UnixStream::connect(&self.socket).ok()?;
        stream.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
        writeln!(stream, "{{\"cmd\":\"{cmd}\"}}").ok()?;
        let mut line = String::new();
        BufReader::new(stream).read_line(&mut line).ok()?;
        serde_json::from_str(&line).ok()
    }

    /// `dq-admittance status` as an operator reads it (it must succeed).
    pub fn human_status(&self) -> String {
        let out = Command::new(EXE)
            .arg("status")
            .arg("--socket")
            .arg(&self.socket)
            .output()
            .unwrap();
        assert!(out.status.success(), "status: {out:?}");
        String::from_utf8(out.stdout).unwrap()
    }

    pub fn try_status(&self) -> Option<Value> {
        self.request("status").map(|r| r["status"].clone())
    }

    pub fn status(&self) -> Value {
        self.try_status().expect("status")
    }

    /// Polls the status every 10 ms until `pred` holds; panics after `timeout`.
    pub fn wait_for(&self, what: &str, timeout: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.try_status()
                && pred(&s)
            {
                return s;
            }
            assert!(
                t0.elapsed() < timeout,
                "timed out waiting for {what}: {:?}",
                self.try_status()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Replaces the config file with `text` and asks for a reload (SIGHUP).
    pub fn reload_with(&self, text: &str) {
        std::fs::write(&self.config_path, text).unwrap();
        self.signal("HUP");
    }

    pub fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([&format!("-{sig}"), &self.daemon.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill -{sig}");
    }

    /// Waits for the daemon to exit (bounded).
    pub fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let t0 = Instant::now();
        loop {
            if let Some(s) = self.daemon.try_wait().unwrap() {
                return s;
            }
            assert!(t0.elapsed() < timeout, "daemon did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        if matches!(self.daemon.try_wait(), Ok(None)) {
            let _ = self.daemon.kill();
        }
        let _ = self.daemon.wait();
        let _ = self.emulator.stop();
    }
}

/// The daemon's bound FRI address from its status.
pub fn fri_bind(status: &Value) -> Option<SocketAddr> {
    status["fri_bind"].as_str()?.parse().ok()
}

pub fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

pub fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

pub fn no_change(s: String) -> String {
    s
}

/// The session log the rig's daemon wrote (its first file).
pub fn first_log(rig: &Rig) -> PathBuf {
    let logs = rig.dir.path().join("logs");
    telemetry::naming::list_log_files(&logs)
        .unwrap()
        .into_iter()
        .next()
        .unwrap_or_else(|| panic!("no log in {}", logs.display()))
}

/// `dq-admittance replay LOG`'s summary; it must exit 0.
pub fn replay_summary(log: &std::path::Path) -> String {
    let out = Command::new(EXE).arg("replay").arg(log).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(out.status.success(), "replay {}: {text}", log.display());
    text
}

/// `dq-admittance replay --verify --quiet LOG` must exit 0 and say `bit-exact`.
pub fn assert_replays_bit_exact(log: &std::path::Path) {
    let out = std::process::Command::new(EXE)
        .args(["replay", "--verify", "--quiet"])
        .arg(log)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("bit-exact"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
