//! The list of every section and key the configuration file may hold, with its reload class.
//!
//! This table is the single source of truth for "unknown key" errors, for the reload
//! classification ([`super::reload::plan`]) and for the table in `docs/operations.md` (a
//! test checks the document lists every key with the class given here).

/// What a reload (SIGHUP) does with a changed key.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReloadClass {
    /// Applied while running (gains blended in over `reload.ramp_s`).
    Live,
    /// Needs a restart; a reload that changes it is refused and names the key.
    Restart,
}

/// One key of the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeySpec {
    /// Dotted name, `section.key`.
    pub key: &'static str,
    /// Reload class.
    pub reload: ReloadClass,
    /// `false` when the key is only needed by some choices (e.g. `sensor.counts_per_force`
    /// with `calibration = "explicit"`).
    pub required: bool,
}

impl KeySpec {
    /// The section part of the dotted name.
    pub fn section(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(s, _)| s)
    }

    /// The key part of the dotted name.
    pub fn name(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(_, k)| k)
    }
}

const fn live(key: &'static str) -> KeySpec {
    KeySpec {
        key,
        reload: ReloadClass::Live,
        required: true,
    }
}

const fn restart(key: &'static str) -> KeySpec {
    KeySpec {
        key,
        reload: ReloadClass::Restart,
        required: true,
    }
}

const fn restart_optional(key: &'static str) -> KeySpec {
    KeySpec {
        key,
        reload: ReloadClass::Restart,
        required: false,
    }
}

/// Sections in file order.
pub const SECTIONS: [&str; 13] = [
    "network",
    "robot",
    "sensor",
    "admittance",
    "inner_loop",
    "limits",
    "desired_pose",
    "reload",
    "realtime",
    "control_socket",
    "logging",
    "live",
    "motion",
];

/// Every key, grouped by section in file order.
pub const KEYS: &[KeySpec] = &[
    restart("network.fri_bind"),
    restart("network.robot_address"),
    restart("network.sensor_address"),
    restart("network.sensor_http"),
    restart("network.sensor_bind"),
    restart("robot.sample_time_s"),
    restart_optional("robot.krl"),
    restart("robot.tool_translation_m"),
    restart("robot.tool_rotation"),
    restart("sensor.calibration"),
    restart_optional("sensor.counts_per_force"),
    restart_optional("sensor.counts_per_torque"),
    restart("sensor.rdt_rate_hz"),
    restart("sensor.mount_rotation"),
    restart("sensor.mount_translation_m"),
    restart("sensor.tool_mass_kg"),
    restart("sensor.tool_com_m"),
    live("sensor.tare"),
    live("sensor.tare_samples"),
    live("sensor.filter_cutoff_hz"),
    live("sensor.deadband_force_n"),
    live("sensor.deadband_torque_nm"),
    live("sensor.deadband_mode"),
    restart("sensor.stale_after_s"),
    restart_optional("sensor.restart_after_s"),
    restart("sensor.over_range_ratio"),
    restart("admittance.law"),
    restart("admittance.switching"),
    live("admittance.inertia"),
    live("admittance.mass_kg"),
    live("admittance.damping"),
    live("admittance.stiffness_translation"),
    live("admittance.stiffness_rotation"),
    live("inner_loop.k_p"),
    live("inner_loop.k_d"),
    live("inner_loop.k_dis"),
    restart("inner_loop.dissipation"),
    restart("inner_loop.switching"),
    live("inner_loop.singular_threshold"),
    live("inner_loop.max_damping"),
    live("limits.joint_velocity"),
    live("limits.joint_acceleration"),
    live("limits.joint_position_margin"),
    live("limits.max_translation_m"),
    live("limits.max_rotation_rad"),
    live("limits.max_force_n"),
    live("limits.max_torque_nm"),
    live("limits.hold_deceleration"),
    restart("desired_pose.source"),
    restart_optional("desired_pose.joints"),
    restart_optional("desired_pose.translation_m"),
    restart_optional("desired_pose.rotation"),
    live("reload.ramp_s"),
    restart("realtime.require"),
    restart("realtime.priority"),
    restart("realtime.cpu"),
    restart("realtime.lock_memory"),
    restart_optional("realtime.idle_poll"),
    restart_optional("realtime.answer"),
    restart_optional("realtime.pacing"),
    restart("control_socket.path"),
    restart("logging.dir"),
    restart("logging.enabled"),
    restart("logging.rotate_size_mb"),
    restart("logging.rotate_duration_s"),
    live("logging.tf_rate_hz"),
    restart("live.enabled"),
    restart("live.bind"),
    restart_optional("motion.translation_speed_m_s"),
    restart_optional("motion.rotation_speed_rad_s"),
    restart_optional("motion.translation_acceleration_m_s2"),
    restart_optional("motion.rotation_acceleration_rad_s2"),
    restart_optional("motion.workspace_min_m"),
    restart_optional("motion.workspace_max_m"),
    restart_optional("motion.stream_enabled"),
    restart_optional("motion.stream_bind"),
    restart_optional("motion.stream_timeout_s"),
    restart_optional("motion.stream_max_age_s"),
    restart_optional("motion.stream_natural_frequency_rad_s"),
];

/// The spec of `section.name`, if it exists.
pub fn find(section: &str, name: &str) -> Option<&'static KeySpec> {
    KEYS.iter()
        .find(|k| k.section() == section && k.name() == name)
}

/// The spec of a dotted key, if it exists.
pub fn find_dotted(key: &str) -> Option<&'static KeySpec> {
    KEYS.iter().find(|k| k.key == key)
}

/// Keys of one section, in file order.
pub fn keys_of(section: &str) -> impl Iterator<Item = &'static KeySpec> + '_ {
    KEYS.iter().filter(move |k| k.section() == section)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_belongs_to_a_listed_section_and_is_unique() {
        for (i, k) in KEYS.iter().enumerate() {
            assert!(SECTIONS.contains(&k.section()), "{}", k.key);
            assert!(
                KEYS[..i].iter().all(|o| o.key != k.key),
                "duplicate {}",
                k.key
            );
        }
        for s in SECTIONS {
            assert!(keys_of(s).count() > 0, "empty section {s}");
        }
    }

    #[test]
    fn suggestions_catch_typos_and_prefixes() {
        let suggest =
            |name| config_file::keys::suggest(name, keys_of("admittance").map(|k| k.name()));
        assert_eq!(
            suggest("stifness"),
            ["stiffness_translation", "stiffness_rotation"]
        );
        assert_eq!(suggest("mas_kg"), ["mass_kg"]);
        assert!(suggest("banana").is_empty());
    }
}
