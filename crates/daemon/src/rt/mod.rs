//! The RT thread (docs/architecture.md, "One cycle"): paced by the FRI receive, one
//! measurement in, one command out, one [`CycleRecord`] pushed to the side thread. Everything
//! it needs is built here, before the loop; the loop itself ([`cycle`]) does not allocate,
//! lock or block except in the one receive.

mod arrival;
pub mod core;
mod cycle;
mod derive;
pub mod idle_poll;
pub mod monitor;
mod record;
mod sources;
mod watch;
/// The OS calls of real-time operation, shared with the emulator.
pub use rt_sys as sys;

use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;
use std::thread::JoinHandle;
use std::time::Duration;

use control::Gains;
use control::safety::SafetyConfig;
use crossbeam_channel::{Receiver, Sender, bounded};
use telemetry::{CycleRecord, Event};

use crate::config::{Config, SafetyLimits};
pub use derive::{SensorFiltering, sensor_filtering};
pub use monitor::{Monitor, MonitorSnapshot, RtState};

thread_local! {
    static IN_RT_LOOP: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// True on the RT thread while its loop runs (for allocation checks: a counting allocator in
/// a test counts only where this holds).
pub fn in_rt_loop() -> bool {
    IN_RT_LOOP.try_with(std::cell::Cell::get).unwrap_or(false)
}

fn set_in_rt_loop(on: bool) {
    let _ = IN_RT_LOOP.try_with(|c| c.set(on));
}

/// Records buffered between the RT and the side thread: 2 s at 1 kHz, 10 s at 5 ms, for a
/// disk that stalls. Under `mlockall` the whole buffer is resident (about 1 kB a record).
pub const LOG_CHANNEL_CAPACITY: usize = 2048;
/// Stack of the RT thread. The cycle keeps its matrices on the stack (fixed-size nalgebra
/// types) but nests shallowly; under `mlockall` every byte of a stack is resident, so the
/// default 2 MiB would cost 2 MiB of RAM. The debug-build tests run the same loop with it.
pub const RT_STACK_BYTES: usize = 512 * 1024;
/// Events buffered (faults, mode changes).
pub const EVENT_CHANNEL_CAPACITY: usize = 256;

/// Which measurements count as the robot's: the configured address, and a port if one is
/// pinned (`--robot-address IP:PORT`; on loopback every sender shares the address).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RobotFilter {
    /// The KRC's address.
    pub ip: IpAddr,
    /// Its source port, if pinned.
    pub port: Option<u16>,
}

impl RobotFilter {
    /// Whether `source` is the robot.
    pub fn accepts(&self, source: &SocketAddr) -> bool {
        source.ip() == self.ip && self.port.is_none_or(|p| p == source.port())
    }
}

pub use crate::config::KrlChoice;

/// Side -> RT.
#[derive(Debug, Clone, Copy)]
// Gains travel by value: boxing them would put a heap free on the RT thread.
#[allow(clippy::large_enum_variant)]
pub enum RtCommand {
    /// New gains and limits, blended in over `ramp_s`.
    Update {
        /// Validated gains.
        gains: Gains,
        /// Supervisor bounds.
        safety: SafetyConfig,
        /// Sensor filter and deadband (applied at once, without a step).
        filtering: SensorFiltering,
        /// Ramp, s.
        ramp_s: f64,
    },
    /// Tare the sensor (average `samples` new records).
    Tare {
        /// Records to average.
        samples: u32,
    },
    /// Clear a latched fault.
    ClearFault,
    /// Decelerate to a hold, leave command mode, end the loop.
    Shutdown,
    /// The sensor came back with another calibration than the running one: latch a
    /// `calibration` fault (counts per force as the fault's value and limit).
    CalibrationMismatch {
        /// Counts per force and per torque in use.
        running: [f64; 2],
        /// Counts per force and per torque the box reports now.
        found: [f64; 2],
    },
    /// Measurements arrive at another rate than the sample time they announce (the RT
    /// shell's arrival watch): latch an `arrival_rate` fault (mean period as its value, the
    /// announced sample time as its limit).
    ArrivalRate {
        /// Mean time between measurements over the window checked, s.
        mean_period_s: f64,
        /// The sample time the measurements announce, s.
        announced_s: f64,
    },
    /// An input that moves the desired pose (a waypoint of a plan, a stop, a streamed
    /// sample); its `after_cycles` is filled in when it is applied.
    Motion(telemetry::MotionInput),
}

/// Channels and shared state of a running RT thread.
#[derive(Debug)]
pub struct RtHandles {
    /// The thread (returns when the loop ends).
    pub thread: JoinHandle<()>,
    /// Commands to the loop.
    pub commands: Sender<RtCommand>,
    /// One record per cycle.
    pub records: Receiver<CycleRecord>,
    /// Events.
    pub events: Receiver<Event>,
    /// Published counters.
    pub monitor: Arc<Monitor>,
    /// The loop's settings, once the sensor calibration is known: the loop starts when they
    /// arrive (dropping this sender ends the thread). See [`start`].
    pub go: Sender<RtSettings>,
}

/// Why the RT thread did not start.
#[derive(Debug, thiserror::Error)]
pub enum RtStartError {
    /// A socket could not be set up.
    #[error("{what}: {source}")]
    Socket {
        /// Which socket and step.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// `realtime.require = true` and one real-time setting failed.
    #[error(
        "realtime.require = true and {setting} failed: {reason} (set realtime.require = false to run without it)"
    )]
    Realtime {
        /// `SCHED_FIFO priority N`, `CPU affinity N` or `mlockall`.
        setting: String,
        /// The OS error.
        reason: String,
    },
    /// The sensor or controller could not be configured.
    #[error("{0}")]
    Setup(String),
}

/// Everything the loop is built from.
#[derive(Debug, Clone)]
pub struct RtSettings {
    /// Validated configuration (overrides applied).
    pub config: Config,
    /// Robot source filter.
    pub robot: RobotFilter,
    /// KRL convention.
    pub krl: KrlChoice,
    /// Sensor calibration (from the box or the file).
    pub calibration: netft::Calibration,
}

impl RtSettings {
    /// The loop of `config` (robot filter and KRL convention from its `[network]` and
    /// `[robot]`) with `calibration`.
    pub fn new(config: Config, calibration: netft::Calibration) -> Self {
        Self {
            robot: RobotFilter {
                ip: config.network.robot_address,
                port: config.network.robot_port,
            },
            krl: config.robot.krl,
            config,
            calibration,
        }
    }
}

/// The supervisor's bounds from the configuration.
pub fn safety_config(limits: &SafetyLimits, robot: &kinematics::Lwr4) -> SafetyConfig {
    let l = robot.limits();
    SafetyConfig {
        position_lower: l.position_lower.into(),
        position_upper: l.position_upper.into(),
        position_margin: limits.joint_position_margin,
        joint_velocity: limits.joint_velocity.into(),
        joint_acceleration: limits.joint_acceleration.into(),
        max_translation: limits.max_translation_m,
        max_rotation: limits.max_rotation_rad,
        max_force: limits.max_force_n,
        max_torque: limits.max_torque_nm,
        hold_deceleration: limits.hold_deceleration,
    }
}

/// Bound sockets of the RT thread.
#[derive(Debug)]
pub struct RtSockets {
    /// FRI (blocking with a timeout, kernel timestamps).
    pub fri: UdpSocket,
    /// RDT (non-blocking).
    pub netft: UdpSocket,
}

/// How long the FRI receive waits (4 sample times, at least 2 ms): the loop wakes up at least
/// this often to judge the robot's silence and service the sensor.
pub(crate) fn receive_timeout(sample_time_s: f64) -> Duration {
    Duration::from_secs_f64((4.0 * sample_time_s).max(0.002))
}

impl RtSockets {
    /// Binds both sockets.
    ///
    /// # Errors
    /// Binding or configuring either socket.
    pub fn bind(config: &Config) -> Result<Self, RtStartError> {
        let err =
            |what: String| move |source: std::io::Error| RtStartError::Socket { what, source };
        let n = &config.network;
        let fri = UdpSocket::bind(n.fri_bind)
            .map_err(err(format!("binding network.fri_bind {}", n.fri_bind)))?;
        sys::enable_timestamps(&fri)
            .map_err(std::io::Error::from)
            .map_err(err("SO_TIMESTAMPNS on the FRI socket".into()))?;
        let timeout = receive_timeout(config.robot.sample_time_s);
        fri.set_read_timeout(Some(timeout))
            .map_err(err("SO_RCVTIMEO on the FRI socket".into()))?;
        let netft = UdpSocket::bind(n.sensor_bind).map_err(err(format!(
            "binding network.sensor_bind {}",
            n.sensor_bind
        )))?;
        netft
            .set_nonblocking(true)
            .map_err(err("non-blocking RDT socket".into()))?;
        Ok(Self { fri, netft })
    }

    /// The FRI socket's bound address.
    pub fn fri_addr(&self) -> Option<SocketAddr> {
        self.fri.local_addr().ok()
    }
}

/// Applies SCHED_FIFO, affinity and mlockall on the calling thread. With `require`, the
/// first failure is an error naming it; without, failures are warnings (returned).
///
/// # Errors
/// [`RtStartError::Realtime`] when required and one failed.
pub fn apply_realtime(config: &crate::config::RealtimeConfig) -> Result<Vec<String>, RtStartError> {
    let mut failures = Vec::new();
    #[allow(clippy::type_complexity)]
    let steps: [(String, Box<dyn Fn() -> Result<(), sys::Error> + '_>); 3] = [
        (
            format!("SCHED_FIFO priority {}", config.priority),
            Box::new(|| sys::set_fifo(config.priority)),
        ),
        (
            format!("CPU affinity {}", config.cpu),
            Box::new(|| sys::set_affinity(config.cpu)),
        ),
        (
            "mlockall".to_owned(),
            Box::new(|| {
                if config.lock_memory {
                    sys::lock_memory()
                } else {
                    Ok(())
                }
            }),
        ),
    ];
    for (setting, step) in steps {
        if let Err(e) = step() {
            if config.require {
                return Err(RtStartError::Realtime {
                    setting,
                    reason: e.to_string(),
                });
            }
            failures.push(format!("{setting} failed: {e}"));
        }
    }
    Ok(failures)
}

/// Starts the idle poller when `realtime.idle_poll` asks for it; a refusal is an error with
/// `require`, else a warning and no poller.
///
/// # Errors
/// [`RtStartError::Realtime`] when required and the poller could not be set up.
fn start_idle_poll(
    config: &crate::config::RealtimeConfig,
    warnings: &mut Vec<String>,
) -> Result<Option<idle_poll::IdlePoller>, RtStartError> {
    if !config.idle_poll {
        return Ok(None);
    }
    match idle_poll::IdlePoller::start(config.cpu) {
        Ok(poller) => Ok(Some(poller)),
        Err(e) => {
            let setting = format!("idle poller (SCHED_IDLE on CPU {})", config.cpu);
            if config.require {
                return Err(RtStartError::Realtime {
                    setting,
                    reason: e.to_string(),
                });
            }
            warnings.push(format!("{setting} failed: {e}"));
            Ok(None)
        }
    }
}

/// Starts the RT thread. Real-time setup (`realtime`) happens on the thread itself; its
/// outcome is returned here before the loop runs (so `require = true` refuses to start). The
/// thread then waits for the loop's settings on [`RtHandles::go`] (sent once the sensor
/// calibration is known; meanwhile the monitor's state stays `starting` and nothing is sent
/// to the KRC) or for [`RtCommand::Shutdown`]; a loop that cannot be built from them ends the
/// thread with an error on the journal.
///
/// # Errors
/// Real-time setup (when required) failed.
pub fn start(
    realtime: &crate::config::RealtimeConfig,
    sockets: RtSockets,
) -> Result<RtHandles, RtStartError> {
    let realtime_config = *realtime;
    let (go, go_rx) = bounded::<RtSettings>(1);
    // A whole plan (up to 63 waypoints) and a burst of streamed samples fit.
    let (commands, commands_rx) = bounded::<RtCommand>(256);
    let (records_tx, records) = bounded::<CycleRecord>(LOG_CHANNEL_CAPACITY);
    let (events_tx, events) = bounded::<Event>(EVENT_CHANNEL_CAPACITY);
    let monitor = Arc::new(Monitor::default());
    let (setup_tx, setup_rx) = bounded::<Result<Vec<String>, RtStartError>>(1);
    let thread_monitor = monitor.clone();
    let thread = std::thread::Builder::new()
        .name("dq-rt".into())
        .stack_size(RT_STACK_BYTES)
        .spawn(move || {
            let realtime = apply_realtime(&realtime_config);
            // Held for the loop's lifetime; dropping it stops the spinning thread.
            let realtime = realtime.and_then(|mut warnings| {
                start_idle_poll(&realtime_config, &mut warnings).map(|poller| (poller, warnings))
            });
            let (poller, warnings) = match realtime {
                Ok(r) => r,
                Err(e) => {
                    let _ = setup_tx.send(Err(e));
                    return;
                }
            };
            let _ = setup_tx.send(Ok(warnings));
            let Some(settings) = await_settings(&go_rx, &commands_rx) else {
                thread_monitor.state.store(RtState::Stopped as u64, Relaxed);
                return;
            };
            let channels = cycle::Channels {
                commands: commands_rx,
                records: records_tx,
                events: events_tx,
            };
            match cycle::RtLoop::new(settings, sockets, channels, thread_monitor.clone()) {
                Ok(mut rt_loop) => {
                    set_in_rt_loop(true);
                    rt_loop.run();
                    set_in_rt_loop(false);
                }
                Err(e) => {
                    tracing::error!("cannot start the control loop: {e}");
                    thread_monitor.state.store(RtState::Stopped as u64, Relaxed);
                }
            }
            drop(poller);
        })
        .map_err(|e| RtStartError::Setup(format!("spawning the RT thread: {e}")))?;
    match setup_rx.recv() {
        Ok(Ok(warnings)) => {
            for w in warnings {
                tracing::warn!(
                    "real time not available: {w}; running without it (realtime.require = false)"
                );
            }
        }
        Ok(Err(e)) => {
            let _ = thread.join();
            return Err(e);
        }
        Err(_) => {
            let _ = thread.join();
            return Err(RtStartError::Setup(
                "the RT thread ended during setup".into(),
            ));
        }
    }
    Ok(RtHandles {
        thread,
        commands,
        records,
        events,
        monitor,
        go,
    })
}

/// Before the loop: its settings, or `None` on [`RtCommand::Shutdown`] or when the side has
/// gone. The side sends no other command before the loop runs (it refuses them while waiting,
/// and a reload then only changes the settings it will send).
fn await_settings(go: &Receiver<RtSettings>, commands: &Receiver<RtCommand>) -> Option<RtSettings> {
    loop {
        crossbeam_channel::select! {
            recv(go) -> s => return s.ok(),
            recv(commands) -> c => match c {
                Ok(RtCommand::Shutdown) | Err(_) => return None,
                Ok(_) => {}
            },
        }
    }
}
