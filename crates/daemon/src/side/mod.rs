//! The side thread: a tokio current-thread runtime on its own std thread.
//! It drains the RT thread's records into the MCAP log, handles SIGHUP (reload), SIGTERM and
//! SIGINT (orderly stop), serves the control socket and talks to systemd. The live view
//! ([`live`]) is fed by the log writer here and served from a thread of its own.

mod calibration_fetch;
mod control_client;
pub mod control_socket;
mod journal;
pub mod launch;
pub mod live;
mod live_proxy;
mod liveness;
mod log;
mod log_watch;
pub mod motion_requests;
pub mod notify;
pub mod request;
pub mod status;
pub mod stream;
pub mod waiting;

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crossbeam_channel::Sender;
use tokio::signal::unix::{SignalKind, signal};

use crate::config::{Config, reload};
use crate::rt::{Monitor, RtCommand, RtHandles, RtState, safety_config};
pub use status::{ReloadOutcome, SideState};

/// How often the log channel is drained.
const DRAIN_EVERY: Duration = Duration::from_millis(20);
/// How often the wall clock is compared with the session clock.
const CLOCK_CHECK_EVERY: Duration = Duration::from_millis(100);
/// A change of the wall clock against the session clock larger than this is a step, ns (NTP
/// slews by at most 0.5 ms a second).
const CLOCK_STEP_NS: i64 = 1_000_000;

/// Sees the wall clock step: its offset from the session clock (which runs on the monotonic
/// clock) changes only by a step.
#[derive(Debug)]
struct ClockWatch {
    offset_ns: i64,
    checked: Instant,
}

impl ClockWatch {
    fn new() -> Self {
        Self {
            offset_ns: crate::rt::sys::wall_offset_ns(),
            checked: Instant::now(),
        }
    }

    /// The step since the last check, s, when there was one (every [`CLOCK_CHECK_EVERY`]).
    fn poll(&mut self) -> Option<f64> {
        if self.checked.elapsed() < CLOCK_CHECK_EVERY {
            return None;
        }
        self.checked = Instant::now();
        let offset = crate::rt::sys::wall_offset_ns();
        let step = offset.saturating_sub(self.offset_ns);
        self.offset_ns = offset;
        (step.abs() > CLOCK_STEP_NS).then_some(step as f64 * 1e-9)
    }
}

/// What the side thread needs besides the RT handles.
#[derive(Debug, Clone)]
pub struct SideSettings {
    /// The file SIGHUP re-reads (`None`: reload refused, e.g. the demo's in-memory config).
    pub config_path: Option<PathBuf>,
    /// The running configuration (overrides applied).
    pub config: Config,
    /// Its text, overrides written in (logged).
    pub config_text: String,
    /// Applies the command-line overrides to a freshly read configuration.
    pub overrides: launch::Overrides,
    /// The sensor calibration from the file; `None`: read from the box (the session starts
    /// once it answers, see [`waiting`]).
    pub calibration: Option<netft::Calibration>,
    /// The FRI socket's bound address (shown by `status`).
    pub fri_bind: Option<std::net::SocketAddr>,
}

/// How the side thread ended.
#[derive(Debug, Clone)]
pub struct SideOutcome {
    /// Log files written.
    pub log_files: Vec<PathBuf>,
    /// Why logging stopped early, if it did.
    pub log_error: Option<String>,
}

/// A running side thread.
#[derive(Debug)]
pub struct SideHandle {
    /// The thread; joins when the RT loop has ended and the log is finished.
    pub thread: std::thread::JoinHandle<SideOutcome>,
    /// Shared state (status).
    pub state: Arc<Mutex<SideState>>,
    /// Commands to the RT thread.
    pub commands: Sender<RtCommand>,
    /// RT counters.
    pub monitor: Arc<Monitor>,
    /// The address the live view listens on (port 0 in `live.bind` resolved), if it serves.
    pub live_addr: Option<std::net::SocketAddr>,
}

/// Starts the side thread on the bound control socket ([`control_socket::bind`], done before
/// anything else starts so that a bad `control_socket.path` refuses the start at once).
///
/// # Errors
/// Building the runtime or the thread failed.
pub fn start(
    settings: SideSettings,
    rt: RtHandles,
    listener: std::os::unix::net::UnixListener,
) -> anyhow::Result<SideHandle> {
    let mut side_state = SideState::new(&settings.config, settings.fri_bind);
    let live = start_live(&settings.config, &mut side_state.live);
    let live_addr = live.as_ref().map(|l| l.addr);
    let state = Arc::new(Mutex::new(side_state));
    let commands = rt.commands.clone();
    let monitor = rt.monitor.clone();
    let thread_state = state.clone();
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .thread_stack_size(SIDE_STACK_BYTES)
        .build()?;
    let thread = std::thread::Builder::new()
        .name("dq-side".into())
        .stack_size(SIDE_STACK_BYTES)
        .spawn(move || runtime.block_on(side_main(settings, rt, listener, thread_state, live)))?;
    Ok(SideHandle {
        thread,
        state,
        commands,
        monitor,
        live_addr,
    })
}

/// Starts the live view if `[live]` enables it; a failure (the address in use) leaves the
/// daemon running without it, with the reason in `status`.
fn start_live(config: &Config, status: &mut live::LiveStatus) -> Option<live::Live> {
    match live::start(&config.live) {
        Ok(Some(l)) => {
            if !l.addr.ip().is_loopback() {
                // The operator's explicit choice (docs/operations.md): said once, loudly.
                tracing::warn!(
                    "live view on {}: not loopback, and the protocol has no authentication: every host that reaches it can watch the robot",
                    l.addr
                );
            }
            tracing::info!(
                "live view: {} (Foxglove: Open connection)",
                live::url(l.addr)
            );
            status.addr = Some(l.addr);
            status.stats = l.stats.clone();
            Some(l)
        }
        Ok(None) => None,
        Err(e) => {
            tracing::warn!("{e}; running without the live view");
            status.error = Some(e);
            None
        }
    }
}

/// Stack of the side thread (and of any blocking thread tokio would start): the log writer,
/// the control socket and the reload run here. Under `mlockall` all of it is resident, so it
/// is sized rather than left at the 2 MiB default.
const SIDE_STACK_BYTES: usize = 1024 * 1024;

async fn side_main(
    settings: SideSettings,
    rt: RtHandles,
    listener: std::os::unix::net::UnixListener,
    state: Arc<Mutex<SideState>>,
    live: Option<live::Live>,
) -> SideOutcome {
    let outcome = side_loop(settings, rt, listener, state, live.as_ref()).await;
    if let Some(l) = live {
        l.stop();
    }
    outcome
}

async fn side_loop(
    mut settings: SideSettings,
    rt: RtHandles,
    listener: std::os::unix::net::UnixListener,
    state: Arc<Mutex<SideState>>,
    live: Option<&live::Live>,
) -> SideOutcome {
    let RtHandles {
        thread: rt_thread,
        commands,
        records,
        events,
        monitor,
        go,
    } = rt;
    let notifier = notify::Notifier::from_env();
    let tap = live.map(|l| l.tap.clone() as Arc<dyn telemetry::MessageTap>);
    // One reader of the box's page for the whole run: the wait below and the re-checks.
    let reader = match settings.calibration {
        Some(_) => None,
        None => match liveness::CalibrationReader::start(
            settings.config.network.sensor_http,
            launch::xml_fallback(&settings.config),
        ) {
            Ok(r) => Some(r),
            Err(e) => {
                tracing::error!("cannot start the calibration reader: {e}; stopping");
                return SideOutcome {
                    log_files: Vec::new(),
                    log_error: None,
                };
            }
        },
    };
    let mut wait = match settings.calibration {
        Some(_) => None,
        None => Some(waiting::CalibrationWait::new(
            settings.config.network.sensor_http,
        )),
    };
    let mut reader = reader;
    let (mut logger, mut liveness) = match settings.calibration {
        Some(calibration) => {
            let (l, v) = begin_session(&settings, calibration, None, &go, tap.clone());
            (l, Some(v))
        }
        None => (log::Logger::idle(), None),
    };
    let mut log_error = logger.error();
    let mut log_files = logger.path_count();
    let socket_stats = state
        .lock()
        .map(|mut s| {
            s.log_files = logger.paths();
            s.log_error.clone_from(&log_error);
            s.control_socket.clone()
        })
        .unwrap_or_default();
    let plan_ids = std::sync::Arc::new(motion_requests::PlanIds::default());
    stream::start(&settings.config.motion, &monitor, &commands, &state);
    let listener = match tokio::net::UnixListener::from_std(listener) {
        Ok(l) => Some(l),
        Err(e) => {
            tracing::error!("control socket unusable: {e}");
            None
        }
    };
    let mut backoff = AcceptBackoff::default();
    // The daemon's own user: the socket is ours, just bound (its operator places, see
    // `control_socket`).
    let socket_owner = {
        use std::os::unix::fs::MetadataExt as _;
        std::fs::metadata(&settings.config.control_socket.path)
            .ok()
            .map(|m| m.uid())
    };
    let (mut hup, mut term, mut int) = match (
        signal(SignalKind::hangup()),
        signal(SignalKind::terminate()),
        signal(SignalKind::interrupt()),
    ) {
        (Ok(h), Ok(t), Ok(i)) => (h, t, i),
        _ => {
            tracing::error!("cannot install signal handlers; stopping");
            let _ = commands.send(RtCommand::Shutdown);
            let _ = rt_thread.join();
            return logger.finish();
        }
    };
    // Ready as soon as the daemon answers: while it waits for the box, `status` and
    // `systemctl status` say so.
    let first_status = match &wait {
        Some(w) => w.status().text(),
        None => format!("running; FRI on {}", settings.config.network.fri_bind),
    };
    notifier.notify(&format!("READY=1\nSTATUS={first_status}"));
    let watchdog = notify::watchdog_interval();
    let mut last_watchdog = Instant::now();
    let mut last_heartbeat = 0u64;
    let mut last_status = Instant::now();
    let mut tick = tokio::time::interval(DRAIN_EVERY);
    let mut clock = ClockWatch::new();
    let mut notes = logger.notes().clone();
    loop {
        tokio::select! {
            _ = tick.tick() => {
                if let Some(w) = wait.as_mut() {
                    let read = reader.as_ref().and_then(|r| w.poll(r));
                    let shown = read.is_none().then(|| w.status().clone());
                    if let Ok(mut s) = state.lock() {
                        s.waiting = shown;
                    }
                    if let Some(calibration) = read {
                        tracing::info!(
                            "the Net F/T box at {} answered: counts per force {}, per torque {}; starting the session",
                            settings.config.network.sensor_http,
                            calibration.counts_per_force,
                            calibration.counts_per_torque
                        );
                        wait = None;
                        let (l, v) = begin_session(&settings, calibration, reader.take(), &go, tap.clone());
                        logger = l;
                        liveness = Some(v);
                        if let Ok(mut st) = state.lock() {
                            st.log_files = logger.paths();
                            st.log_error = logger.error();
                        }
                    }
                }
                logger.drain(&records, &events, &monitor);
                if let Some(step_s) = clock.poll() {
                    logger.clock_stepped(step_s);
                }
                if *logger.notes() != notes {
                    notes = logger.notes().clone();
                    if let Ok(mut s) = state.lock() {
                        s.notes = notes.clone();
                    }
                }
                if logger.error() != log_error || logger.path_count() != log_files {
                    // Every part: a rotation or a log resumed after a loss adds one.
                    log_error = logger.error();
                    log_files = logger.path_count();
                    if let Ok(mut s) = state.lock() {
                        s.log_error.clone_from(&log_error);
                        s.log_files = logger.paths();
                    }
                }
                let snap = monitor.snapshot();
                if let Some(l) = liveness.as_mut() {
                    l.tick(&snap, &commands);
                }
                let heartbeat = snap.cycles + snap.receive_timeouts;
                // While waiting for the box the loop has not started: the side thread's own
                // tick is what the watchdog sees then.
                if let Some(period) = watchdog
                    && last_watchdog.elapsed() >= period
                    && (heartbeat != last_heartbeat || wait.is_some())
                {
                    notifier.notify("WATCHDOG=1");
                    last_watchdog = Instant::now();
                    last_heartbeat = heartbeat;
                }
                if notifier.enabled() && last_status.elapsed() >= Duration::from_secs(1) {
                    last_status = Instant::now();
                    let text = match &wait {
                        Some(w) => w.status().text(),
                        None => status::one_line(&snap),
                    };
                    notifier.notify(&format!("STATUS={text}"));
                }
                if rt_thread.is_finished() || RtState::from_code(snap.state) == RtState::Stopped {
                    break;
                }
            }
            _ = hup.recv() => {
                let outcome = reload_config(&mut settings, &commands);
                logger.reload(&outcome, &settings.config_text, &settings.config);
                if outcome.accepted {
                    tracing::info!(notice = true, "reload: {}", outcome.message);
                } else {
                    tracing::warn!("reload: {}", outcome.message);
                }
                if let Ok(mut s) = state.lock() {
                    if outcome.accepted {
                        s.set_gains(&settings.config);
                    }
                    s.last_reload = Some(outcome);
                }
            }
            _ = term.recv() => request_stop(&commands, &notifier, "SIGTERM"),
            _ = int.recv() => request_stop(&commands, &notifier, "SIGINT"),
            accepted = accept(listener.as_ref(), backoff.resume_at) => match accepted {
                Ok(stream) => {
                    backoff.succeeded();
                    let operator = control_socket::is_operator(&stream, socket_owner);
                    match control_socket::admit(&socket_stats, operator) {
                        Some((place, ticket)) => {
                            let ctx = control_socket::Context {
                                monitor: monitor.clone(),
                                state: state.clone(),
                                commands: commands.clone(),
                                tare_samples: settings.config.sensor.conditioning.tare_samples,
                                plan_ids: plan_ids.clone(),
                            };
                            tokio::spawn(control_socket::serve(
                                stream,
                                ctx,
                                socket_stats.clone(),
                                place,
                                ticket,
                            ));
                        }
                        None => control_socket::refuse(&stream, &socket_stats),
                    }
                }
                Err(e) => backoff.failed(&e, &socket_stats),
            }
        }
    }
    let _ = rt_thread.join();
    logger.drain(&records, &events, &monitor);
    notifier.notify("STOPPING=1");
    let outcome = logger.finish();
    if let Ok(mut s) = state.lock() {
        s.log_files = outcome.log_files.clone();
    }
    outcome
}

/// Starts the session once the sensor calibration is known: the RT loop (sent its settings,
/// with the configuration in force: a reload while waiting changed it), the log, and the
/// peers' liveness (with the box's reader for re-checks).
fn begin_session(
    settings: &SideSettings,
    calibration: netft::Calibration,
    reader: Option<liveness::CalibrationReader>,
    go: &Sender<crate::rt::RtSettings>,
    tap: Option<Arc<dyn telemetry::MessageTap>>,
) -> (log::Logger, liveness::Liveness) {
    let config = &settings.config;
    let session_info = crate::session_info::to_map(config.robot.krl, &calibration);
    let _ = go.send(crate::rt::RtSettings::new(config.clone(), calibration));
    let logger = log::Logger::start(config, &settings.config_text, &session_info, tap);
    (logger, liveness::Liveness::new(calibration, reader))
}

/// The next connection, not before `resume_at` (a deadline, not a pause: the future is made
/// anew whenever another branch of the side loop runs).
async fn accept(
    listener: Option<&tokio::net::UnixListener>,
    resume_at: Option<tokio::time::Instant>,
) -> std::io::Result<tokio::net::UnixStream> {
    let Some(l) = listener else {
        return std::future::pending().await;
    };
    if let Some(at) = resume_at {
        tokio::time::sleep_until(at).await;
    }
    l.accept().await.map(|(s, _)| s)
}

/// Pauses between failed `accept`s (EMFILE, ENFILE: the pending connection stays queued, so
/// retrying at once would spin).
#[derive(Debug, Default)]
struct AcceptBackoff {
    pause: Option<Duration>,
    resume_at: Option<tokio::time::Instant>,
}

impl AcceptBackoff {
    fn succeeded(&mut self) {
        self.pause = None;
        self.resume_at = None;
    }

    fn failed(&mut self, e: &std::io::Error, stats: &control_socket::Stats) {
        let n = stats
            .accept_errors
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if n == 0 {
            // Once: a flood would otherwise fill the journal.
            tracing::warn!(
                "control socket: accept failed ({e}); pausing accepts, counted in status control_socket.accept_errors"
            );
        }
        let next = self
            .pause
            .map_or(control_socket::ACCEPT_BACKOFF_MIN, |p| p * 2);
        let pause = next.min(control_socket::ACCEPT_BACKOFF_MAX);
        self.pause = Some(pause);
        self.resume_at = Some(tokio::time::Instant::now() + pause);
    }
}

fn request_stop(commands: &Sender<RtCommand>, notifier: &notify::Notifier, why: &str) {
    tracing::info!("{why}: decelerating to a hold and leaving command mode");
    notifier.notify("STOPPING=1\nSTATUS=stopping");
    let _ = commands.send(RtCommand::Shutdown);
}

/// The command a reload sends to the RT thread for a planned update ([`reload::plan`] of the
/// running and the new configuration). Pure, so `replay --verify` rebuilds the very same
/// command from the logged config snapshots.
pub fn update_command(update: &reload::LiveUpdate, new: &Config) -> RtCommand {
    RtCommand::Update {
        gains: update.gains,
        safety: safety_config(&update.limits, &new.robot.model),
        filtering: crate::rt::sensor_filtering(&update.conditioning),
        ramp_s: update.ramp_s,
    }
}

/// Re-reads and validates the whole file; sends live changes (ramped); refuses restart keys.
fn reload_config(settings: &mut SideSettings, commands: &Sender<RtCommand>) -> ReloadOutcome {
    let refused = |message: String| ReloadOutcome {
        accepted: false,
        message,
        changed: Vec::new(),
    };
    let Some(path) = settings.config_path.clone() else {
        return refused("no configuration file to re-read (started without --config)".into());
    };
    let text = match Config::read_text(&path) {
        Ok(t) => t,
        Err(e) => return refused(format!("{e}\nold gains kept")),
    };
    let new = match Config::from_toml_str(&text, &path.display().to_string()) {
        Ok(c) => settings.overrides.apply(c),
        Err(e) => return refused(format!("{e}\nold gains kept")),
    };
    let update = match reload::plan(&settings.config, &new) {
        Ok(u) => u,
        Err(keys) => {
            return refused(format!(
                "{}; old gains kept",
                reload::refusal_message(&keys)
            ));
        }
    };
    if update.is_empty() {
        return ReloadOutcome {
            accepted: true,
            message: "no changes".into(),
            changed: Vec::new(),
        };
    }
    // The text as the log records it; before the update is sent, so a failure changes nothing.
    let text = match settings.overrides.logged_text(&text, settings.fri_bind) {
        Ok(t) => t,
        Err(e) => return refused(format!("{e:#}; old gains kept")),
    };
    if commands.send(update_command(&update, &new)).is_err() {
        return refused("the RT thread has stopped".into());
    }
    let changed: Vec<String> = update.changed.iter().map(|k| (*k).to_owned()).collect();
    settings.config = new;
    settings.config_text = text;
    ReloadOutcome {
        accepted: true,
        message: format!(
            "applied {} over {} s: {}",
            changed.len(),
            update.ramp_s,
            changed.join(", ")
        ),
        changed,
    }
}
