//! One run of `dq-lab path`: fri-emulator in this process, in lockstep at 5 ms, and the
//! daemon as `dq-admittance run` starts it ([`launch`]) with the shipped configuration, on
//! loopback with ports the OS picks (as `dq-lab demo` does). Once the daemon commands and
//! the run's start time has passed, the square goes to the control socket as a
//! `trajectory`; when the daemon reports that plan finished (and [`AFTER_FINISH_S`] more),
//! the daemon stops first, then the emulator, and the session log is read back.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use dq_admittance::config::Config;
use dq_admittance::plan::{Frame, MotionRequest, RequestSource, RequestWaypoint};
use dq_admittance::rt::RtState;
use dq_admittance::side::control_socket::request_value;
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};
use fri_emulator::io::InProcess;
use fri_emulator::scenario::WrenchSegment;
use telemetry::{CycleRecord, EventKind, LogItem, motion_change};

/// Sample time of the emulator and the daemon, s.
pub const DT_S: f64 = 0.005;
/// Emulated time the run goes on after the plan finished, s.
pub const AFTER_FINISH_S: f64 = 1.0;
/// Emulated time in command mode, at rest, before the trajectory is sent (s).
pub const REST_BEFORE_S: f64 = 2.0;
/// Emulated time the emulator runs beyond what the run needs (s): lockstep keeps cycling
/// while the plan's dry run answers and while this thread polls, and the daemon's stop
/// (a hold, then leaving command mode) happens against a KRC that is still there.
const EMULATOR_SLACK_S: f64 = 120.0;
/// Emulated time allowed between the start time and the plan's end beyond the plan itself
/// (the request's round trip and the dry run, in lockstep cycles), s.
const PLAN_SLACK_S: f64 = 60.0;

/// What one run is.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Name, for messages ("free", "push").
    pub label: &'static str,
    /// The emulator's external wrench (empty: free motion).
    pub wrench: Vec<WrenchSegment>,
    /// The trajectory is sent once the daemon has run this long (s of emulated time, its
    /// cycles times the sample time) and has been commanding for [`REST_BEFORE_S`].
    pub start_after_s: f64,
    /// The waypoints, relative to the desired pose when the plan is sent (m), with their
    /// times from the plan's start (s).
    pub waypoints: Vec<(f64, [f64; 3])>,
    /// Wall-clock bound of the whole run.
    pub wall_limit: Duration,
    /// Progress lines on stderr.
    pub progress: bool,
}

/// What a run logged.
#[derive(Debug, Clone)]
pub struct RunLog {
    /// Every cycle record, in order.
    pub records: Vec<CycleRecord>,
    /// The plan's id.
    pub plan_id: u32,
    /// Cycle during which the plan started and during which it finished.
    pub plan_cycles: (u64, u64),
    /// The desired translation when the plan was sent (m, base frame).
    pub start_translation_m: [f64; 3],
    /// The daemon's answer to the trajectory (`message`).
    pub reply: String,
    /// The daemon's configuration.
    pub config: Config,
    /// Wall time of the run, s.
    pub wall_s: f64,
}

/// The daemon's configuration text: the shipped file, no real-time requirement, lockstep
/// pacing, no live view and no streamed reference.
///
/// # Errors
/// The shipped file no longer has one of the keys edited.
pub fn config_text() -> anyhow::Result<String> {
    let shipped = dq_admittance::config::SHIPPED_CONFIG;
    let edits = [
        ("require = true", "require = false"),
        ("\npacing = \"sample_time\"\n", "\npacing = \"lockstep\"\n"),
        (
            "\nenabled = true\nbind = \"127.0.0.1:8765\"\n",
            "\nenabled = false\nbind = \"127.0.0.1:8765\"\n",
        ),
        ("\nstream_enabled = true\n", "\nstream_enabled = false\n"),
    ];
    let mut text = shipped.to_owned();
    for (from, to) in edits {
        anyhow::ensure!(text.contains(from), "the shipped config has no {from:?}");
        text = text.replacen(from, to, 1);
    }
    Ok(text)
}

/// The daemon's configuration for a run in `scratch` against the emulator's addresses.
fn daemon_config(
    text: &str,
    scratch: &Path,
    bound: &fri_emulator::io::Bound,
) -> anyhow::Result<(Config, Overrides)> {
    let config = Config::from_toml_str(text, "dq-lab path (shipped config)")
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let overrides = Overrides {
        fri_bind: Some((std::net::Ipv4Addr::LOCALHOST, 0).into()),
        robot: Some((bound.fri.ip(), Some(bound.fri.port()))),
        krl: None,
        netft: Some(bound.netft),
        netft_http: Some(bound.http),
        log_dir: Some(scratch.join("log")),
        control_socket: Some(scratch.join("control.sock")),
    };
    let mut config = overrides.apply(config);
    config.live.enabled = false;
    config.motion.stream_enabled = false;
    Ok((config, overrides))
}

/// The emulator's settings: as `dq-lab demo --lockstep` starts it, for `duration_s` of
/// emulated time, with the run's wrench.
fn emulator_settings(
    spec: &RunSpec,
    duration_s: f64,
) -> anyhow::Result<fri_emulator::io::RunSettings> {
    let duration = duration_s.to_string();
    let mut args = crate::demo::LOOPBACK_EMULATOR.to_vec();
    args.extend(["--lockstep", "--duration", &duration]);
    let mut settings = fri_emulator::cli::settings_from(args).context("emulator settings")?;
    settings.scenario.name = format!("dq-lab path ({})", spec.label);
    settings.scenario.world.wrench = spec.wrench.clone();
    Ok(settings)
}

/// The trajectory request: `waypoints` added to `start` (base frame), rotation kept.
pub fn trajectory(start: [f64; 3], waypoints: &[(f64, [f64; 3])]) -> MotionRequest {
    MotionRequest {
        source: RequestSource::Trajectory,
        frame: Frame::Base,
        relative: false,
        waypoints: waypoints
            .iter()
            .map(|(t, d)| RequestWaypoint {
                line: None,
                time_s: Some(*t),
                translation_m: [start[0] + d[0], start[1] + d[1], start[2] + d[2]],
                rotation: None,
            })
            .collect(),
        replace: false,
    }
}

/// Runs it.
///
/// # Errors
/// Either side failed to start, the daemon refused the plan (its message), the plan did not
/// finish within the bounds, or the log is unreadable, lost records or holds a fault.
pub fn run(spec: &RunSpec) -> anyhow::Result<RunLog> {
    let scratch = crate::scratch::Scratch::new("path", spec.label)?;
    let plan_s = spec.waypoints.last().map_or(0.0, |w| w.0);
    let needed_s = spec.start_after_s.max(REST_BEFORE_S) + plan_s + AFTER_FINISH_S;
    let (mut emulator, bound) =
        InProcess::start(emulator_settings(spec, needed_s + EMULATOR_SLACK_S)?)
            .context("starting the emulator")?;
    let text = config_text()?;
    let (config, overrides) = daemon_config(&text, &scratch.0, &bound)?;
    let socket = scratch.0.join("control.sock");
    let kept = config.clone();
    let daemon = launch(LaunchOptions {
        config_path: None,
        config,
        config_text: text,
        overrides,
    })?;
    let Some(daemon_addr) = daemon.fri_addr else {
        daemon.shutdown();
        let _ = daemon.wait();
        anyhow::bail!("{}: the daemon has no FRI address", spec.label);
    };
    let started = Instant::now();
    emulator.connect(daemon_addr);
    let driven = drive(spec, &daemon, &emulator, &socket, started, plan_s);
    // The daemon first (it holds and leaves command mode while the KRC still answers), then
    // the emulator.
    daemon.shutdown();
    let outcome = daemon.wait();
    let emulator_end = emulator.stop();
    let wall_s = started.elapsed().as_secs_f64();
    let (plan_id, start_translation_m, reply) = driven?;
    if let Some(Err(e)) = emulator_end {
        anyhow::bail!("{}: the emulator: {e:#}", spec.label);
    }
    if let Some(e) = outcome.log_error {
        anyhow::bail!("{}: the session log: {e}", spec.label);
    }
    let mut records = Vec::new();
    let mut plan_cycles = (None, None);
    for file in &outcome.log_files {
        read_log(file, plan_id, &mut records, &mut plan_cycles)
            .with_context(|| format!("{}: {}", spec.label, file.display()))?;
    }
    let (Some(first), Some(last)) = plan_cycles else {
        anyhow::bail!(
            "{}: the log has no start and end of plan {plan_id} ({plan_cycles:?})",
            spec.label
        );
    };
    Ok(RunLog {
        records,
        plan_id,
        plan_cycles: (first, last),
        start_translation_m,
        reply,
        config: kept,
        wall_s,
    })
}

/// Waits for the start, sends the plan, waits for its end: `(plan id, start translation,
/// the daemon's message)`.
fn drive(
    spec: &RunSpec,
    daemon: &dq_admittance::side::launch::Daemon,
    emulator: &InProcess,
    socket: &Path,
    started: Instant,
    plan_s: f64,
) -> anyhow::Result<(u32, [f64; 3], String)> {
    let label = spec.label;
    let alive = |what: &str| -> anyhow::Result<()> {
        if started.elapsed() > spec.wall_limit {
            anyhow::bail!(
                "{label}: {what}: not within {:?} of wall time",
                spec.wall_limit
            );
        }
        if !emulator.running() {
            anyhow::bail!("{label}: {what}: the emulator ended");
        }
        if daemon.is_finished() {
            anyhow::bail!("{label}: {what}: the daemon ended");
        }
        Ok(())
    };
    let rest_cycles = (REST_BEFORE_S / DT_S).round() as u64;
    let start_cycles = (spec.start_after_s / DT_S).round() as u64;
    let mut last_progress = Instant::now();
    loop {
        let s = daemon.snapshot();
        if RtState::from_code(s.state) == RtState::Commanding
            && s.command_cycles >= rest_cycles
            && s.cycles >= start_cycles
        {
            break;
        }
        if matches!(
            RtState::from_code(s.state),
            RtState::Fault | RtState::Stopping | RtState::Stopped
        ) {
            anyhow::bail!(
                "{label}: the daemon is in state {} before the plan ({})",
                RtState::from_code(s.state).name(),
                dq_admittance::side::status::one_line(&s)
            );
        }
        alive("waiting for command mode and the start time")?;
        progress(spec, &mut last_progress, &s, "at rest");
        std::thread::sleep(Duration::from_millis(2));
    }
    let status = request_value(socket, &serde_json::json!({"cmd": "status"}))?;
    let t = &status["status"]["motion"]["desired_pose"]["translation_m"];
    let start: [f64; 3] = serde_json::from_value(t.clone()).with_context(|| {
        format!("{label}: no status.motion.desired_pose.translation_m in {status}")
    })?;
    let request = trajectory(start, &spec.waypoints);
    let mut motion = serde_json::to_value(&request)?;
    if let Some(map) = motion.as_object_mut() {
        map.remove("source");
    }
    let reply = request_value(
        socket,
        &serde_json::json!({"cmd": "trajectory", "motion": motion}),
    )?;
    if reply["ok"] != serde_json::Value::Bool(true) {
        anyhow::bail!(
            "{label}: the daemon refused the trajectory: {}",
            reply["error"]
        );
    }
    let id = reply["id"]
        .as_u64()
        .and_then(|id| u32::try_from(id).ok())
        .with_context(|| format!("{label}: no plan id in {reply}"))?;
    let message = reply["message"].as_str().unwrap_or_default().to_owned();
    if spec.progress {
        tracing::info!("path ({label}): {message}");
    }
    let sent_cycles = daemon.snapshot().cycles;
    let cycle_bound = sent_cycles + ((plan_s + PLAN_SLACK_S) / DT_S).round() as u64;
    let after = (AFTER_FINISH_S / DT_S).round() as u64;
    let mut finished_at = None;
    loop {
        let s = daemon.snapshot();
        if finished_at.is_none() && s.motion_last_finished == u64::from(id) {
            finished_at = Some(s.cycles);
        }
        if finished_at.is_some_and(|c| s.cycles >= c + after) {
            break;
        }
        if RtState::from_code(s.state) != RtState::Commanding {
            anyhow::bail!(
                "{label}: the daemon left command mode during plan {id} ({})",
                dq_admittance::side::status::one_line(&s)
            );
        }
        if s.cycles > cycle_bound {
            anyhow::bail!(
                "{label}: plan {id} ({plan_s} s) not finished {:.1} s of emulated time after it was sent",
                (s.cycles - sent_cycles) as f64 * DT_S
            );
        }
        alive("waiting for the plan's end")?;
        progress(spec, &mut last_progress, &s, "moving");
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok((id, start, message))
}

fn progress(
    spec: &RunSpec,
    last: &mut Instant,
    s: &dq_admittance::rt::MonitorSnapshot,
    what: &str,
) {
    if spec.progress && last.elapsed() >= Duration::from_secs(1) {
        *last = Instant::now();
        tracing::info!(
            "path ({}): {what}, {:.1} s emulated | {}",
            spec.label,
            s.cycles as f64 * DT_S,
            dq_admittance::side::status::one_line(s)
        );
    }
}

/// Appends the cycle records of a log file and finds the plan's start and end; a lost
/// record or a fault is an error.
fn read_log(
    file: &Path,
    plan_id: u32,
    into: &mut Vec<CycleRecord>,
    plan: &mut (Option<u64>, Option<u64>),
) -> anyhow::Result<()> {
    let (items, _) = telemetry::read_all(file).map_err(|e| anyhow::anyhow!("{e}"))?;
    for item in items {
        match item {
            LogItem::Cycle(r) => into.push(r),
            LogItem::Event(e) => match e.kind {
                EventKind::RecordsLost { lost, .. } => {
                    anyhow::bail!("the log lost {lost} cycle records");
                }
                EventKind::Fault { flags } => {
                    anyhow::bail!(
                        "the daemon faulted at cycle {}: {}",
                        e.cycle,
                        dq_admittance::side::status::fault_name(u64::from(flags))
                    );
                }
                EventKind::Motion { change, id, .. } if id == plan_id => match change {
                    motion_change::STARTED => plan.0 = Some(e.cycle),
                    motion_change::FINISHED => plan.1 = Some(e.cycle),
                    other => {
                        anyhow::bail!("plan {plan_id}: motion change {other} at cycle {}", e.cycle)
                    }
                },
                _ => {}
            },
            _ => {}
        }
    }
    Ok(())
}
