//! Value checks and range bounds of the emulator's configuration ([`super::EmulatorConfig`]).

use super::{EmulatorConfig, ServoModelKind};

/// A bad value: `(dotted key, what is required)`.
pub(super) type Bad = (&'static str, &'static str);

/// The reason for a value that is not finite.
const FINITE: &str = "must be finite";
/// The reason for a value that is negative or not finite.
const NONNEG: &str = "must be finite and >= 0";

fn finite_nonneg(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite() && *v >= 0.0)
}

fn finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}

/// Why `q` is not a unit quaternion (to 1e-6), if it is not.
fn unit_quaternion(q: &[f64; 4]) -> Option<&'static str> {
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !finite(q) {
        Some(FINITE)
    } else if (norm - 1.0).abs() > 1e-6 {
        Some("must be a unit quaternion [w, x, y, z]")
    } else {
        None
    }
}

/// Longest run or scenario time, s (a week): longer values would overflow the timers.
pub const MAX_DURATION_S: f64 = 604_800.0;
/// Longest lockstep answer timeout, s.
pub const MAX_ANSWER_TIMEOUT_S: f64 = 60.0;
/// Highest servo bandwidth, Hz (the servo substeps in proportion to it).
pub const MAX_SERVO_BANDWIDTH_HZ: f64 = 1000.0;

/// Every bad value: `(dotted key, what is required)`, in file order.
pub(super) fn problems(c: &EmulatorConfig) -> Vec<Bad> {
    let mut bad = Vec::new();
    let mut check = |ok: bool, key: &'static str, reason: &'static str| {
        if !ok {
            bad.push((key, reason));
        }
    };
    let t = &c.timing;
    check(
        (0.001..=0.1).contains(&t.sample_time_s),
        "timing.sample_time_s",
        "must be within 0.001..=0.1 s",
    );
    check(
        t.lockstep_answer_timeout_s > 0.0 && t.lockstep_answer_timeout_s <= MAX_ANSWER_TIMEOUT_S,
        "timing.lockstep_answer_timeout_s",
        "must be within (0, 60] s",
    );
    check(
        t.realtime_priority <= 99,
        "timing.realtime_priority",
        "must be 0..=99",
    );
    if finite_nonneg(&[t.duration_s]) {
        check(
            t.duration_s <= MAX_DURATION_S,
            "timing.duration_s",
            "must be at most 604800 s (a week)",
        );
    } else {
        check(false, "timing.duration_s", NONNEG);
    }

    let q = &c.krc.quality;
    let levels = [
        (
            "krc.quality.perfect_*",
            q.perfect_miss_rate,
            q.perfect_latency,
            q.perfect_jitter,
        ),
        (
            "krc.quality.ok_*",
            q.ok_miss_rate,
            q.ok_latency,
            q.ok_jitter,
        ),
        (
            "krc.quality.bad_*",
            q.bad_miss_rate,
            q.bad_latency,
            q.bad_jitter,
        ),
    ];
    for (key, miss, lat, jit) in levels {
        if finite_nonneg(&[miss, lat, jit]) {
            check(miss <= 1.0, key, "miss rate must be <= 1");
        } else {
            check(false, key, NONNEG);
        }
    }
    check(
        q.perfect_miss_rate <= q.ok_miss_rate && q.ok_miss_rate <= q.bad_miss_rate,
        "krc.quality",
        "miss rates must grow from perfect to ok to bad",
    );
    check(
        (1..=100).contains(&q.min_packets),
        "krc.quality.min_packets",
        "must be 1..=100",
    );
    let k = &c.krc;
    for (key, value) in [
        ("krc.mirror_tolerance_rad", k.mirror_tolerance_rad),
        ("krc.position_limit_margin_rad", k.position_limit_margin_rad),
        ("krc.cart_frame_tolerance", k.cart_frame_tolerance),
    ] {
        check(finite_nonneg(&[value]), key, NONNEG);
    }
    check(
        k.velocity_limit_scale > 0.0 && k.velocity_limit_scale <= 1.0,
        "krc.velocity_limit_scale",
        "must be in (0, 1]",
    );

    check(
        [10, 30].contains(&c.krl.strategy),
        "krl.strategy",
        "must be 10 (joint position) or 30 (joint impedance)",
    );
    check(
        [30, 40].contains(&c.krl.stanford_close_code),
        "krl.stanford_close_code",
        "must be 30 or 40",
    );

    let r = &c.robot;
    let limits = kinematics::JointLimits::lwr4();
    let inside = (0..7).all(|i| {
        let q = r.initial_joints_deg[i].to_radians();
        q > limits.position_lower[i] && q < limits.position_upper[i]
    });
    if finite(&r.initial_joints_deg) {
        check(
            inside,
            "robot.initial_joints_deg",
            "outside the joint position limits",
        );
    } else {
        check(false, "robot.initial_joints_deg", FINITE);
    }
    check(
        finite(&r.tcp_translation_m),
        "robot.tcp_translation_m",
        FINITE,
    );
    if let Some(reason) = unit_quaternion(&r.tcp_rotation) {
        check(false, "robot.tcp_rotation", reason);
    }
    check(
        finite_nonneg(&[r.encoder_noise_rad]),
        "robot.encoder_noise_rad",
        NONNEG,
    );
    check(
        finite_nonneg(&[r.torque_noise_nm]),
        "robot.torque_noise_nm",
        NONNEG,
    );
    check(finite(&[r.temperature_c]), "robot.temperature_c", FINITE);

    let s = &c.servo;
    if s.model == ServoModelKind::SecondOrder {
        check(
            s.bandwidth_hz > 0.0 && s.bandwidth_hz <= MAX_SERVO_BANDWIDTH_HZ,
            "servo.bandwidth_hz",
            "must be within (0, 1000] Hz",
        );
        check(
            s.damping_ratio.is_finite() && s.damping_ratio > 0.0,
            "servo.damping_ratio",
            "must be > 0",
        );
    }

    let n = &c.sensor;
    for (key, value) in [
        ("sensor.counts_per_force", n.counts_per_force),
        ("sensor.counts_per_torque", n.counts_per_torque),
    ] {
        check(value.is_finite() && value > 0.0, key, "must be > 0");
    }
    check(
        netft::config::RDT_RATE_RANGE.contains(&n.rdt_rate_hz),
        "sensor.rdt_rate_hz",
        "must be 1..=7000",
    );
    check(
        netft::config::RDT_BUFFER_RANGE.contains(&n.rdt_buffer_size),
        "sensor.rdt_buffer_size",
        "must be 1..=40",
    );
    if let Some(reason) = unit_quaternion(&n.mount_rotation) {
        check(false, "sensor.mount_rotation", reason);
    }
    check(
        finite(&n.mount_translation_m),
        "sensor.mount_translation_m",
        FINITE,
    );
    check(
        finite_nonneg(&[n.tool_mass_kg]),
        "sensor.tool_mass_kg",
        NONNEG,
    );
    check(finite(&n.tool_com_m), "sensor.tool_com_m", FINITE);
    check(
        finite_nonneg(&n.force_noise_n),
        "sensor.force_noise_n",
        NONNEG,
    );
    check(
        finite_nonneg(&n.torque_noise_nm),
        "sensor.torque_noise_nm",
        NONNEG,
    );
    for (key, values) in [
        ("sensor.force_offset_n", n.force_offset_n),
        ("sensor.torque_offset_nm", n.torque_offset_nm),
        ("sensor.force_drift_n_per_min", n.force_drift_n_per_min),
    ] {
        check(finite(&values), key, FINITE);
    }
    check(
        n.saturation_factor.is_finite() && n.saturation_factor > 0.0,
        "sensor.saturation_factor",
        "must be > 0",
    );
    bad
}
