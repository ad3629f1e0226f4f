//! The physical ranges a configuration must stay inside, and the check of the behaviour it
//! implies: every figure `check-config` derives (natural frequency, damping ratio, time
//! constants, bandwidths, cycle counts) must be finite and inside its range, or the file is
//! refused naming the key that sets it. `check-config`, the daemon's start and a reload all
//! go through [`super::Config::from_toml_str`], which runs this check last.

use super::derived::{AxisBehaviour, behaviour};
use super::keys::Sink;
use super::{Config, TarePolicy};

/// Largest magnitude of any gain entry (inertia kg m², mass kg, damping N s/m or Nm s/rad,
/// stiffness N/m or Nm/rad, inner-loop gains 1/s² and 1/s, `k_dis` 1/s, the pseudo-inverse
/// threshold and damping).
pub const MAX_GAIN: f64 = 1e6;
/// Longest time any derived figure may stand for (s): the slow time constant of an axis, a
/// count of cycles (1 hour).
pub const MAX_DERIVED_S: f64 = 3600.0;
/// Longest `sensor.stale_after_s` (s): a sensor silent for longer no longer guides the arm.
pub const MAX_STALE_S: f64 = 1.0;
/// Largest `sensor.over_range_ratio` (beyond it the over-range check is in effect off).
pub const MAX_OVER_RANGE_RATIO: f64 = 10.0;
/// Range of the explicit counts per N and per Nm (ATI boxes use 1e6 or so).
pub const COUNTS_PER_UNIT_RANGE: (f64, f64) = (1.0, 1e9);
/// Largest offset of a frame or a centre of mass from the flange, per axis (m).
pub const MAX_OFFSET_M: f64 = 2.0;
/// Largest tool mass carried by the sensor (kg; the LWR4+ payload is 7 kg).
pub const MAX_TOOL_MASS_KG: f64 = 100.0;
/// Largest force deadband and force limit (N), torque deadband and torque limit (Nm).
pub const MAX_FORCE_N: f64 = 1e4;
/// See [`MAX_FORCE_N`].
pub const MAX_TORQUE_NM: f64 = 1e3;
/// Largest joint velocity limit (rad/s).
pub const MAX_JOINT_VELOCITY: f64 = 10.0;
/// Largest joint acceleration limit and hold deceleration (rad/s²).
pub const MAX_JOINT_ACCELERATION: f64 = 1e3;
/// Largest `limits.max_translation_m` (m; the arm reaches 1.1 m).
pub const MAX_TRANSLATION_M: f64 = 2.0;
/// Range of `logging.rotate_duration_s` (s): a second to a week.
pub const ROTATE_DURATION_RANGE_S: (f64, f64) = (1.0, 604_800.0);

/// Checks the derived behaviour of a configuration that passed every key's own check.
pub(super) fn check(config: &Config, sink: &mut Sink) {
    let b = behaviour(config);
    let t = config.robot.sample_time_s;
    let nyquist = b.nyquist_rad_s;
    for (i, a) in b.admittance.iter().enumerate() {
        let (stiffness, inertia) = if i < 3 {
            ("admittance.stiffness_rotation", "inertia")
        } else {
            ("admittance.stiffness_translation", "mass_kg")
        };
        axis(
            sink,
            a,
            nyquist,
            ("admittance", stiffness, "admittance.damping", inertia),
        );
    }
    for a in &b.inner_loop {
        axis(
            sink,
            a,
            nyquist,
            ("inner loop", "inner_loop.k_p", "inner_loop.k_d", "1"),
        );
    }
    let cycles = |seconds: f64| seconds / t;
    let max_cycles = cycles(MAX_DERIVED_S);
    let s = &config.sensor;
    if let Some(fc) = s.conditioning.low_pass_cutoff_hz {
        let tau = 1.0 / (std::f64::consts::TAU * fc);
        if !within(cycles(tau), max_cycles) {
            sink.error(
                "sensor.filter_cutoff_hz",
                format!(
                    "the filter's time constant 1/(2 pi fc) = {tau:e} s is over {MAX_DERIVED_S} s ({max_cycles} cycles); use 0 to disable the filter"
                ),
            );
        }
    }
    let tare_s = f64::from(s.conditioning.tare_samples) * t;
    if s.conditioning.tare == TarePolicy::AtStart && !within(tare_s, MAX_DERIVED_S) {
        sink.error(
            "sensor.tare_samples",
            format!("a tare would take {tare_s} s, over {MAX_DERIVED_S} s"),
        );
    }
    let tf = config.logging.tf_rate_hz;
    if !within(cycles(1.0 / tf), max_cycles) {
        sink.error(
            "logging.tf_rate_hz",
            format!(
                "one pose every {} s is over {MAX_DERIVED_S} s ({max_cycles} cycles); at least {:e} Hz",
                1.0 / tf,
                1.0 / MAX_DERIVED_S
            ),
        );
    }
    let figures = [
        b.admittance_bandwidth_rad_s,
        b.inner_bandwidth_rad_s,
        b.bandwidth_ratio,
    ];
    if figures.iter().any(|x| !x.is_finite()) {
        sink.error(
            "admittance.stiffness_translation",
            format!(
                "the gains give non-finite bandwidths (admittance {}, inner loop {}, ratio {})",
                figures[0], figures[1], figures[2]
            ),
        );
    }
}

/// One axis: every figure finite, `w_n` below the Nyquist frequency `pi/T`, the slow time
/// constant at most [`MAX_DERIVED_S`]. `keys`: (loop name, key of K, key of B, name of M).
fn axis(
    sink: &mut Sink,
    a: &AxisBehaviour,
    nyquist: f64,
    keys: (&str, &'static str, &'static str, &str),
) {
    let (name, k_key, b_key, m_name) = keys;
    let what = format!(
        "{name} axis {} (M = {:e}, B = {:e}, K = {:e})",
        a.axis, a.inertia, a.damping, a.stiffness
    );
    let all = [
        a.natural_frequency_rad_s,
        a.damping_ratio,
        a.slow_time_constant_s,
        a.fast_time_constant_s.unwrap_or(1.0),
        a.damped_frequency_rad_s.unwrap_or(1.0),
        a.bandwidth_rad_s,
    ];
    if all.iter().any(|x| !x.is_finite() || *x <= 0.0) {
        sink.error(
            k_key,
            format!(
                "{what}: the derived figures are not finite and positive (w_n {}, zeta {}, time constant {} s, bandwidth {} rad/s)",
                a.natural_frequency_rad_s,
                a.damping_ratio,
                a.slow_time_constant_s,
                a.bandwidth_rad_s
            ),
        );
        return;
    }
    if a.natural_frequency_rad_s >= nyquist {
        sink.error(
            k_key,
            format!(
                "{what}: natural frequency sqrt(K/M) = {:.1} rad/s must be below the Nyquist frequency pi/T = {nyquist:.1} rad/s (lower K or raise {m_name})",
                a.natural_frequency_rad_s
            ),
        );
    }
    if a.slow_time_constant_s > MAX_DERIVED_S {
        // Overdamped: the slow pole is about K/B; underdamped: the envelope is 2M/B.
        let key = if a.damping_ratio > 1.0 { k_key } else { b_key };
        sink.error(
            key,
            format!(
                "{what}: slow time constant {:e} s is over {MAX_DERIVED_S} s (the axis would in effect not return)",
                a.slow_time_constant_s
            ),
        );
    }
}

/// `x` is finite and at most `max` (NaN fails).
fn within(x: f64, max: f64) -> bool {
    x.is_finite() && x <= max
}
