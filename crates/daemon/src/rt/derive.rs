//! Values the loop derives from the configuration: the sensor conditioner's settings.

use netft::nalgebra::Rotation3;

use super::RtSettings;
use crate::config::Conditioning;

/// The netft conditioner's settings from the configuration. The output frame is the
/// effector (tool centre point), so the torque is about the point the controller uses.
pub(crate) fn conditioner_config(settings: &RtSettings) -> netft::ConditionerConfig {
    let c = &settings.config;
    let s = &c.sensor;
    let mut cc = netft::ConditionerConfig::new(settings.calibration);
    cc.tool = netft::ToolLoad {
        mass: s.tool_mass_kg,
        centre_of_mass: s.tool_com_m,
    };
    // Sensor in the flange, then in the TCP: R_ES = R_FT^T R_FS, p_ES = R_FT^T (p_FS - p_FT).
    let tool = c.robot.tool;
    let r_ft = tool.rotation().rotation_matrix();
    let r_fs = s.mount_rotation.rotation_matrix();
    cc.mount = netft::SensorMount {
        rotation: Rotation3::from_matrix_unchecked(r_ft.transpose() * r_fs),
        translation: r_ft.transpose() * (s.mount_translation_m - tool.translation()),
    };
    let filtering = sensor_filtering(&s.conditioning);
    cc.low_pass_cutoff_hz = filtering.low_pass_cutoff_hz;
    cc.deadband = filtering.deadband;
    cc.over_range_ratio = s.over_range_ratio;
    cc.stale_after_cycles = s.stale_after_cycles(c.robot.sample_time_s);
    cc
}

/// The live part of the sensor conditioning (`sensor.conditioning` filter and deadband).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorFiltering {
    /// Low-pass cutoff, Hz (`None`: no filter).
    pub low_pass_cutoff_hz: Option<f64>,
    /// Deadband (`None`: none).
    pub deadband: Option<netft::Deadband>,
}

/// The filter and deadband of a `[sensor.conditioning]` table.
pub fn sensor_filtering(k: &Conditioning) -> SensorFiltering {
    let mode = match k.deadband_mode {
        crate::config::DeadbandMode::Shrink => netft::DeadbandMode::Shrink,
        crate::config::DeadbandMode::Zero => netft::DeadbandMode::Zero,
    };
    SensorFiltering {
        low_pass_cutoff_hz: k.low_pass_cutoff_hz,
        deadband: (k.deadband_force_n > 0.0 || k.deadband_torque_nm > 0.0)
            .then(|| netft::Deadband::uniform(k.deadband_force_n, k.deadband_torque_nm, mode)),
    }
}
