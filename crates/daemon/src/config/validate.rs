//! From TOML text to a validated [`Config`]: every section read, every value checked, the
//! cross-key rules applied, all problems collected.

use control::{AdmittanceLaw, Dissipation, Options};
use dq::{DualQuaternion, Vector3, Vector7};
use kinematics::{JointLimits, Lwr4, flange_effector};

use super::error::ConfigErrors;
use super::gains::{self, GainInputs};
use super::physical::{
    self, COUNTS_PER_UNIT_RANGE, MAX_FORCE_N, MAX_JOINT_ACCELERATION, MAX_JOINT_VELOCITY,
    MAX_OFFSET_M, MAX_OVER_RANGE_RATIO, MAX_STALE_S, MAX_TOOL_MASS_KG, MAX_TORQUE_NM,
    MAX_TRANSLATION_M, ROTATE_DURATION_RANGE_S,
};
use super::reader::{Document, Section, Sink};
use super::{
    Calibration, Conditioning, Config, ControlSocketConfig, DeadbandMode, DesiredPose,
    LoggingConfig, NetworkConfig, RealtimeConfig, ReloadConfig, RobotConfig, SafetyLimits,
    SensorConfig, TarePolicy,
};

/// FRI cycle times the KRC supports (s).
pub(crate) const SAMPLE_TIME_RANGE_S: (f64, f64) = (0.001, 0.1);
/// RDT rates the Net F/T accepts (Hz).
pub(crate) const RDT_RATE_RANGE_HZ: (i64, i64) = (1, 7000);

pub(super) fn from_toml_str(text: &str, source: &str) -> Result<Config, ConfigErrors> {
    let doc = Document::parse(text).map_err(|issues| ConfigErrors {
        source: source.to_owned(),
        issues,
    })?;
    let mut sink = Sink::default();
    doc.check_sections(&mut sink);
    let built = build(&doc, &mut sink, source);
    // The derived behaviour only of a file whose every key passed (it needs them all).
    if let Some(config) = built.as_ref()
        && sink.issues.is_empty()
    {
        physical::check(config, &mut sink);
    }
    let mut issues = sink.issues;
    // File order; problems without a line (missing sections) first.
    issues.sort_by_key(|i| i.line);
    match built {
        Some(config) if issues.is_empty() => Ok(Config {
            key_lines: sink.lines,
            ..config
        }),
        _ => Err(ConfigErrors {
            source: source.to_owned(),
            issues,
        }),
    }
}

/// Reads every section (always all of them, so every problem is found), then combines.
fn build(doc: &Document<'_>, sink: &mut Sink, source: &str) -> Option<Config> {
    let network = network(&mut doc.section("network", sink));
    let robot = robot(&mut doc.section("robot", sink));
    let sample_time = robot.as_ref().map(|r| r.sample_time_s);
    let sensor = sensor(&mut doc.section("sensor", sink), sample_time);
    let mut inputs = GainInputs::default();
    let law = admittance(&mut doc.section("admittance", sink), &mut inputs);
    let inner = inner_loop(&mut doc.section("inner_loop", sink), &mut inputs);
    let limits = limits(&mut doc.section("limits", sink), &mut inputs);
    let desired = desired_pose(&mut doc.section("desired_pose", sink), robot.as_ref());
    let reload = reload(&mut doc.section("reload", sink), sample_time);
    let realtime = realtime(&mut doc.section("realtime", sink));
    let control_socket = control_socket(&mut doc.section("control_socket", sink));
    let logging = logging(&mut doc.section("logging", sink), sample_time);
    if let (Some((law, outer_switching)), Some((dissipation, inner_switching))) = (law, inner) {
        inputs.options = Some(Options {
            law,
            outer_switching,
            inner_switching,
            dissipation,
        });
    }
    let gains = gains::validate(&inputs, sink);
    Some(Config {
        source: source.to_owned(),
        network: network?,
        robot: robot?,
        sensor: sensor?,
        gains: gains?,
        limits: limits?,
        desired_pose: desired?,
        reload: reload?,
        realtime: realtime?,
        control_socket: control_socket?,
        logging: logging?,
        key_lines: Default::default(),
    })
}

fn network(s: &mut Section<'_, '_>) -> Option<NetworkConfig> {
    let fri_bind = s.socket_addr("fri_bind");
    let robot_address = s.ip_addr("robot_address");
    let sensor_address = s.socket_addr("sensor_address");
    let sensor_http = s.socket_addr("sensor_http");
    let sensor_bind = s.socket_addr("sensor_bind");
    if robot_address.is_some_and(|a| a.is_unspecified()) {
        s.error(
            "robot_address",
            "must be the KRC's address, not an unspecified address",
        );
    }
    for (name, addr) in [
        ("sensor_address", sensor_address),
        ("sensor_http", sensor_http),
    ] {
        if let Some(a) = addr {
            if a.ip().is_unspecified() {
                s.error(name, format!("must be the sensor's address, found {a}"));
            } else if a.port() == 0 {
                s.error(name, format!("needs a port other than 0, found {a}"));
            }
        }
    }
    if let Some(a) = fri_bind
        && a.port() == 0
    {
        s.error("fri_bind", "needs the FRI port the KRC sends to (not 0)");
    }
    Some(NetworkConfig {
        fri_bind: fri_bind?,
        robot_address: robot_address?,
        sensor_address: sensor_address?,
        sensor_http: sensor_http?,
        sensor_bind: sensor_bind?,
    })
}

fn robot(s: &mut Section<'_, '_>) -> Option<RobotConfig> {
    let (lo, hi) = SAMPLE_TIME_RANGE_S;
    let sample_time_s = s.number_where(
        "sample_time_s",
        |t| (lo..=hi).contains(&t),
        &format!("must be within {lo}..={hi} s (the KRC's FRI cycle range)"),
    );
    let translation = s.offset::<3>("tool_translation_m", MAX_OFFSET_M, " m");
    let rotation = s.unit_quaternion("tool_rotation");
    let tool = DualQuaternion::from_rotation_translation(rotation?, &translation?);
    let effector = flange_effector() * tool;
    let model = match Lwr4::new(effector) {
        Ok(m) => m,
        Err(e) => {
            s.error(
                "tool_rotation",
                format!("the effector is not a valid frame: {e}"),
            );
            return None;
        }
    };
    Some(RobotConfig {
        sample_time_s: sample_time_s?,
        tool,
        effector,
        model,
    })
}

fn sensor(s: &mut Section<'_, '_>, sample_time: Option<f64>) -> Option<SensorConfig> {
    let mode = s.choice("calibration", &[("auto", false), ("explicit", true)]);
    // Counts are checked whenever present; needed only for "explicit".
    let (lo, hi) = COUNTS_PER_UNIT_RANGE;
    let counts_per_force = s
        .has("counts_per_force")
        .then(|| s.number_in("counts_per_force", lo, hi, " counts/N"))
        .flatten();
    let counts_per_torque = s
        .has("counts_per_torque")
        .then(|| s.number_in("counts_per_torque", lo, hi, " counts/Nm"))
        .flatten();
    let calibration = match mode {
        Some(false) => Some(Calibration::Auto),
        Some(true) => {
            let because = "calibration = \"explicit\"";
            let f = s.require("counts_per_force", because);
            let t = s.require("counts_per_torque", because);
            if f && t {
                counts_per_force
                    .zip(counts_per_torque)
                    .map(|(f, t)| Calibration::Explicit {
                        counts_per_force: f,
                        counts_per_torque: t,
                    })
            } else {
                None
            }
        }
        None => None,
    };
    let (lo, hi) = RDT_RATE_RANGE_HZ;
    let rdt_rate_hz = s.integer("rdt_rate_hz", lo, hi).map(|r| r as u32);
    let mount_rotation = s.unit_quaternion("mount_rotation");
    let mount_translation_m = s.offset::<3>("mount_translation_m", MAX_OFFSET_M, " m");
    let tool_mass_kg = s.number_in("tool_mass_kg", 0.0, MAX_TOOL_MASS_KG, " kg");
    let tool_com_m = s.offset::<3>("tool_com_m", MAX_OFFSET_M, " m");
    let tare = s.choice(
        "tare",
        &[
            ("on_request", TarePolicy::OnRequest),
            ("at_start", TarePolicy::AtStart),
        ],
    );
    let tare_samples = s.integer("tare_samples", 1, 100_000).map(|n| n as u32);
    let cutoff = s.non_negative("filter_cutoff_hz");
    let deadband_force_n = s.number_in("deadband_force_n", 0.0, MAX_FORCE_N, " N");
    let deadband_torque_nm = s.number_in("deadband_torque_nm", 0.0, MAX_TORQUE_NM, " Nm");
    let deadband_mode = s.choice(
        "deadband_mode",
        &[
            ("shrink", DeadbandMode::Shrink),
            ("zero", DeadbandMode::Zero),
        ],
    );
    // Longer would in effect turn the stale-sensor fault off.
    let stale_after_s = s.positive_at_most("stale_after_s", MAX_STALE_S, " s");
    let restart_after_s = if s.has("restart_after_s") {
        s.positive("restart_after_s")
    } else {
        Some(super::DEFAULT_RESTART_AFTER_S)
    };
    let over_range_ratio = s.positive_at_most("over_range_ratio", MAX_OVER_RANGE_RATIO, "");
    let t = sample_time?;
    let mut consistent = true;
    // The conditioner filters once per control cycle, so its Nyquist is 1/(2T).
    let nyquist = 0.5 / t;
    if let Some(fc) = cutoff
        && fc >= nyquist
    {
        s.error(
            "filter_cutoff_hz",
            format!(
                "must be below the control loop's Nyquist frequency {nyquist} Hz \
                 (0 disables the filter), found {fc}"
            ),
        );
        consistent = false;
    }
    if let Some(stale) = stale_after_s
        && stale < t
    {
        s.error(
            "stale_after_s",
            format!("must be at least one sample time ({t} s), found {stale}"),
        );
        consistent = false;
    }
    if let Some(r) = restart_after_s
        && !(t..=super::MAX_RESTART_AFTER_S).contains(&r)
    {
        s.error(
            "restart_after_s",
            format!(
                "must be at least one sample time ({t} s) and at most {} s, found {r}",
                super::MAX_RESTART_AFTER_S
            ),
        );
        consistent = false;
    }
    let conditioning = Conditioning {
        low_pass_cutoff_hz: cutoff.map(|c| (c > 0.0).then_some(c))?,
        deadband_force_n: deadband_force_n?,
        deadband_torque_nm: deadband_torque_nm?,
        deadband_mode: deadband_mode?,
        tare: tare?,
        tare_samples: tare_samples?,
    };
    consistent.then_some(())?;
    Some(SensorConfig {
        calibration: calibration?,
        rdt_rate_hz: rdt_rate_hz?,
        mount_rotation: mount_rotation?,
        mount_translation_m: mount_translation_m?,
        tool_mass_kg: tool_mass_kg?,
        tool_com_m: tool_com_m?,
        conditioning,
        stale_after_s: stale_after_s?,
        restart_after_s: restart_after_s?,
        over_range_ratio: over_range_ratio?,
    })
}

fn admittance(s: &mut Section<'_, '_>, g: &mut GainInputs) -> Option<(AdmittanceLaw, bool)> {
    let law = s.choice(
        "law",
        &[
            ("aclog", AdmittanceLaw::AcLog),
            ("acim", AdmittanceLaw::AcIm),
        ],
    );
    let switching = s.boolean("switching");
    g.inertia = s.matrix::<3>("inertia");
    g.mass = s.number("mass_kg");
    g.damping = s.matrix::<6>("damping");
    g.k_p = s.matrix::<3>("stiffness_translation");
    g.k_phi = s.matrix::<3>("stiffness_rotation");
    Some((law?, switching?))
}

fn inner_loop(s: &mut Section<'_, '_>, g: &mut GainInputs) -> Option<(Dissipation, bool)> {
    g.inner_k_p = s.matrix::<6>("k_p");
    g.inner_k_d = s.matrix::<6>("k_d");
    g.k_dis = s.number("k_dis");
    let dissipation = s.choice(
        "dissipation",
        &[
            ("null_space", Dissipation::NullSpace),
            ("printed", Dissipation::Printed),
        ],
    );
    let switching = s.boolean("switching");
    g.singular_threshold = s.number("singular_threshold");
    g.max_damping = s.number("max_damping");
    Some((dissipation?, switching?))
}

fn limits(s: &mut Section<'_, '_>, g: &mut GainInputs) -> Option<SafetyLimits> {
    // Signs are left to the controller's checks (reported under these keys).
    g.joint_velocity = s.vector_or_scalar::<7>("joint_velocity");
    g.joint_acceleration = s.vector_or_scalar::<7>("joint_acceleration");
    for (name, value, max, unit) in [
        (
            "joint_velocity",
            &mut g.joint_velocity,
            MAX_JOINT_VELOCITY,
            "rad/s",
        ),
        (
            "joint_acceleration",
            &mut g.joint_acceleration,
            MAX_JOINT_ACCELERATION,
            "rad/s^2",
        ),
    ] {
        if let Some(v) = value
            && let Some((i, x)) = v.iter().enumerate().find(|(_, x)| **x > max)
        {
            s.error(
                name,
                format!(
                    "must be at most {max} {unit} for every joint: joint {} ({}) is {x}",
                    i + 1,
                    kinematics::JOINT_NAMES[i]
                ),
            );
            *value = None;
        }
    }
    let limits = JointLimits::lwr4();
    let half_range = (0..7)
        .map(|i| 0.5 * (limits.position_upper[i] - limits.position_lower[i]))
        .fold(f64::INFINITY, f64::min);
    let joint_position_margin = s.number_where(
        "joint_position_margin",
        |m| (0.0..half_range).contains(&m),
        &format!("must be >= 0 and below half the smallest joint range ({half_range:.3} rad)"),
    );
    let max_translation_m = s.positive_at_most("max_translation_m", MAX_TRANSLATION_M, " m");
    let max_rotation_rad = s.number_where(
        "max_rotation_rad",
        |r| r > 0.0 && r <= std::f64::consts::PI,
        "must be within (0, pi] rad",
    );
    let max_force_n = s.positive_at_most("max_force_n", MAX_FORCE_N, " N");
    let max_torque_nm = s.positive_at_most("max_torque_nm", MAX_TORQUE_NM, " Nm");
    let hold_deceleration =
        s.positive_at_most("hold_deceleration", MAX_JOINT_ACCELERATION, " rad/s^2");
    Some(SafetyLimits {
        joint_velocity: g.joint_velocity?,
        joint_acceleration: g.joint_acceleration?,
        joint_position_margin: joint_position_margin?,
        max_translation_m: max_translation_m?,
        max_rotation_rad: max_rotation_rad?,
        max_force_n: max_force_n?,
        max_torque_nm: max_torque_nm?,
        hold_deceleration: hold_deceleration?,
    })
}

#[derive(Debug, Clone, Copy)]
enum Source {
    Start,
    Joints,
    Pose,
}

fn desired_pose(s: &mut Section<'_, '_>, robot: Option<&RobotConfig>) -> Option<DesiredPose> {
    let source = s.choice(
        "source",
        &[
            ("start", Source::Start),
            ("joints", Source::Joints),
            ("pose", Source::Pose),
        ],
    );
    // Every present key is checked, even when the source does not use it.
    let joints = s.has("joints").then(|| s.vector::<7>("joints")).flatten();
    let translation = s
        .has("translation_m")
        .then(|| s.offset::<3>("translation_m", MAX_OFFSET_M, " m"))
        .flatten();
    let rotation = s
        .has("rotation")
        .then(|| s.unit_quaternion("rotation"))
        .flatten();
    if let Some(q) = joints
        && let Err(e) = JointLimits::lwr4().check_position(&q)
    {
        s.error("joints", format!("outside the LWR4+ joint limits: {e}"));
        return None;
    }
    match source? {
        Source::Start => Some(DesiredPose::AtStart),
        Source::Joints => {
            if !s.require("joints", "source = \"joints\"") {
                return None;
            }
            let q: Vector7 = joints?;
            let pose = robot?.model.fk(&q);
            Some(DesiredPose::Joints { q: q.into(), pose })
        }
        Source::Pose => {
            let because = "source = \"pose\"";
            let t_present = s.require("translation_m", because);
            let r_present = s.require("rotation", because);
            if !(t_present && r_present) {
                return None;
            }
            let t: Vector3 = translation?;
            Some(DesiredPose::Pose(
                DualQuaternion::from_rotation_translation(rotation?, &t),
            ))
        }
    }
}

fn reload(s: &mut Section<'_, '_>, sample_time: Option<f64>) -> Option<ReloadConfig> {
    let ramp_s = s.number_where(
        "ramp_s",
        |r| r > 0.0 && r <= 60.0,
        "must be within (0, 60] s (gains are never stepped)",
    )?;
    if let Some(t) = sample_time
        && ramp_s < t
    {
        s.error(
            "ramp_s",
            format!(
                "must be at least one sample time ({t} s) so gains are blended, found {ramp_s}"
            ),
        );
        return None;
    }
    Some(ReloadConfig { ramp_s })
}

fn realtime(s: &mut Section<'_, '_>) -> Option<RealtimeConfig> {
    let require = s.boolean("require");
    let priority = s.integer("priority", 1, 99).map(|p| p as i32);
    let cpu = s.integer("cpu", 0, 1023).map(|c| c as usize);
    let lock_memory = s.boolean("lock_memory");
    let idle_poll = if s.has("idle_poll") {
        s.boolean("idle_poll")
    } else {
        Some(false)
    };
    if require == Some(true) && lock_memory == Some(false) {
        s.error(
            "lock_memory",
            "must be true when realtime.require = true (page faults break the deadline)",
        );
        return None;
    }
    Some(RealtimeConfig {
        require: require?,
        priority: priority?,
        cpu: cpu?,
        lock_memory: lock_memory?,
        idle_poll: idle_poll?,
    })
}

fn control_socket(s: &mut Section<'_, '_>) -> Option<ControlSocketConfig> {
    let path = s.path("path")?;
    if !path.is_absolute() {
        s.error(
            "path",
            format!("must be an absolute path, found {}", path.display()),
        );
        return None;
    }
    Some(ControlSocketConfig { path })
}

fn logging(s: &mut Section<'_, '_>, sample_time: Option<f64>) -> Option<LoggingConfig> {
    let dir = s.path("dir");
    let enabled = s.boolean("enabled");
    let rotate_size_mb = s.integer("rotate_size_mb", 1, 1 << 20).map(|n| n as u64);
    let (lo, hi) = ROTATE_DURATION_RANGE_S;
    let rotate_duration_s = s.number_in("rotate_duration_s", lo, hi, " s");
    let tf_rate_hz = s.positive("tf_rate_hz");
    if let (Some(rate), Some(t)) = (tf_rate_hz, sample_time)
        && rate > 1.0 / t + 1e-9
    {
        s.error(
            "tf_rate_hz",
            format!(
                "must not exceed the control rate {} Hz, found {rate}",
                1.0 / t
            ),
        );
        return None;
    }
    Some(LoggingConfig {
        dir: dir?,
        enabled: enabled?,
        rotate_size_mb: rotate_size_mb?,
        rotate_duration_s: rotate_duration_s?,
        tf_rate_hz: tf_rate_hz?,
    })
}
