//! From TOML text to a validated [`Config`]: the file read into typed keys, then one pass
//! that checks every value and the cross-key rules, collecting every problem.

use control::{AdmittanceLaw, Dissipation, Options};
use dq::{DualQuaternion, Vector3, Vector7};
use kinematics::{JointLimits, Lwr4, flange_effector};

use super::error::ConfigErrors;
use super::file::{self, CalibrationMode, File, PerJoint, PoseSource};
use super::gains::{self, GainInputs};
use super::keys::{self, Sink};
use super::physical::{
    self, COUNTS_PER_UNIT_RANGE, MAX_FORCE_N, MAX_JOINT_ACCELERATION, MAX_JOINT_VELOCITY,
    MAX_OFFSET_M, MAX_OVER_RANGE_RATIO, MAX_STALE_S, MAX_TOOL_MASS_KG, MAX_TORQUE_NM,
    MAX_TRANSLATION_M, ROTATE_DURATION_RANGE_S,
};
use super::{
    AnswerMode, Calibration, Conditioning, Config, ControlSocketConfig, DesiredPose, LiveConfig,
    LoggingConfig, MotionConfig, NetworkConfig, Pacing, RealtimeConfig, ReloadConfig, RobotConfig,
    SafetyLimits, SensorConfig,
};

/// FRI cycle times the KRC supports (s).
pub(crate) const SAMPLE_TIME_RANGE_S: (f64, f64) = (0.001, 0.1);
/// RDT rates the Net F/T accepts (Hz).
pub(crate) const RDT_RATE_RANGE_HZ: (i64, i64) = (1, 7000);

pub(super) fn from_toml_str(text: &str, source: &str) -> Result<Config, ConfigErrors> {
    let errors = |issues| ConfigErrors {
        source: source.to_owned(),
        issues,
    };
    let (file, mut sink) = keys::read(text).map_err(errors)?;
    let built = build(&file, &mut sink, source);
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
        _ => Err(errors(issues)),
    }
}

/// Checks every section (always all of them, so every problem is found), then combines.
fn build(f: &File, s: &mut Sink, source: &str) -> Option<Config> {
    let network = network(&f.network, s);
    let robot = robot(&f.robot, s);
    let sample_time = robot.as_ref().map(|r| r.sample_time_s);
    let sensor = sensor(&f.sensor, s, sample_time);
    let mut inputs = GainInputs::default();
    let law = admittance(&f.admittance, s, &mut inputs);
    let inner = inner_loop(&f.inner_loop, s, &mut inputs);
    let limits = limits(&f.limits, s, &mut inputs);
    let desired = desired_pose(&f.desired_pose, s, robot.as_ref());
    let reload = reload(&f.reload, s, sample_time);
    let realtime = realtime(&f.realtime, s);
    let control_socket = control_socket(&f.control_socket, s);
    let logging = logging(&f.logging, s, sample_time);
    let live = live(&f.live, s);
    let motion = motion_section(&f.motion, s);
    if let (Some((law, outer_switching)), Some((dissipation, inner_switching))) = (law, inner) {
        inputs.options = Some(Options {
            law,
            outer_switching,
            inner_switching,
            dissipation,
        });
    }
    let gains = gains::validate(&inputs, s);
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
        live: live?,
        motion: motion?,
        key_lines: Default::default(),
    })
}

fn network(n: &file::Network, s: &mut Sink) -> Option<NetworkConfig> {
    let fri_bind = s.value(&n.fri_bind);
    let robot_address = s.value(&n.robot_address);
    let sensor_address = s.value(&n.sensor_address);
    let sensor_http = s.value(&n.sensor_http);
    let sensor_bind = s.value(&n.sensor_bind);
    if robot_address.is_some_and(|a| a.ip.is_unspecified()) {
        let message = "must be the KRC's address, not an unspecified address";
        s.report(&n.robot_address, message);
    }
    for (key, addr) in [
        (&n.sensor_address, sensor_address),
        (&n.sensor_http, sensor_http),
    ] {
        if let Some(a) = addr {
            if a.ip().is_unspecified() {
                s.report(key, format!("must be the sensor's address, found {a}"));
            } else if a.port() == 0 {
                s.report(key, format!("needs a port other than 0, found {a}"));
            }
        }
    }
    if fri_bind.is_some_and(|a| a.port() == 0) {
        let message = "needs the FRI port the KRC sends to (not 0)";
        s.report(&n.fri_bind, message);
    }
    Some(NetworkConfig {
        fri_bind: fri_bind?,
        robot_address: robot_address?.ip,
        robot_port: robot_address?.port,
        sensor_address: sensor_address?,
        sensor_http: sensor_http?,
        sensor_bind: sensor_bind?,
    })
}

fn robot(r: &file::Robot, s: &mut Sink) -> Option<RobotConfig> {
    let (lo, hi) = SAMPLE_TIME_RANGE_S;
    let sample_time_s = s.number_where(
        &r.sample_time_s,
        |t| (lo..=hi).contains(&t),
        &format!("must be within {lo}..={hi} s (the KRC's FRI cycle range)"),
    );
    // Optional: absent is the KRL program that enters command mode by itself.
    let krl = s.value(&r.krl).unwrap_or_default();
    let translation = s.offset(&r.tool_translation_m, MAX_OFFSET_M, " m");
    let rotation = s.value(&r.tool_rotation);
    let tool = DualQuaternion::from_rotation_translation(rotation?, &translation?);
    let effector = flange_effector() * tool;
    let model = match Lwr4::new(effector) {
        Ok(m) => m,
        Err(e) => {
            let message = format!("the effector is not a valid frame: {e}");
            s.report(&r.tool_rotation, message);
            return None;
        }
    };
    Some(RobotConfig {
        sample_time_s: sample_time_s?,
        krl,
        tool,
        effector,
        model,
    })
}

fn sensor(n: &file::Sensor, s: &mut Sink, sample_time: Option<f64>) -> Option<SensorConfig> {
    let mode = s.value(&n.calibration);
    // Counts are checked whenever present; needed only for "explicit".
    let (lo, hi) = COUNTS_PER_UNIT_RANGE;
    let counts_per_force = s.number_in(&n.counts_per_force, lo, hi, " counts/N");
    let counts_per_torque = s.number_in(&n.counts_per_torque, lo, hi, " counts/Nm");
    let calibration = match mode {
        None => None,
        Some(CalibrationMode::Auto) => Some(Calibration::Auto),
        Some(CalibrationMode::Explicit) => {
            let because = "calibration = \"explicit\"";
            let f = s.require(&n.counts_per_force, "sensor.counts_per_force", because);
            let t = s.require(&n.counts_per_torque, "sensor.counts_per_torque", because);
            let counts = counts_per_force.zip(counts_per_torque).filter(|_| f && t);
            counts.map(|(f, t)| Calibration::Explicit {
                counts_per_force: f,
                counts_per_torque: t,
            })
        }
    };
    let (lo, hi) = RDT_RATE_RANGE_HZ;
    let rdt_rate_hz = s.integer(&n.rdt_rate_hz, lo, hi).map(|r| r as u32);
    let mount_rotation = s.value(&n.mount_rotation);
    let mount_translation_m = s.offset(&n.mount_translation_m, MAX_OFFSET_M, " m");
    let tool_mass_kg = s.number_in(&n.tool_mass_kg, 0.0, MAX_TOOL_MASS_KG, " kg");
    let tool_com_m = s.offset(&n.tool_com_m, MAX_OFFSET_M, " m");
    let tare = s.value(&n.tare);
    let tare_samples = s.integer(&n.tare_samples, 1, 100_000).map(|n| n as u32);
    let cutoff = s.number_where(&n.filter_cutoff_hz, |x| x >= 0.0, "must be >= 0");
    let deadband_force_n = s.number_in(&n.deadband_force_n, 0.0, MAX_FORCE_N, " N");
    let deadband_torque_nm = s.number_in(&n.deadband_torque_nm, 0.0, MAX_TORQUE_NM, " Nm");
    let deadband_mode = s.value(&n.deadband_mode);
    // Longer would in effect turn the stale-sensor fault off.
    let stale_after_s = s.positive_at_most(&n.stale_after_s, MAX_STALE_S, " s");
    let restart_after_s = match &n.restart_after_s {
        None => Some(super::DEFAULT_RESTART_AFTER_S),
        k => s.positive(k),
    };
    let over_range_ratio = s.positive_at_most(&n.over_range_ratio, MAX_OVER_RANGE_RATIO, "");
    let t = sample_time?;
    let mut consistent = true;
    // The conditioner filters once per control cycle, so its Nyquist is 1/(2T).
    let nyquist = 0.5 / t;
    if let Some(fc) = cutoff
        && fc >= nyquist
    {
        s.report(
            &n.filter_cutoff_hz,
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
        let message = format!("must be at least one sample time ({t} s), found {stale}");
        s.report(&n.stale_after_s, message);
        consistent = false;
    }
    let max_restart = super::MAX_RESTART_AFTER_S;
    if let Some(r) = restart_after_s
        && !(t..=max_restart).contains(&r)
    {
        let message = format!(
            "must be at least one sample time ({t} s) and at most {max_restart} s, found {r}"
        );
        s.report(&n.restart_after_s, message);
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

fn admittance(
    a: &file::Admittance,
    s: &mut Sink,
    g: &mut GainInputs,
) -> Option<(AdmittanceLaw, bool)> {
    let law = s.value(&a.law);
    let switching = s.value(&a.switching);
    g.inertia = s.value(&a.inertia);
    g.mass = s.value(&a.mass_kg);
    g.damping = s.value(&a.damping);
    g.k_p = s.value(&a.stiffness_translation);
    g.k_phi = s.value(&a.stiffness_rotation);
    Some((law?, switching?))
}

fn inner_loop(
    i: &file::InnerLoop,
    s: &mut Sink,
    g: &mut GainInputs,
) -> Option<(Dissipation, bool)> {
    g.inner_k_p = s.value(&i.k_p);
    g.inner_k_d = s.value(&i.k_d);
    g.k_dis = s.value(&i.k_dis);
    let dissipation = s.value(&i.dissipation);
    let switching = s.value(&i.switching);
    g.singular_threshold = s.value(&i.singular_threshold);
    g.max_damping = s.value(&i.max_damping);
    Some((dissipation?, switching?))
}

/// A per-joint limit at most `max` (signs are left to the controller's checks, reported
/// under the same key).
fn per_joint(s: &mut Sink, k: &file::Key<PerJoint>, max: f64, unit: &str) -> Option<Vector7> {
    let PerJoint(v) = s.value(k)?;
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| **x > max) {
        let joint = kinematics::JOINT_NAMES[i];
        let message = format!(
            "must be at most {max} {unit} for every joint: joint {} ({joint}) is {x}",
            i + 1
        );
        s.report(k, message);
        return None;
    }
    Some(v)
}

fn limits(l: &file::Limits, s: &mut Sink, g: &mut GainInputs) -> Option<SafetyLimits> {
    g.joint_velocity = per_joint(s, &l.joint_velocity, MAX_JOINT_VELOCITY, "rad/s");
    g.joint_acceleration = per_joint(s, &l.joint_acceleration, MAX_JOINT_ACCELERATION, "rad/s^2");
    let limits = JointLimits::lwr4();
    let half_range = (0..7)
        .map(|i| 0.5 * (limits.position_upper[i] - limits.position_lower[i]))
        .fold(f64::INFINITY, f64::min);
    let joint_position_margin = s.number_where(
        &l.joint_position_margin,
        |m| (0.0..half_range).contains(&m),
        &format!("must be >= 0 and below half the smallest joint range ({half_range:.3} rad)"),
    );
    let max_translation_m = s.positive_at_most(&l.max_translation_m, MAX_TRANSLATION_M, " m");
    let max_rotation_rad = s.number_where(
        &l.max_rotation_rad,
        |r| r > 0.0 && r <= std::f64::consts::PI,
        "must be within (0, pi] rad",
    );
    let max_force_n = s.positive_at_most(&l.max_force_n, MAX_FORCE_N, " N");
    let max_torque_nm = s.positive_at_most(&l.max_torque_nm, MAX_TORQUE_NM, " Nm");
    let hold_deceleration =
        s.positive_at_most(&l.hold_deceleration, MAX_JOINT_ACCELERATION, " rad/s^2");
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

fn desired_pose(
    d: &file::DesiredPose,
    s: &mut Sink,
    robot: Option<&RobotConfig>,
) -> Option<DesiredPose> {
    let source = s.value(&d.source);
    // Every present key is checked, even when the source does not use it.
    let joints = s.value(&d.joints);
    let translation = s.offset(&d.translation_m, MAX_OFFSET_M, " m");
    let rotation = s.value(&d.rotation);
    if let Some(q) = joints
        && let Err(e) = JointLimits::lwr4().check_position(&q)
    {
        s.report(&d.joints, format!("outside the LWR4+ joint limits: {e}"));
        return None;
    }
    match source? {
        PoseSource::Start => Some(DesiredPose::AtStart),
        PoseSource::Joints => {
            if !s.require(&d.joints, "desired_pose.joints", "source = \"joints\"") {
                return None;
            }
            let q: Vector7 = joints?;
            let pose = robot?.model.fk(&q);
            Some(DesiredPose::Joints { q: q.into(), pose })
        }
        PoseSource::Pose => {
            let because = "source = \"pose\"";
            let t_present = s.require(&d.translation_m, "desired_pose.translation_m", because);
            let r_present = s.require(&d.rotation, "desired_pose.rotation", because);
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

fn reload(r: &file::Reload, s: &mut Sink, sample_time: Option<f64>) -> Option<ReloadConfig> {
    let ramp_s = s.number_where(
        &r.ramp_s,
        |r| r > 0.0 && r <= 60.0,
        "must be within (0, 60] s (gains are never stepped)",
    )?;
    if let Some(t) = sample_time
        && ramp_s < t
    {
        let message = format!(
            "must be at least one sample time ({t} s) so gains are blended, found {ramp_s}"
        );
        s.report(&r.ramp_s, message);
        return None;
    }
    Some(ReloadConfig { ramp_s })
}

fn realtime(r: &file::Realtime, s: &mut Sink) -> Option<RealtimeConfig> {
    let require = s.value(&r.require);
    let priority = s.integer(&r.priority, 1, 99).map(|p| p as i32);
    let cpu = s.integer(&r.cpu, 0, 1023).map(|c| c as usize);
    let lock_memory = s.value(&r.lock_memory);
    let idle_poll = match &r.idle_poll {
        None => Some(false),
        k => s.value(k),
    };
    let answer = match &r.answer {
        None => Some(AnswerMode::OnArrival),
        k => s.value(k),
    };
    let pacing = match &r.pacing {
        None => Some(Pacing::SampleTime),
        k => s.value(k),
    };
    if require == Some(true) && lock_memory == Some(false) {
        let message = "must be true when realtime.require = true (page faults break the deadline)";
        s.report(&r.lock_memory, message);
        return None;
    }
    Some(RealtimeConfig {
        require: require?,
        priority: priority?,
        cpu: cpu?,
        lock_memory: lock_memory?,
        idle_poll: idle_poll?,
        answer: answer?,
        pacing: pacing?,
    })
}

fn control_socket(c: &file::ControlSocket, s: &mut Sink) -> Option<ControlSocketConfig> {
    let path = s.value(&c.path)?;
    if !path.is_absolute() {
        let message = format!("must be an absolute path, found {}", path.display());
        s.report(&c.path, message);
        return None;
    }
    Some(ControlSocketConfig { path })
}

fn logging(l: &file::Logging, s: &mut Sink, sample_time: Option<f64>) -> Option<LoggingConfig> {
    let dir = s.value(&l.dir);
    let enabled = s.value(&l.enabled);
    let rotate_size_mb = s.integer(&l.rotate_size_mb, 1, 1 << 20).map(|n| n as u64);
    let (lo, hi) = ROTATE_DURATION_RANGE_S;
    let rotate_duration_s = s.number_in(&l.rotate_duration_s, lo, hi, " s");
    let tf_rate_hz = s.positive(&l.tf_rate_hz);
    if let (Some(rate), Some(t)) = (tf_rate_hz, sample_time)
        && rate > 1.0 / t + 1e-9
    {
        let message = format!(
            "must not exceed the control rate {} Hz, found {rate}",
            1.0 / t
        );
        s.report(&l.tf_rate_hz, message);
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

fn live(l: &file::Live, s: &mut Sink) -> Option<LiveConfig> {
    let enabled = s.value(&l.enabled);
    let bind = s.value(&l.bind);
    if let Some(a) = bind
        && (a.ip().is_multicast() || a.ip() == std::net::Ipv4Addr::BROADCAST)
    {
        let message = format!("must be a local address to listen on, found {a}");
        s.report(&l.bind, message);
        return None;
    }
    Some(LiveConfig {
        enabled: enabled?,
        bind: bind?,
    })
}

fn motion_section(m: &file::Motion, s: &mut Sink) -> Option<MotionConfig> {
    let d = MotionConfig::default();
    let mut positive = |k: &file::Key<f64>, default: f64, max: f64, unit: &str| match k {
        None => Some(default),
        k => s.number_where(
            k,
            |v| v > 0.0 && v <= max,
            &format!("must be within (0, {max}] {unit}"),
        ),
    };
    let translation_speed = positive(
        &m.translation_speed_m_s,
        d.limits.translation_speed,
        2.0,
        "m/s",
    );
    let rotation_speed = positive(
        &m.rotation_speed_rad_s,
        d.limits.rotation_speed,
        6.0,
        "rad/s",
    );
    let translation_acceleration = positive(
        &m.translation_acceleration_m_s2,
        d.limits.translation_acceleration,
        20.0,
        "m/s²",
    );
    let rotation_acceleration = positive(
        &m.rotation_acceleration_rad_s2,
        d.limits.rotation_acceleration,
        60.0,
        "rad/s²",
    );
    let stream_timeout_s = positive(&m.stream_timeout_s, d.stream_timeout_s, 10.0, "s");
    let stream_max_age_s = positive(&m.stream_max_age_s, d.stream_max_age_s, 10.0, "s");
    let stream_natural_frequency_rad_s = positive(
        &m.stream_natural_frequency_rad_s,
        d.stream_natural_frequency_rad_s,
        100.0,
        "rad/s",
    );
    let workspace_min_m = value_or(s, &m.workspace_min_m, d.workspace_min_m);
    let workspace_max_m = value_or(s, &m.workspace_max_m, d.workspace_max_m);
    let stream_enabled = value_or(s, &m.stream_enabled, d.stream_enabled);
    let stream_bind = value_or(s, &m.stream_bind, d.stream_bind);
    if let (Some(lo), Some(hi)) = (workspace_min_m, workspace_max_m)
        && let Some(i) = (0..3).find(|&i| lo[i] >= hi[i])
    {
        let axis = ["x", "y", "z"][i];
        let message = format!(
            "must be above workspace_min_m in every coordinate; {axis}: {} is not above {}",
            hi[i], lo[i]
        );
        if m.workspace_max_m.is_some() {
            s.report(&m.workspace_max_m, message);
        } else {
            s.report(&m.workspace_min_m, message);
        }
        return None;
    }
    if let Some(a) = stream_bind
        && (a.ip().is_multicast() || a.ip() == std::net::Ipv4Addr::BROADCAST)
    {
        let message = format!("must be a local address to listen on, found {a}");
        s.report(&m.stream_bind, message);
        return None;
    }
    Some(MotionConfig {
        limits: motion::Limits {
            translation_speed: translation_speed?,
            rotation_speed: rotation_speed?,
            translation_acceleration: translation_acceleration?,
            rotation_acceleration: rotation_acceleration?,
        },
        workspace_min_m: workspace_min_m?,
        workspace_max_m: workspace_max_m?,
        stream_enabled: stream_enabled?,
        stream_bind: stream_bind?,
        stream_timeout_s: stream_timeout_s?,
        stream_max_age_s: stream_max_age_s?,
        stream_natural_frequency_rad_s: stream_natural_frequency_rad_s?,
    })
}

/// The value of an optional key, `default` when the file leaves it out.
fn value_or<T: Clone>(s: &mut Sink, k: &file::Key<T>, default: T) -> Option<T> {
    match k {
        None => Some(default),
        k => s.value(k),
    }
}
