//! `dq-lab demo`: the emulator and the daemon in this process, on loopback with ports the OS
//! picks (each binds port 0 and reports what it got: the emulator first, then the daemon
//! against its addresses, then the emulator learns the daemon's), progress once a second, and
//! a summary.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::Context as _;

use dq_admittance::config::Config;
use dq_admittance::progress::{Progress, Unit};
use dq_admittance::rt::monitor::f64_of;
use dq_admittance::rt::{MonitorSnapshot, RtState};
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};
use fri_emulator::io::InProcess;

/// Scenarios shipped in `config/scenarios/`.
pub const SCENARIOS: [(&str, &str); 13] = [
    (
        "push-release",
        include_str!("../../../config/scenarios/push-release.toml"),
    ),
    (
        "hand-guiding",
        include_str!("../../../config/scenarios/hand-guiding.toml"),
    ),
    ("wall", include_str!("../../../config/scenarios/wall.toml")),
    (
        "network-faults",
        include_str!("../../../config/scenarios/network-faults.toml"),
    ),
    (
        "foreign-and-garbage",
        include_str!("../../../config/scenarios/foreign-and-garbage.toml"),
    ),
    (
        "sensor-dropout",
        include_str!("../../../config/scenarios/sensor-dropout.toml"),
    ),
    (
        "sensor-saturation",
        include_str!("../../../config/scenarios/sensor-saturation.toml"),
    ),
    (
        "answer-blackout",
        include_str!("../../../config/scenarios/answer-blackout.toml"),
    ),
    (
        "wrench-beyond-limit",
        include_str!("../../../config/scenarios/wrench-beyond-limit.toml"),
    ),
    (
        "sensor-late-start",
        include_str!("../../../config/scenarios/sensor-late-start.toml"),
    ),
    (
        "sensor-reboot",
        include_str!("../../../config/scenarios/sensor-reboot.toml"),
    ),
    (
        "robot-silence",
        include_str!("../../../config/scenarios/robot-silence.toml"),
    ),
    (
        "move-and-push",
        include_str!("../../../config/scenarios/move-and-push.toml"),
    ),
];

/// `fri-emulator`'s command line for a run in this process: every socket on loopback with
/// a port the OS picks, 5 ms, quiet (the caller adds the rest).
pub(crate) const LOOPBACK_EMULATOR: [&str; 12] = [
    "fri-emulator",
    "--fri-bind",
    "127.0.0.1:0",
    "--netft-bind",
    "127.0.0.1:0",
    "--http-bind",
    "127.0.0.1:0",
    "--netft-tcp-bind",
    "127.0.0.1:0",
    "--sample-time",
    "0.005",
    "--quiet",
];

/// Largest scenario file `demo` reads from a path, bytes.
const MAX_SCENARIO_FILE: u64 = 1 << 20;

/// The scenario text for `name`: a shipped scenario's name, or a path to a `.toml` file
/// (e.g. `config/scenarios/sensor-reboot.toml`).
fn scenario_text(name: &str) -> anyhow::Result<String> {
    if let Some((_, text)) = SCENARIOS.iter().find(|(n, _)| *n == name) {
        return Ok((*text).to_owned());
    }
    let names: Vec<&str> = SCENARIOS.iter().map(|(n, _)| *n).collect();
    if !(name.contains('/') || name.ends_with(".toml")) {
        anyhow::bail!(
            "unknown scenario {name:?} (one of {}, or a path to a scenario file)",
            names.join(", ")
        );
    }
    use std::io::Read as _;
    let path = std::path::Path::new(name);
    let meta = std::fs::metadata(path).with_context(|| format!("scenario file {name}"))?;
    if !meta.is_file() {
        anyhow::bail!("scenario file {name}: not a regular file");
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .with_context(|| format!("scenario file {name}"))?
        .take(MAX_SCENARIO_FILE + 1)
        .read_to_string(&mut text)
        .with_context(|| format!("scenario file {name}"))?;
    if text.len() as u64 > MAX_SCENARIO_FILE {
        anyhow::bail!("scenario file {name}: larger than 1 MiB");
    }
    Ok(text)
}

/// Demo settings.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Scenario name (see [`SCENARIOS`]).
    pub scenario: String,
    /// Emulated run length, s (default: the scenario's).
    pub seconds: Option<f64>,
    /// Lockstep emulation (simulated time, as fast as the daemon answers).
    pub lockstep: bool,
    /// Where the MCAP log goes (default: a `dq-admittance-demo` folder in the temp dir).
    pub log_dir: Option<PathBuf>,
    /// Serve the live view on this address (port 0: the OS picks), or not at all.
    pub live: Option<std::net::SocketAddr>,
    /// Listen for a streamed reference on this address (port 0: the OS picks), or not.
    pub stream: Option<std::net::SocketAddr>,
    /// A move of the desired pose to send during the run (`dq-admittance move --by`).
    pub move_by: Option<DemoMove>,
    /// Print progress lines (and the live view's address, on stdout).
    pub progress: bool,
}

/// A move the demo sends on the control socket, as `dq-admittance move --by` would.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoMove {
    /// Displacement of the desired pose, m, base frame.
    pub by_m: [f64; 3],
    /// When to send it, s of emulated time (the daemon's cycles).
    pub at_s: f64,
    /// Its duration, s (`None`: as short as the motion limits allow).
    pub duration_s: Option<f64>,
}

impl DemoMove {
    /// Sends the move on `socket`; the daemon's reply message (or refusal) for the log.
    fn send(&self, socket: &std::path::Path) -> String {
        let request = serde_json::json!({
            "cmd": "move",
            "motion": {
                "relative": true,
                "waypoints": [{"translation_m": self.by_m, "time_s": self.duration_s}],
            },
        });
        match dq_admittance::side::control_socket::request_value(socket, &request) {
            Ok(reply) if reply["ok"] == true => {
                reply["message"].as_str().unwrap_or("accepted").to_owned()
            }
            Ok(reply) => format!(
                "refused: {}",
                reply["error"].as_str().unwrap_or("(no reason given)")
            ),
            Err(e) => format!("not sent: {e:#}"),
        }
    }
}

/// What the demo measured.
#[derive(Debug, Clone)]
pub struct DemoSummary {
    /// Final counters.
    pub snapshot: MonitorSnapshot,
    /// Stiffness K_p along translation, N/m (first diagonal entry).
    pub stiffness_n_per_m: f64,
    /// Log files.
    pub log_files: Vec<PathBuf>,
    /// Log directory.
    pub log_dir: PathBuf,
    /// The live view's address and counters at the end (`None`: it did not serve).
    pub live: Option<(std::net::SocketAddr, serde_json::Value)>,
}

impl DemoSummary {
    /// Text for the terminal.
    pub fn render(&self) -> String {
        let s = &self.snapshot;
        let max_d = f64_of(s.max_displacement_m);
        let force = f64_of(s.force_at_max_n);
        let predicted = force / self.stiffness_n_per_m;
        let mut out = String::new();
        out.push_str(&format!(
            "cycles:            {} ({} in command mode)\n",
            s.cycles, s.command_cycles
        ));
        out.push_str(&format!(
            "response latency:  p50 {} us, p99 {} us, p99.9 {} us, max {:.1} us\n",
            s.latency_p50_us,
            s.latency_p99_us,
            s.latency_p999_us,
            s.latency_max_ns as f64 / 1000.0
        ));
        out.push_str(&format!(
            "deadline misses:   {} (receive timeouts {}, lost measurements {})\n",
            s.deadline_misses, s.receive_timeouts, s.lost_measurements
        ));
        out.push_str(&format!(
            "displacement:      largest {:.4} m at |F| = {:.2} N; stiffness predicts {:.4} m ({:+.1} %)\n",
            max_d,
            force,
            predicted,
            if predicted > 0.0 { 100.0 * (max_d - predicted) / predicted } else { 0.0 }
        ));
        out.push_str(&format!(
            "faults:            {}\n",
            if s.fault_bits == 0 {
                "none".to_owned()
            } else {
                dq_admittance::side::status::fault_name(s.fault_bits).to_owned()
            }
        ));
        out.push_str(&format!(
            "sensor:            {} stream restarts, {} start requests{}\n",
            s.sensor_stream_restarts,
            s.sensor_start_requests,
            if s.sensor_streaming == 0 {
                ", not streaming at the end"
            } else {
                ""
            }
        ));
        out.push_str(&format!(
            "robot:             {} silences{}, {} FRI resyncs, {} stray measurements\n",
            s.robot_silences,
            if s.robot_silent != 0 {
                " (the last one since the emulator ended)"
            } else {
                ""
            },
            s.fri_resyncs,
            s.stray_measurements
        ));
        out.push_str(&format!("log drops:         {}\n", s.log_drops));
        if s.motion_plans_started + s.stream_taken > 0 {
            out.push_str(&format!(
                "motion:            {} plans started, {} reached their target, {} ended by a fault; {} streamed samples taken\n",
                s.motion_plans_started, s.motion_plans_finished, s.motion_faulted, s.stream_taken
            ));
        }
        if let Some((addr, live)) = &self.live {
            out.push_str(&format!(
                "live view:         {} ({} connections, {} published, {} dropped)\n",
                dq_admittance::side::live::url(*addr),
                live["connections"],
                live["published"],
                live["dropped"]
            ));
        }
        if self.log_files.is_empty() {
            out.push_str(&format!(
                "log:               none written (dir {})\n",
                self.log_dir.display()
            ));
        }
        for f in &self.log_files {
            out.push_str(&format!("log:               {}\n", f.display()));
        }
        out
    }
}

/// The distance of the reference from the start, m.
fn displacement_m(s: &MonitorSnapshot) -> f64 {
    (f64_of(s.displacement_x).powi(2)
        + f64_of(s.displacement_y).powi(2)
        + f64_of(s.displacement_z).powi(2))
    .sqrt()
}

/// Simulated seconds the emulator runs past the demo's length: the daemon's stop (the hold,
/// then leaving command mode: at most 2 s) happens against a KRC that is still there.
const EMULATOR_TAIL_S: f64 = 5.0;

/// Runs the demo.
///
/// # Errors
/// Unknown scenario, the emulator failing to start, or the daemon failing to start.
pub fn run(options: &DemoOptions) -> anyhow::Result<DemoSummary> {
    let scenario = scenario_text(&options.scenario)?;
    let work = std::env::temp_dir().join(format!("dq-admittance-demo-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let scenario_path = work.join("scenario.toml");
    std::fs::write(&scenario_path, &scenario)?;
    let log_dir = options
        .log_dir
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join("dq-admittance-demo"));

    let scenario_arg = scenario_path.display().to_string();
    let mut args = LOOPBACK_EMULATOR.to_vec();
    args.extend(["--scenario", &scenario_arg]);
    if options.lockstep {
        args.push("--lockstep");
    }
    let seconds = options.seconds.map(|s| s.to_string());
    if let Some(s) = &seconds {
        args.extend(["--duration", s]);
    }
    let mut settings = fri_emulator::cli::settings_from(args).context("emulator settings")?;
    let run_length_s = settings.run_length_s();
    if let Some(length) = run_length_s {
        // The emulator outlives the demo: the daemon stops first, holding and leaving command
        // mode with the KRC and the box still there (no `robot silent` at the end).
        settings.config.timing.duration_s = length + EMULATOR_TAIL_S;
    }
    let (mut emulator, bound) = InProcess::start(settings).context("starting the emulator")?;
    let (fri, netft, http) = (bound.fri, bound.netft, bound.http);

    let mut text =
        dq_admittance::config::SHIPPED_CONFIG.replace("require = true", "require = false");
    if options.lockstep {
        // The emulator answers in lockstep, far faster than the sample time it announces.
        text = text.replacen(
            "\npacing = \"sample_time\"\n",
            "\npacing = \"lockstep\"\n",
            1,
        );
    }
    let config = Config::from_toml_str(&text, "demo (shipped config)")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let overrides = Overrides {
        fri_bind: Some((std::net::Ipv4Addr::LOCALHOST, 0).into()),
        robot: Some((fri.ip(), Some(fri.port()))),
        krl: None,
        netft: Some(netft),
        netft_http: Some(http),
        log_dir: Some(log_dir.clone()),
        control_socket: Some(work.join("control.sock")),
    };
    let mut config = overrides.apply(config);
    config.live.enabled = options.live.is_some();
    if let Some(bind) = options.live {
        config.live.bind = bind;
    }
    config.motion.stream_enabled = options.stream.is_some();
    if let Some(bind) = options.stream {
        config.motion.stream_bind = bind;
    }
    let stiffness = config.gains.spec().admittance.k_p[(0, 0)];
    let dt_ms = config.robot.sample_time_s * 1000.0;
    let daemon = launch(LaunchOptions {
        config_path: None,
        config,
        config_text: text,
        overrides,
    })?;
    let daemon_addr = daemon.fri_addr.context("the daemon's FRI address")?;
    if options.progress
        && let Some(addr) = daemon.live_addr
    {
        // stdout, at once: the address to open (and for a script to read the bound port).
        let url = dq_admittance::side::live::url(addr);
        let _ = dq_admittance::outln!("live view: {url} (Foxglove: Open connection)");
    }
    emulator.connect(daemon_addr);
    if options.progress {
        tracing::info!(
            "demo: emulator {fri} (RDT {netft}), daemon {daemon_addr}; scenario {}",
            options.scenario
        );
        tracing::info!(
            "demo: control socket {} (dq-admittance status|move|stop --socket PATH)",
            work.join("control.sock").display()
        );
    }
    let started = Instant::now();
    let limit = Duration::from_secs_f64(options.seconds.unwrap_or(60.0) * 20.0 + 30.0);
    let mut last = Instant::now();
    // On a terminal a bar over the run's simulated time; otherwise a line a second.
    let bar = match run_length_s {
        Some(s) if options.progress => {
            Progress::new("demo", (s * 1000.0) as u64, Unit::Millis, true)
        }
        _ => Progress::hidden(),
    };

    let mut pending_move = options.move_by;
    let socket = work.join("control.sock");
    while !daemon.is_finished() {
        // Finer while a move waits for its time: in lockstep 50 ms of wall time can be
        // seconds of emulated time.
        let poll = if pending_move.is_some() { 2 } else { 50 };
        std::thread::sleep(Duration::from_millis(poll));
        if let Some(m) = pending_move
            && daemon.snapshot().cycles as f64 * dt_ms >= m.at_s * 1000.0
        {
            pending_move = None;
            let reply = m.send(&socket);
            if options.progress {
                tracing::info!("demo: move by {:?} m: {reply}", m.by_m);
            }
        }
        let emulator_done = !emulator.running();
        // The demo's length in the controller's time (cycles), so lockstep ends alike.
        let demo_done = run_length_s
            .is_some_and(|length| daemon.snapshot().cycles as f64 * dt_ms >= length * 1000.0);
        if demo_done || emulator_done || started.elapsed() > limit {
            break;
        }
        if bar.is_shown() {
            let s = daemon.snapshot();
            bar.set_done((s.cycles as f64 * dt_ms) as u64);
            bar.set_message(format!(
                "{} | displacement {:.4} m",
                RtState::from_code(s.state).name(),
                displacement_m(&s)
            ));
        } else if options.progress && last.elapsed() >= Duration::from_secs(1) {
            last = Instant::now();
            let s = daemon.snapshot();
            tracing::info!(
                "demo: {} | displacement {:.4} m",
                dq_admittance::side::status::one_line(&s),
                displacement_m(&s)
            );
        }
    }
    bar.clear();
    let snapshot = daemon.snapshot();
    let live = daemon.live_addr.and_then(|addr| {
        let state = daemon.side.state.lock().ok()?;
        Some((addr, state.live.to_json()))
    });
    // The daemon first (it decelerates to a hold and leaves command mode while the KRC still
    // answers), then the emulator.
    daemon.shutdown();
    let outcome = daemon.wait();
    let _ = emulator.stop();
    let _ = std::fs::remove_dir_all(&work);
    Ok(DemoSummary {
        snapshot,
        stiffness_n_per_m: stiffness,
        log_files: outcome.log_files,
        log_dir,
        live,
    })
}
