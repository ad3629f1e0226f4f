//! Values the loop derives from the configuration: the blend of a gain ramp and the sensor
//! conditioner's settings.

use netft::nalgebra::Rotation3;

use super::RtSettings;
use crate::config::Conditioning;

/// `(1 - s) a + s b` of every matrix and scalar (convex: SPD stays SPD); options from `b`.
pub(crate) fn blend(a: &control::GainSpec, b: &control::GainSpec, s: f64) -> control::GainSpec {
    let l = |x: f64, y: f64| (1.0 - s) * x + s * y;
    let mut out = *b;
    out.admittance.inertia = a.admittance.inertia * (1.0 - s) + b.admittance.inertia * s;
    out.admittance.mass = l(a.admittance.mass, b.admittance.mass);
    out.admittance.damping = a.admittance.damping * (1.0 - s) + b.admittance.damping * s;
    out.admittance.k_p = a.admittance.k_p * (1.0 - s) + b.admittance.k_p * s;
    out.admittance.k_phi = a.admittance.k_phi * (1.0 - s) + b.admittance.k_phi * s;
    out.inner.k_p = a.inner.k_p * (1.0 - s) + b.inner.k_p * s;
    out.inner.k_d = a.inner.k_d * (1.0 - s) + b.inner.k_d * s;
    out.inner.k_dis = l(a.inner.k_dis, b.inner.k_dis);
    out.limits.joint_velocity = a.limits.joint_velocity * (1.0 - s) + b.limits.joint_velocity * s;
    out.limits.joint_acceleration =
        a.limits.joint_acceleration * (1.0 - s) + b.limits.joint_acceleration * s;
    out.singularity.threshold = l(a.singularity.threshold, b.singularity.threshold);
    out.singularity.max_damping = l(a.singularity.max_damping, b.singularity.max_damping);
    out
}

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
