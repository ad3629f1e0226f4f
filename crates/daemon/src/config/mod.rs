//! The daemon's configuration: TOML schema, validation (every error names its key and line),
//! the validated [`Config`], the derived behaviour `check-config` prints, and the reload
//! classification (which keys are live, which need a restart).
//!
//! Reading deserialises the file with serde into typed keys that keep their spans, a value of
//! the wrong type held as its reason instead of stopping the reading; a walk of the parsed
//! document finds unknown and missing keys. One validation pass then collects *every* problem,
//! each with its key and line.
//! Units are SI (m, rad, s, N, Nm, kg) unless the key says otherwise.

mod error;
mod file;
mod gains;
mod keys;
mod validate;

pub mod derived;
pub mod physical;
pub mod reload;
pub mod schema;

use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};

use dq::{DualQuaternion, Quaternion, Vector3, Vector7};

pub use error::{ConfigErrors, ConfigIssue};
pub use file::QUATERNION_UNIT_TOLERANCE;

/// The configuration file shipped in `config/dq-admittance.toml` (the paper's gains).
pub const SHIPPED_CONFIG: &str = include_str!("../../../../config/dq-admittance.toml");

/// A validated configuration: everything the daemon needs, in SI units and typed values.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Where it was read from (a path or the caller's name).
    pub source: String,
    /// `[network]`.
    pub network: NetworkConfig,
    /// `[robot]`.
    pub robot: RobotConfig,
    /// `[sensor]`.
    pub sensor: SensorConfig,
    /// `[admittance]` and `[inner_loop]` and the joint limits of `[limits]`, validated by the
    /// controller's own [`control::Gains::new`].
    pub gains: control::Gains,
    /// `[limits]` (the safety supervisor's; the joint velocity/acceleration limits are also in
    /// `gains`).
    pub limits: SafetyLimits,
    /// `[desired_pose]`.
    pub desired_pose: DesiredPose,
    /// `[reload]`.
    pub reload: ReloadConfig,
    /// `[realtime]`.
    pub realtime: RealtimeConfig,
    /// `[control_socket]`.
    pub control_socket: ControlSocketConfig,
    /// `[logging]`.
    pub logging: LoggingConfig,
    /// `[live]`.
    pub live: LiveConfig,
    /// `[motion]` (every key optional).
    pub motion: MotionConfig,
    /// Line (1-based) of each key in the file, for messages about it later (reload).
    pub key_lines: std::collections::BTreeMap<&'static str, usize>,
}

/// The KRL program convention on the KRC (`robot.krl`, `--krl`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum KrlChoice {
    /// KRL enters command mode by itself; leaving it is the KRC's fallback.
    #[default]
    Auto,
    /// Stanford request/acknowledge: we ask for command mode and ask to leave it.
    Stanford,
}

impl KrlChoice {
    /// The name in the file and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Stanford => "stanford",
        }
    }
}

/// `[network]`: UDP endpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetworkConfig {
    /// Local address the FRI measurement packets arrive on.
    pub fri_bind: SocketAddr,
    /// The KRC's address; packets from any other source are ignored.
    pub robot_address: IpAddr,
    /// The KRC's source port when `robot_address` gives one (`IP:PORT`): packets from other
    /// ports of that address are ignored too (needed on loopback, where every sender has the
    /// same address).
    pub robot_port: Option<u16>,
    /// Net F/T RDT endpoint (UDP, normally port 49152).
    pub sensor_address: SocketAddr,
    /// Net F/T web server (calibration XML).
    pub sensor_http: SocketAddr,
    /// Local address of the RDT socket (port 0: the OS picks).
    pub sensor_bind: SocketAddr,
}

/// `[robot]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Expected FRI sample time (s).
    pub sample_time_s: f64,
    /// The KRL program's convention.
    pub krl: KrlChoice,
    /// Tool frame in the flange frame (unit dual quaternion).
    pub tool: DualQuaternion,
    /// Effector in the last DH frame: flange (0.078 m along z) then `tool`.
    pub effector: DualQuaternion,
    /// The LWR4+ model with that effector.
    pub model: kinematics::Lwr4,
}

/// `[sensor] calibration`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Calibration {
    /// Read counts-per-unit from the box's `netftapi2.xml` at start.
    Auto,
    /// Use these counts per N and per Nm.
    Explicit {
        /// Counts per newton.
        counts_per_force: f64,
        /// Counts per newton metre.
        counts_per_torque: f64,
    },
}

/// `[sensor] tare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TarePolicy {
    /// Only when the operator asks (`dq-admittance tare`).
    OnRequest,
    /// Before command mode starts (arm still, tool attached, no contact), and on request.
    AtStart,
}

/// `[sensor] deadband_mode` (the netft conditioner's modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeadbandMode {
    /// Inside: 0; outside: shrunk towards 0 by the band (continuous).
    Shrink,
    /// Inside: 0; outside: unchanged.
    Zero,
}

/// The live part of the sensor conditioning (changeable on reload).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditioning {
    /// 2nd-order Butterworth cutoff (Hz); `None` disables the filter (`filter_cutoff_hz = 0`).
    pub low_pass_cutoff_hz: Option<f64>,
    /// Deadband half-width on each force axis (N); 0 disables it.
    pub deadband_force_n: f64,
    /// Deadband half-width on each torque axis (Nm).
    pub deadband_torque_nm: f64,
    /// Deadband mode.
    pub deadband_mode: DeadbandMode,
    /// When to tare.
    pub tare: TarePolicy,
    /// Samples averaged by a tare.
    pub tare_samples: u32,
}

/// `[sensor]`: plain data the daemon maps onto the netft conditioner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Counts-per-unit source.
    pub calibration: Calibration,
    /// RDT output rate the box is configured for (Hz).
    pub rdt_rate_hz: u32,
    /// Sensor frame rotation relative to the flange (unit quaternion).
    pub mount_rotation: Quaternion,
    /// Sensor frame origin in the flange frame (m).
    pub mount_translation_m: Vector3,
    /// Mass of the tool carried by the sensor (kg); 0 disables gravity compensation.
    pub tool_mass_kg: f64,
    /// Tool centre of mass in the sensor frame (m).
    pub tool_com_m: Vector3,
    /// Filter, deadband and tare policy (live on reload).
    pub conditioning: Conditioning,
    /// No new sample for this long is a stale-sensor fault (s).
    pub stale_after_s: f64,
    /// No valid record for this long: re-send the RDT start request, with a backoff doubling
    /// up to 2 s (s; optional, [`DEFAULT_RESTART_AFTER_S`]).
    pub restart_after_s: f64,
    /// Fault when a raw axis exceeds this multiple of its rated range.
    pub over_range_ratio: f64,
}

/// `sensor.restart_after_s` when the file does not set it, s.
pub const DEFAULT_RESTART_AFTER_S: f64 = 0.1;
/// Largest `sensor.restart_after_s` accepted, s.
pub const MAX_RESTART_AFTER_S: f64 = 10.0;

impl SensorConfig {
    /// `stale_after_s` in whole control cycles (at least 1).
    pub fn stale_after_cycles(&self, sample_time_s: f64) -> u32 {
        let cycles = (self.stale_after_s / sample_time_s - 1e-9).ceil();
        cycles.clamp(1.0, f64::from(u32::MAX)) as u32
    }
}

/// `[limits]`: the safety supervisor's bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyLimits {
    /// Joint velocity saturation (rad/s), per joint.
    pub joint_velocity: Vector7,
    /// Joint acceleration limit (rad/s²), per joint.
    pub joint_acceleration: Vector7,
    /// Margin inside the joint position limits (rad), before the braking distance.
    pub joint_position_margin: f64,
    /// Largest `‖p_r - p_d‖` (m).
    pub max_translation_m: f64,
    /// Largest rotation angle between `x_r` and `x_d` (rad).
    pub max_rotation_rad: f64,
    /// Largest conditioned force norm (N).
    pub max_force_n: f64,
    /// Largest conditioned torque norm (Nm).
    pub max_torque_nm: f64,
    /// Joint deceleration to a hold on a fault (rad/s²).
    pub hold_deceleration: f64,
}

/// `[desired_pose]`: the equilibrium `x_d` of the admittance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DesiredPose {
    /// The effector pose when command mode starts.
    AtStart,
    /// Forward kinematics of a joint configuration (rad); `pose` is its FK with the
    /// configured effector.
    Joints {
        /// Joint positions (rad), FRI order.
        q: [f64; 7],
        /// `FK(q)` in the base frame.
        pose: DualQuaternion,
    },
    /// A fixed pose in the robot base frame.
    Pose(DualQuaternion),
}

/// `[reload]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReloadConfig {
    /// New gains are blended in linearly over this time (s).
    pub ramp_s: f64,
}

/// `[realtime]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeConfig {
    /// Refuse to start unless every real-time setting succeeds.
    pub require: bool,
    /// SCHED_FIFO priority (1..=99).
    pub priority: i32,
    /// CPU the RT thread is pinned to.
    pub cpu: usize,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
    pub lock_memory: bool,
    /// Keep `cpu` from halting between cycles with a `SCHED_IDLE` spinning thread
    /// ([`crate::rt::idle_poll`]); `false` when the key is absent.
    pub idle_poll: bool,
    /// When the answer to a measurement is computed; `on_arrival` when the key is absent
    /// (as every log from before the key existed ran).
    pub answer: AnswerMode,
    /// How the KRC paces its measurements; `sample_time` when the key is absent.
    pub pacing: Pacing,
}

/// `[motion]`: how the desired pose may move, and the streamed reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionConfig {
    /// Speed and acceleration limits of the desired pose (every move, trajectory and stream).
    pub limits: motion::Limits,
    /// Corner of the workspace box with the smallest coordinates, m, base frame: no plan or
    /// streamed sample may take the desired tool point outside the box.
    pub workspace_min_m: dq::Vector3,
    /// Corner with the largest coordinates, m, base frame.
    pub workspace_max_m: dq::Vector3,
    /// Listen for a streamed reference.
    pub stream_enabled: bool,
    /// Where the streamed reference arrives (UDP; loopback by default).
    pub stream_bind: SocketAddr,
    /// A stream silent this long brakes the desired pose to rest, s.
    pub stream_timeout_s: f64,
    /// A sample later than this after it was sent (by the sender's clock, its offset
    /// estimated from the samples) is refused as stale, s.
    pub stream_max_age_s: f64,
    /// Natural frequency of the follower that smooths the stream, rad/s.
    pub stream_natural_frequency_rad_s: f64,
}

impl Default for MotionConfig {
    /// The values when the keys are absent: 0.1 m/s, 0.5 rad/s, 0.25 m/s², 1 rad/s²; a box
    /// of ±0.85 m in x and y and 0.05..1.25 m in z; stream on 127.0.0.1:30300, 0.2 s
    /// timeout, 0.1 s maximum age, 5 rad/s follower.
    fn default() -> Self {
        Self {
            limits: motion::Limits::default(),
            workspace_min_m: dq::Vector3::new(-0.85, -0.85, 0.05),
            workspace_max_m: dq::Vector3::new(0.85, 0.85, 1.25),
            stream_enabled: true,
            stream_bind: SocketAddr::from(([127, 0, 0, 1], 30300)),
            stream_timeout_s: 0.2,
            stream_max_age_s: 0.1,
            stream_natural_frequency_rad_s: motion::DEFAULT_NATURAL_FREQUENCY,
        }
    }
}

impl MotionConfig {
    /// The generator's settings.
    pub fn generator(&self) -> motion::GeneratorSettings {
        motion::GeneratorSettings {
            limits: self.limits,
            natural_frequency: self.stream_natural_frequency_rad_s,
            stream_timeout_s: self.stream_timeout_s,
        }
    }

    /// The first coordinate of `p` (m, base frame) outside the workspace box: its axis
    /// (0 x, 1 y, 2 z), value and the bound it crosses.
    pub fn outside_workspace(&self, p: &dq::Vector3) -> Option<(usize, f64, f64)> {
        (0..3).find_map(|i| {
            // NaN is outside too.
            if p[i].is_nan() || p[i] < self.workspace_min_m[i] {
                Some((i, p[i], self.workspace_min_m[i]))
            } else if p[i] > self.workspace_max_m[i] {
                Some((i, p[i], self.workspace_max_m[i]))
            } else {
                None
            }
        })
    }
}

/// `[realtime] pacing`: how measurements are paced, which decides whether their arrival rate
/// is checked against the sample time they announce.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// One measurement per sample time, as a KRC sends them: arrivals faster or slower than
    /// the announced sample time are counted, and past a bound latch `arrival_rate`.
    #[default]
    SampleTime,
    /// A simulator in lockstep (`fri-emulator --lockstep`) sends the next measurement as soon
    /// as it has the answer, far faster than the sample time: the rate is not checked.
    Lockstep,
}

impl Pacing {
    /// The key's value in the configuration file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::SampleTime => "sample_time",
            Self::Lockstep => "lockstep",
        }
    }
}

/// `[realtime] answer`: when the command sent in answer to a measurement is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AnswerMode {
    /// From this measurement and the newest wrench, between its arrival and the send.
    #[default]
    OnArrival,
    /// In the previous cycle, right after its send, from the measurement and wrench of that
    /// cycle; on arrival only the checks that must see the new measurement run before the
    /// send (one cycle more delay, a shorter answer). Anything those checks reject is
    /// answered as `on_arrival` would.
    Ahead,
}

impl AnswerMode {
    /// The key's value in the configuration file.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::OnArrival => "on_arrival",
            Self::Ahead => "ahead",
        }
    }
}

/// `[control_socket]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControlSocketConfig {
    /// Unix stream socket path (absolute).
    pub path: PathBuf,
}

/// `[logging]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LoggingConfig {
    /// Directory of the MCAP session logs.
    pub dir: PathBuf,
    /// Write logs at all.
    pub enabled: bool,
    /// Start a new file after this many MiB.
    pub rotate_size_mb: u64,
    /// Start a new file after this long (s).
    pub rotate_duration_s: f64,
    /// Rate of the pose (tf) messages in the log (Hz).
    pub tf_rate_hz: f64,
}

/// `[live]`: the live view (Foxglove WebSocket protocol, no authentication).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LiveConfig {
    /// Serve it at all.
    pub enabled: bool,
    /// TCP address it listens on (port 0: the OS picks; `status` shows the bound one). Any
    /// address but loopback lets every host that reaches it watch the robot.
    pub bind: SocketAddr,
}

/// Sections added after logs were first written, with the text that stands for their
/// absence in an older log ([`Config::from_logged_toml`]). Only sections that do not touch
/// the cycle may be added here; one that does changes what a replay can reproduce.
pub const SECTIONS_ADDED_SINCE_FIRST_LOGS: [(&str, &str); 1] =
    [("live", "[live]\nenabled = false\nbind = \"127.0.0.1:0\"\n")];

impl Config {
    /// Parses and validates TOML text; `source_name` names it in messages (a path).
    ///
    /// # Errors
    /// Every problem found (syntax, unknown or missing keys, bad values, failed gain
    /// checks), each with its dotted key and line.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self, ConfigErrors> {
        validate::from_toml_str(text, source_name)
    }

    /// As [`from_toml_str`](Self::from_toml_str), for a `/lwr/config` snapshot of a session
    /// log: a log written before a section existed lacks it, and the sections added since
    /// ([`SECTIONS_ADDED_SINCE_FIRST_LOGS`]) never touch the cycle, so they are filled in
    /// with what that version did (no live view). Errors keep their lines: the filling goes
    /// after the logged text.
    ///
    /// # Errors
    /// As [`from_toml_str`](Self::from_toml_str).
    pub fn from_logged_toml(text: &str, source_name: &str) -> Result<Self, ConfigErrors> {
        let Ok(table) = text.parse::<toml::Table>() else {
            return Self::from_toml_str(text, source_name);
        };
        let mut filled = String::new();
        for (section, body) in SECTIONS_ADDED_SINCE_FIRST_LOGS {
            if !table.contains_key(section) {
                filled.push_str(body);
            }
        }
        if filled.is_empty() {
            return Self::from_toml_str(text, source_name);
        }
        let mut whole = text.to_owned();
        if !whole.ends_with('\n') {
            whole.push('\n');
        }
        whole.push_str(&filled);
        Self::from_toml_str(&whole, source_name)
    }

    /// Reads and validates a file.
    ///
    /// # Errors
    /// As [`from_toml_str`](Self::from_toml_str), or one issue if the file cannot be read.
    pub fn load(path: &Path) -> Result<Self, ConfigErrors> {
        let text = Self::read_text(path)?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The text of a configuration file: a regular file of at most
    /// [`config_file::MAX_BYTES`] (1 MiB), never blocking on a FIFO. Every reader of a
    /// configuration file goes through this (start, reload, `check-config`, `replay --config`).
    ///
    /// # Errors
    /// One issue naming the file and what is wrong with it.
    pub fn read_text(path: &Path) -> Result<String, ConfigErrors> {
        config_file::read(path).map_err(|e| {
            ConfigErrors::single(&e.path, ConfigIssue::new("", None, e.problem.to_string()))
        })
    }

    /// The shipped configuration (the paper's gains), validated.
    ///
    /// # Errors
    /// Only if the shipped file is broken (a test makes sure it is not).
    pub fn shipped() -> Result<Self, ConfigErrors> {
        Self::from_toml_str(SHIPPED_CONFIG, "config/dq-admittance.toml")
    }

    /// The line of `key` in the file it was read from.
    pub fn line_of(&self, key: &str) -> Option<usize> {
        self.key_lines.get(key).copied()
    }
}
