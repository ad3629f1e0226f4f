//! Reload classification: which changes a running daemon applies (live keys, see
//! [`schema::KEYS`]) and which it refuses because they need a restart.
//!
//! Restart-only on purpose: `admittance.law`, `admittance.switching`,
//! `inner_loop.dissipation` and `inner_loop.switching`. Switching any of them changes the
//! *form* of the control law, so the commanded acceleration would step at a non-zero
//! displacement; the gain ramp only blends matrices of one law. Addresses, sample time, the
//! effector, the sensor mounting and calibration, the desired pose, real-time and logging
//! destinations are wired up at start.

use std::fmt;

use control::Gains;

use super::schema::{self, ReloadClass};
use super::{Calibration, Conditioning, Config, DesiredPose, SafetyLimits};

/// A changed key that needs a restart (the reload is refused).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RestartKey {
    /// Dotted key.
    pub key: &'static str,
    /// Its line in the new file (or the old one if it was removed).
    pub line: Option<usize>,
    /// Value before (`None`: not set).
    pub old: Option<String>,
    /// Value in the new file (`None`: not set).
    pub new: Option<String>,
}

impl fmt::Display for RestartKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let show = |v: &Option<String>| v.clone().unwrap_or_else(|| "(unset)".to_owned());
        write!(f, "{}", self.key)?;
        if let Some(line) = self.line {
            write!(f, " (line {line})")?;
        }
        write!(
            f,
            ": {} -> {} needs a restart",
            show(&self.old),
            show(&self.new)
        )
    }
}

/// What a reload applies to the running daemon.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveUpdate {
    /// The new gains (admittance, inner loop, joint limits), blended in over `ramp_s`.
    pub gains: Gains,
    /// The new safety limits.
    pub limits: SafetyLimits,
    /// The new sensor filter, deadband and tare policy.
    pub conditioning: Conditioning,
    /// The new log pose rate (Hz).
    pub tf_rate_hz: f64,
    /// Ramp of this reload: the *new* file's `reload.ramp_s` (s).
    pub ramp_s: f64,
    /// Live keys whose value changed, in file order (empty: nothing to do).
    pub changed: Vec<&'static str>,
}

impl LiveUpdate {
    /// True when the new file changes nothing.
    pub fn is_empty(&self) -> bool {
        self.changed.is_empty()
    }
}

/// Compares a running configuration with a newly validated one.
///
/// # Errors
/// Every restart-only key whose value differs, in file order.
pub fn plan(old: &Config, new: &Config) -> Result<LiveUpdate, Vec<RestartKey>> {
    let before = key_values(old);
    let after = key_values(new);
    let value = |kv: &[(&'static str, String)], key: &str| {
        kv.iter().find(|(k, _)| *k == key).map(|(_, v)| v.clone())
    };
    let mut refused = Vec::new();
    let mut changed = Vec::new();
    for spec in schema::KEYS {
        let (a, b) = (value(&before, spec.key), value(&after, spec.key));
        if a == b {
            continue;
        }
        match spec.reload {
            ReloadClass::Live => changed.push(spec.key),
            ReloadClass::Restart => refused.push(RestartKey {
                key: spec.key,
                line: new.line_of(spec.key).or_else(|| old.line_of(spec.key)),
                old: a,
                new: b,
            }),
        }
    }
    if !refused.is_empty() {
        return Err(refused);
    }
    Ok(LiveUpdate {
        gains: new.gains,
        limits: new.limits,
        conditioning: new.sensor.conditioning,
        tf_rate_hz: new.logging.tf_rate_hz,
        ramp_s: new.reload.ramp_s,
        changed,
    })
}

/// One message for a refused reload, naming every key.
pub fn refusal_message(refused: &[RestartKey]) -> String {
    let list: Vec<String> = refused.iter().map(ToString::to_string).collect();
    format!(
        "reload refused, the running configuration is unchanged: {}",
        list.join("; ")
    )
}

/// Every key's effective value in canonical text (numbers as parsed, matrices expanded), from
/// the typed configuration. Keys a choice does not use are left out (changing an unused
/// `desired_pose.joints` is not a change).
pub fn key_values(c: &Config) -> Vec<(&'static str, String)> {
    let spec = c.gains.spec();
    let (a, i, o) = (&spec.admittance, &spec.inner, &spec.options);
    let s = &c.sensor;
    let k = &s.conditioning;
    let l = &c.limits;
    let d = |v: &dyn fmt::Debug| format!("{v:?}");
    let mut kv = vec![
        ("network.fri_bind", c.network.fri_bind.to_string()),
        (
            "network.robot_address",
            match c.network.robot_port {
                Some(port) => std::net::SocketAddr::new(c.network.robot_address, port).to_string(),
                None => c.network.robot_address.to_string(),
            },
        ),
        (
            "network.sensor_address",
            c.network.sensor_address.to_string(),
        ),
        ("network.sensor_http", c.network.sensor_http.to_string()),
        ("network.sensor_bind", c.network.sensor_bind.to_string()),
        ("robot.sample_time_s", d(&c.robot.sample_time_s)),
        ("robot.krl", c.robot.krl.name().to_owned()),
        ("robot.tool_translation_m", d(&c.robot.tool.translation())),
        ("robot.tool_rotation", d(&c.robot.tool.rotation().vec4())),
        ("sensor.rdt_rate_hz", d(&s.rdt_rate_hz)),
        ("sensor.mount_rotation", d(&s.mount_rotation.vec4())),
        ("sensor.mount_translation_m", d(&s.mount_translation_m)),
        ("sensor.tool_mass_kg", d(&s.tool_mass_kg)),
        ("sensor.tool_com_m", d(&s.tool_com_m)),
        ("sensor.tare", d(&k.tare)),
        ("sensor.tare_samples", d(&k.tare_samples)),
        ("sensor.filter_cutoff_hz", d(&k.low_pass_cutoff_hz)),
        ("sensor.deadband_force_n", d(&k.deadband_force_n)),
        ("sensor.deadband_torque_nm", d(&k.deadband_torque_nm)),
        ("sensor.deadband_mode", d(&k.deadband_mode)),
        ("sensor.stale_after_s", d(&s.stale_after_s)),
        ("sensor.restart_after_s", d(&s.restart_after_s)),
        ("sensor.over_range_ratio", d(&s.over_range_ratio)),
        ("admittance.law", d(&o.law)),
        ("admittance.switching", d(&o.outer_switching)),
        ("admittance.inertia", d(&a.inertia)),
        ("admittance.mass_kg", d(&a.mass)),
        ("admittance.damping", d(&a.damping)),
        ("admittance.stiffness_translation", d(&a.k_p)),
        ("admittance.stiffness_rotation", d(&a.k_phi)),
        ("inner_loop.k_p", d(&i.k_p)),
        ("inner_loop.k_d", d(&i.k_d)),
        ("inner_loop.k_dis", d(&i.k_dis)),
        ("inner_loop.dissipation", d(&o.dissipation)),
        ("inner_loop.switching", d(&o.inner_switching)),
        (
            "inner_loop.singular_threshold",
            d(&spec.singularity.threshold),
        ),
        ("inner_loop.max_damping", d(&spec.singularity.max_damping)),
        ("limits.joint_velocity", d(&l.joint_velocity)),
        ("limits.joint_acceleration", d(&l.joint_acceleration)),
        ("limits.joint_position_margin", d(&l.joint_position_margin)),
        ("limits.max_translation_m", d(&l.max_translation_m)),
        ("limits.max_rotation_rad", d(&l.max_rotation_rad)),
        ("limits.max_force_n", d(&l.max_force_n)),
        ("limits.max_torque_nm", d(&l.max_torque_nm)),
        ("limits.hold_deceleration", d(&l.hold_deceleration)),
        ("reload.ramp_s", d(&c.reload.ramp_s)),
        ("realtime.require", d(&c.realtime.require)),
        ("realtime.priority", d(&c.realtime.priority)),
        ("realtime.cpu", d(&c.realtime.cpu)),
        ("realtime.lock_memory", d(&c.realtime.lock_memory)),
        ("realtime.idle_poll", d(&c.realtime.idle_poll)),
        ("realtime.answer", d(&c.realtime.answer)),
        ("realtime.pacing", d(&c.realtime.pacing)),
        ("control_socket.path", d(&c.control_socket.path)),
        ("logging.dir", d(&c.logging.dir)),
        ("logging.enabled", d(&c.logging.enabled)),
        ("logging.rotate_size_mb", d(&c.logging.rotate_size_mb)),
        ("logging.rotate_duration_s", d(&c.logging.rotate_duration_s)),
        ("logging.tf_rate_hz", d(&c.logging.tf_rate_hz)),
        ("live.enabled", d(&c.live.enabled)),
        ("live.bind", d(&c.live.bind)),
        (
            "motion.translation_speed_m_s",
            d(&c.motion.limits.translation_speed),
        ),
        (
            "motion.rotation_speed_rad_s",
            d(&c.motion.limits.rotation_speed),
        ),
        (
            "motion.translation_acceleration_m_s2",
            d(&c.motion.limits.translation_acceleration),
        ),
        (
            "motion.rotation_acceleration_rad_s2",
            d(&c.motion.limits.rotation_acceleration),
        ),
        ("motion.workspace_min_m", d(&c.motion.workspace_min_m)),
        ("motion.workspace_max_m", d(&c.motion.workspace_max_m)),
        ("motion.stream_enabled", d(&c.motion.stream_enabled)),
        ("motion.stream_bind", d(&c.motion.stream_bind)),
        ("motion.stream_timeout_s", d(&c.motion.stream_timeout_s)),
        ("motion.stream_max_age_s", d(&c.motion.stream_max_age_s)),
        (
            "motion.stream_natural_frequency_rad_s",
            d(&c.motion.stream_natural_frequency_rad_s),
        ),
    ];
    match s.calibration {
        Calibration::Auto => kv.push(("sensor.calibration", "auto".to_owned())),
        Calibration::Explicit {
            counts_per_force,
            counts_per_torque,
        } => kv.extend([
            ("sensor.calibration", "explicit".to_owned()),
            ("sensor.counts_per_force", d(&counts_per_force)),
            ("sensor.counts_per_torque", d(&counts_per_torque)),
        ]),
    }
    match c.desired_pose {
        DesiredPose::AtStart => kv.push(("desired_pose.source", "start".to_owned())),
        DesiredPose::Joints { q, .. } => kv.extend([
            ("desired_pose.source", "joints".to_owned()),
            ("desired_pose.joints", d(&q)),
        ]),
        DesiredPose::Pose(x) => kv.extend([
            ("desired_pose.source", "pose".to_owned()),
            ("desired_pose.translation_m", d(&x.translation())),
            ("desired_pose.rotation", d(&x.rotation().vec4())),
        ]),
    }
    kv
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> Config {
        Config::shipped().unwrap()
    }

    fn edited(from: &str, to: &str) -> Config {
        let text = super::super::SHIPPED_CONFIG.replacen(from, to, 1);
        assert_ne!(
            text,
            super::super::SHIPPED_CONFIG,
            "edit `{from}` not applied"
        );
        Config::from_toml_str(&text, "edited.toml").unwrap()
    }

    #[test]
    fn identical_files_change_nothing() {
        let plan = plan(&shipped(), &shipped()).unwrap();
        assert!(plan.is_empty());
        assert_eq!(plan.gains, shipped().gains);
    }

    #[test]
    fn live_keys_are_applied_with_the_new_ramp() {
        let new = edited(
            "stiffness_translation = 80.0",
            "stiffness_translation = [60.0, 60.0, 120.0]",
        );
        let new_text = super::super::SHIPPED_CONFIG
            .replacen(
                "stiffness_translation = 80.0",
                "stiffness_translation = [60.0, 60.0, 120.0]",
                1,
            )
            .replacen("ramp_s = 0.5", "ramp_s = 2.0", 1)
            .replacen("joint_velocity = 0.2", "joint_velocity = 0.1", 1)
            .replacen("deadband_force_n = 0.5", "deadband_force_n = 1.0", 1)
            .replacen("tf_rate_hz = 50", "tf_rate_hz = 25", 1);
        let new2 = Config::from_toml_str(&new_text, "new.toml").unwrap();
        assert_eq!(
            plan(&shipped(), &new).unwrap().changed,
            ["admittance.stiffness_translation"]
        );
        let p = plan(&shipped(), &new2).unwrap();
        assert_eq!(
            p.changed,
            [
                "sensor.deadband_force_n",
                "admittance.stiffness_translation",
                "limits.joint_velocity",
                "reload.ramp_s",
                "logging.tf_rate_hz"
            ]
        );
        assert_eq!(p.ramp_s, 2.0);
        assert_eq!(p.gains.spec().admittance.k_p[(2, 2)], 120.0);
        assert_eq!(p.gains.spec().limits.joint_velocity[0], 0.1);
        assert_eq!(p.conditioning.deadband_force_n, 1.0);
        assert_eq!(p.tf_rate_hz, 25.0);
    }

    #[test]
    fn restart_keys_are_refused_and_named_with_lines() {
        let text = super::super::SHIPPED_CONFIG
            .replacen(
                "robot_address = \"192.168.0.20\"",
                "robot_address = \"192.168.0.21\"",
                1,
            )
            .replacen("law = \"aclog\"", "law = \"acim\"", 1)
            .replacen("stiffness_rotation = 80.0", "stiffness_rotation = 50.0", 1);
        let new = Config::from_toml_str(&text, "new.toml").unwrap();
        let refused = plan(&shipped(), &new).unwrap_err();
        let keys: Vec<&str> = refused.iter().map(|r| r.key).collect();
        assert_eq!(keys, ["network.robot_address", "admittance.law"]);
        assert_eq!(refused[0].line, new.line_of("network.robot_address"));
        assert!(refused[0].line.is_some());
        let message = refusal_message(&refused);
        assert!(message.contains("network.robot_address (line"), "{message}");
        assert!(
            message.contains("192.168.0.20 -> 192.168.0.21"),
            "{message}"
        );
        assert!(message.contains("AcLog -> AcIm"), "{message}");
    }

    #[test]
    fn unused_keys_and_spelling_of_numbers_are_not_changes() {
        let new = edited("joints = [0.0, 0.377,", "joints = [0.1, 0.377,");
        assert!(plan(&shipped(), &new).unwrap().is_empty());
        let new = edited("sample_time_s = 0.005", "sample_time_s = 5e-3");
        assert!(plan(&shipped(), &new).unwrap().is_empty());
    }

    #[test]
    fn key_values_cover_exactly_the_schema() {
        let text = super::super::SHIPPED_CONFIG
            .replacen("calibration = \"auto\"", "calibration = \"explicit\"", 1)
            .replacen("source = \"start\"", "source = \"pose\"", 1);
        let kv = key_values(&Config::from_toml_str(&text, "t").unwrap());
        let joints = key_values(&edited("source = \"start\"", "source = \"joints\""));
        for spec in schema::KEYS {
            let n = kv
                .iter()
                .chain(&joints)
                .filter(|(k, _)| *k == spec.key)
                .count();
            assert!(n >= 1, "{} missing from key_values", spec.key);
        }
        for (k, _) in kv.iter().chain(&joints) {
            assert!(schema::find_dotted(k).is_some(), "{k} not in the schema");
        }
        assert_eq!(
            kv.len(),
            schema::KEYS.len() - 1,
            "all but desired_pose.joints"
        );
    }
}
