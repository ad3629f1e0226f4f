//! The behaviour a configuration implies, as `check-config` prints it.
//!
//! Admittance, per axis at the equilibrium (`x_d^r = 1`): linearised, each axis obeys
//! `M e'' + B e' + K e = f` with `M` the inertia (rotation) or mass (translation), `B` the
//! diagonal of `B_d` and `K` the linearised stiffness of the configured law. `K` is taken
//! from the controller's own stiffness wrench ([`control::stiffness`]) by central
//! differences, so it is `K_φ` and `K_p` for both ACLog and ACIm (eq. 12 and 26 at identity)
//! without restating the algebra here. Inner loop, per axis of `ỹ`: `ÿ + K_D ẏ + K_P y = 0`.
//! Then `ω_n = √(K/M)`, `ζ = B / (2√(K M))`, poles, time constants, and the -3 dB bandwidth
//! of `K / (M s² + B s + K)`.

use std::fmt;

use control::{AdmittanceLaw, Gains};
use dq::{DualQuaternion, Matrix6, Quaternion, Vector3, Vector6};
use serde::Serialize;

use super::{Calibration, Config, DeadbandMode, DesiredPose, TarePolicy};

/// Axis names in the controller's `[rotation; translation]` order.
pub const AXES: [&str; 6] = ["rx", "ry", "rz", "x", "y", "z"];
/// The inner loop should be at least this many times faster than the admittance.
pub const MIN_BANDWIDTH_RATIO: f64 = 3.0;
/// Below this damping ratio the admittance is called underdamped (a warning).
pub const MIN_DAMPING_RATIO: f64 = 0.5;
/// A bandwidth above this fraction of the Nyquist frequency `π/T` is a warning.
pub const MAX_NYQUIST_FRACTION: f64 = 0.2;
/// `ω_n T` above this: the explicitly integrated stiffness nears its stability limit (2).
pub const MAX_OMEGA_T: f64 = 0.5;

/// One axis of a second-order system `M s² + B s + K`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisBehaviour {
    /// `rx`, `ry`, `rz`, `x`, `y`, `z`.
    pub axis: &'static str,
    /// `M` (kg m² or kg; 1 for the inner loop).
    pub inertia: f64,
    /// `B` (Nm s/rad or N s/m; `K_D` for the inner loop).
    pub damping: f64,
    /// `K` (Nm/rad or N/m; `K_P` for the inner loop).
    pub stiffness: f64,
    /// `ω_n = √(K/M)` (rad/s).
    pub natural_frequency_rad_s: f64,
    /// `ω_n / 2π` (Hz).
    pub natural_frequency_hz: f64,
    /// `ζ = B / (2√(K M))`.
    pub damping_ratio: f64,
    /// `overdamped`, `critically damped` or `underdamped`.
    pub regime: &'static str,
    /// Time constant of the slowest pole, or of the envelope when underdamped (s).
    pub slow_time_constant_s: f64,
    /// Time constant of the fast pole when overdamped (s).
    pub fast_time_constant_s: Option<f64>,
    /// Damped oscillation frequency when underdamped (rad/s).
    pub damped_frequency_rad_s: Option<f64>,
    /// -3 dB frequency of `K / (M s² + B s + K)` (rad/s).
    pub bandwidth_rad_s: f64,
}

impl AxisBehaviour {
    /// The behaviour of `M s² + B s + K` (all > 0).
    pub fn second_order(axis: &'static str, m: f64, b: f64, k: f64) -> Self {
        let omega = (k / m).sqrt();
        let zeta = b / (2.0 * (k * m).sqrt());
        let (regime, slow, fast, damped) = if (zeta - 1.0).abs() <= 1e-9 {
            ("critically damped", 1.0 / omega, None, None)
        } else if zeta > 1.0 {
            // ζ - √(ζ²-1) = 1/(ζ + √(ζ²-1)), computed without cancellation.
            let root = zeta + (zeta * zeta - 1.0).sqrt();
            ("overdamped", root / omega, Some(1.0 / (omega * root)), None)
        } else {
            let wd = omega * (1.0 - zeta * zeta).sqrt();
            ("underdamped", 1.0 / (zeta * omega), None, Some(wd))
        };
        // |K / (K - M ω² + j B ω)|² = ½  ⇔  M² u² + (B² - 2KM) u - K² = 0,  u = ω².
        let c = b * b - 2.0 * k * m;
        let u = (-c + (c * c + 4.0 * m * m * k * k).sqrt()) / (2.0 * m * m);
        Self {
            axis,
            inertia: m,
            damping: b,
            stiffness: k,
            natural_frequency_rad_s: omega,
            natural_frequency_hz: omega / std::f64::consts::TAU,
            damping_ratio: zeta,
            regime,
            slow_time_constant_s: slow,
            fast_time_constant_s: fast,
            damped_frequency_rad_s: damped,
            bandwidth_rad_s: u.sqrt(),
        }
    }
}

/// The effector as translation and rotation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Frame {
    /// Translation (m).
    pub translation_m: [f64; 3],
    /// Rotation `[w, x, y, z]`.
    pub rotation: [f64; 4],
}

impl Frame {
    fn of(x: &DualQuaternion) -> Self {
        Self {
            translation_m: x.translation().into(),
            rotation: x.rotation().vec4().into(),
        }
    }
}

/// Everything `check-config` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Behaviour {
    /// Where the configuration came from.
    pub source: String,
    /// `aclog` or `acim`.
    pub law: &'static str,
    /// FRI sample time (s).
    pub sample_time_s: f64,
    /// `π / T` (rad/s).
    pub nyquist_rad_s: f64,
    /// Admittance per axis at the equilibrium.
    pub admittance: Vec<AxisBehaviour>,
    /// Inner loop per axis.
    pub inner_loop: Vec<AxisBehaviour>,
    /// Largest admittance bandwidth over the axes (rad/s).
    pub admittance_bandwidth_rad_s: f64,
    /// Smallest inner-loop bandwidth over the axes (rad/s).
    pub inner_bandwidth_rad_s: f64,
    /// `inner_bandwidth / admittance_bandwidth`.
    pub bandwidth_ratio: f64,
    /// Linearised stiffness matrix of the law at the equilibrium (6x6, rows `[τ; f]`).
    pub linearised_stiffness: [[f64; 6]; 6],
    /// Flange-to-tool frame.
    pub tool: Frame,
    /// Effector in the last DH frame (flange then tool).
    pub effector: Frame,
    /// Desired pose, in words.
    pub desired_pose: String,
    /// Sensor conditioning, in words.
    pub sensor: String,
    /// Joint velocity limits (rad/s).
    pub joint_velocity: [f64; 7],
    /// Joint acceleration limits (rad/s²).
    pub joint_acceleration: [f64; 7],
    /// Other limits: `(key, value, unit)`.
    pub limits: Vec<(&'static str, f64, &'static str)>,
    /// Reload ramp (s).
    pub reload_ramp_s: f64,
    /// Facts worth knowing that are not problems.
    pub notes: Vec<String>,
    /// Tuning that deserves a second look (the file is still valid).
    pub warnings: Vec<String>,
}

/// The linearised stiffness `∂(stiffness wrench)/∂(displacement)` at `x_d^r = 1` of the
/// configured law, by central differences (columns: rotation angles, then translations).
pub fn linearised_stiffness(gains: &Gains) -> Matrix6 {
    const STEP: f64 = 1e-6;
    let wrench = |d: &DualQuaternion| -> Vector6 {
        match gains.options().law {
            AdmittanceLaw::AcLog => {
                let y = d.switched_log().vec6();
                control::stiffness::aclog_stiffness_wrench(&d.short_way(), &y, gains)
            }
            AdmittanceLaw::AcIm => control::stiffness::acim_stiffness_wrench(&d.short_way(), gains),
        }
    };
    let displaced = |j: usize, e: f64| {
        let mut unit = Vector3::zeros();
        unit[j % 3] = 1.0;
        if j < 3 {
            DualQuaternion::from_rotation(Quaternion::from_axis_angle(&unit, e))
        } else {
            DualQuaternion::from_translation(&(unit * e))
        }
    };
    let mut k = Matrix6::zeros();
    for j in 0..6 {
        let column = (wrench(&displaced(j, STEP)) - wrench(&displaced(j, -STEP))) / (2.0 * STEP);
        k.set_column(j, &column);
    }
    k
}

fn off_diagonal_max(m: &Matrix6) -> f64 {
    let mut worst: f64 = 0.0;
    for r in 0..6 {
        for c in 0..6 {
            if r != c {
                worst = worst.max(m[(r, c)].abs());
            }
        }
    }
    worst
}

/// The behaviour of a validated configuration.
pub fn behaviour(config: &Config) -> Behaviour {
    let spec = config.gains.spec();
    let t = config.robot.sample_time_s;
    let nyquist = std::f64::consts::PI / t;
    let k_lin = linearised_stiffness(&config.gains);
    let m_d = config.gains.m_d();
    let b_d = &spec.admittance.damping;
    let admittance: Vec<AxisBehaviour> = (0..6)
        .map(|i| {
            AxisBehaviour::second_order(AXES[i], m_d[(i, i)], b_d[(i, i)], k_lin[(i, i)].abs())
        })
        .collect();
    let inner_loop: Vec<AxisBehaviour> = (0..6)
        .map(|i| {
            AxisBehaviour::second_order(
                AXES[i],
                1.0,
                spec.inner.k_d[(i, i)],
                spec.inner.k_p[(i, i)],
            )
        })
        .collect();
    let admittance_bw = admittance
        .iter()
        .map(|a| a.bandwidth_rad_s)
        .fold(0.0, f64::max);
    let inner_bw = inner_loop
        .iter()
        .map(|a| a.bandwidth_rad_s)
        .fold(f64::INFINITY, f64::min);
    let ratio = inner_bw / admittance_bw;

    let mut notes = Vec::new();
    let mut warnings = Vec::new();
    // Relative size of the largest off-diagonal entry; the stiffness is a finite difference,
    // so its tolerance is looser.
    let relative = |m: &Matrix6| off_diagonal_max(m) / m.amax().max(f64::MIN_POSITIVE);
    let coupled = [
        ("M_d", relative(m_d), 1e-12),
        ("B_d", relative(b_d), 1e-12),
        ("the linearised stiffness", relative(&k_lin), 1e-6),
        ("K_P", relative(&spec.inner.k_p), 1e-12),
        ("K_D", relative(&spec.inner.k_d), 1e-12),
    ];
    for (name, off, tolerance) in coupled {
        if off > tolerance {
            notes.push(format!(
                "{name} is not diagonal: per-axis values use its diagonal entries (coupled modes not shown)"
            ));
        }
    }
    if ratio < MIN_BANDWIDTH_RATIO {
        warnings.push(format!(
            "the inner loop (-3 dB at {inner_bw:.3} rad/s) is not at least {MIN_BANDWIDTH_RATIO}x faster than the admittance ({admittance_bw:.3} rad/s): ratio {ratio:.2}"
        ));
    }
    for a in &admittance {
        if a.damping_ratio < MIN_DAMPING_RATIO {
            warnings.push(format!(
                "admittance axis {} is underdamped (zeta = {:.3} < {MIN_DAMPING_RATIO}): it overshoots and rings after a release",
                a.axis, a.damping_ratio
            ));
        }
    }
    for (name, axes) in [("admittance", &admittance), ("inner loop", &inner_loop)] {
        for a in axes {
            if a.bandwidth_rad_s > MAX_NYQUIST_FRACTION * nyquist {
                warnings.push(format!(
                    "{name} axis {}: bandwidth {:.1} rad/s is near the Nyquist frequency {nyquist:.1} rad/s of the {t} s sample time",
                    a.axis, a.bandwidth_rad_s
                ));
            } else if a.natural_frequency_rad_s * t > MAX_OMEGA_T {
                warnings.push(format!(
                    "{name} axis {}: omega_n T = {:.2} (> {MAX_OMEGA_T}); the discrete loop nears its stability limit (2)",
                    a.axis,
                    a.natural_frequency_rad_s * t
                ));
            }
        }
    }
    if let Some(fast) = admittance
        .iter()
        .filter_map(|a| a.fast_time_constant_s)
        .reduce(f64::min)
        && fast < 2.0 * t
    {
        notes.push(format!(
            "the fast admittance pole (time constant {:.2} ms, about M/B) is within two sample times: the velocity follows a force step within a cycle or two; the controller integrates the damping implicitly, so this is stable",
            fast * 1e3
        ));
    }
    let s = &config.sensor;
    let c = &s.conditioning;
    let calibration = match s.calibration {
        Calibration::Auto => "from the box's netftapi2.xml".to_owned(),
        Calibration::Explicit {
            counts_per_force,
            counts_per_torque,
        } => format!("explicit ({counts_per_force} counts/N, {counts_per_torque} counts/Nm)"),
    };
    let filter = c
        .low_pass_cutoff_hz
        .map_or("no low-pass".to_owned(), |f| format!("low-pass {f} Hz"));
    let sensor = format!(
        "calibration {calibration}; RDT {} Hz; {filter}; deadband {} N / {} Nm ({}); tare {} over {} samples; tool {} kg; stale after {} s ({} cycles)",
        s.rdt_rate_hz,
        c.deadband_force_n,
        c.deadband_torque_nm,
        match c.deadband_mode {
            DeadbandMode::Shrink => "shrink",
            DeadbandMode::Zero => "zero",
        },
        match c.tare {
            TarePolicy::OnRequest => "on request",
            TarePolicy::AtStart => "at start",
        },
        c.tare_samples,
        s.tool_mass_kg,
        s.stale_after_s,
        s.stale_after_cycles(t),
    );
    if f64::from(s.rdt_rate_hz) < 1.0 / t {
        warnings.push(format!(
            "the sensor streams at {} Hz, slower than the {} Hz control loop: some cycles reuse the last sample",
            s.rdt_rate_hz,
            1.0 / t
        ));
    }
    let desired_pose = match config.desired_pose {
        DesiredPose::AtStart => "the effector pose when command mode starts".to_owned(),
        DesiredPose::Joints { q, pose } => {
            let f = Frame::of(&pose);
            format!(
                "FK of joints {q:?}: translation {:?} m, rotation {:?}",
                f.translation_m, f.rotation
            )
        }
        DesiredPose::Pose(x) => {
            let f = Frame::of(&x);
            format!(
                "translation {:?} m, rotation {:?} (base frame)",
                f.translation_m, f.rotation
            )
        }
    };
    let l = &config.limits;
    Behaviour {
        source: config.source.clone(),
        law: match spec.options.law {
            AdmittanceLaw::AcLog => "aclog",
            AdmittanceLaw::AcIm => "acim",
        },
        sample_time_s: t,
        nyquist_rad_s: nyquist,
        admittance,
        inner_loop,
        admittance_bandwidth_rad_s: admittance_bw,
        inner_bandwidth_rad_s: inner_bw,
        bandwidth_ratio: ratio,
        linearised_stiffness: k_lin.transpose().into(),
        tool: Frame::of(&config.robot.tool),
        effector: Frame::of(&config.robot.effector),
        desired_pose,
        sensor,
        joint_velocity: l.joint_velocity.into(),
        joint_acceleration: l.joint_acceleration.into(),
        limits: vec![
            ("joint_position_margin", l.joint_position_margin, "rad"),
            ("max_translation_m", l.max_translation_m, "m"),
            ("max_rotation_rad", l.max_rotation_rad, "rad"),
            ("max_force_n", l.max_force_n, "N"),
            ("max_torque_nm", l.max_torque_nm, "Nm"),
            ("hold_deceleration", l.hold_deceleration, "rad/s^2"),
        ],
        reload_ramp_s: config.reload.ramp_s,
        notes,
        warnings,
    }
}

fn axis_table(
    f: &mut fmt::Formatter<'_>,
    rows: &[AxisBehaviour],
    names: (&str, &str, &str),
) -> fmt::Result {
    writeln!(
        f,
        "  {:<4} {:>10} {:>10} {:>10} {:>10} {:>9} {:>9}  {:<18} {:>10} {:>10}",
        "axis",
        names.0,
        names.1,
        names.2,
        "w_n rad/s",
        "w_n Hz",
        "zeta",
        "regime",
        "tau_slow s",
        "bw rad/s"
    )?;
    for a in rows {
        writeln!(
            f,
            "  {:<4} {:>10.4} {:>10.4} {:>10.4} {:>10.3} {:>9.3} {:>9.3}  {:<18} {:>10.4} {:>10.4}",
            a.axis,
            a.inertia,
            a.damping,
            a.stiffness,
            a.natural_frequency_rad_s,
            a.natural_frequency_hz,
            a.damping_ratio,
            a.regime,
            a.slow_time_constant_s,
            a.bandwidth_rad_s
        )?;
    }
    Ok(())
}

/// The human-readable summary.
impl fmt::Display for Behaviour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}: valid", self.source)?;
        writeln!(
            f,
            "law: {}    sample time: {} s ({} Hz, Nyquist {:.1} rad/s)",
            self.law,
            self.sample_time_s,
            1.0 / self.sample_time_s,
            self.nyquist_rad_s
        )?;
        writeln!(
            f,
            "admittance at the equilibrium (M e'' + B e' + K e = f per axis):"
        )?;
        axis_table(f, &self.admittance, ("M", "B", "K"))?;
        let fastest = self
            .admittance
            .iter()
            .filter_map(|a| a.fast_time_constant_s)
            .reduce(f64::min);
        if let Some(fast) = fastest {
            writeln!(
                f,
                "  fast pole (overdamped axes): time constant {:.3} ms, about M/B",
                fast * 1e3
            )?;
        }
        writeln!(f, "inner loop (y'' + K_D y' + K_P y = 0 per axis):")?;
        axis_table(f, &self.inner_loop, ("1", "K_D", "K_P"))?;
        writeln!(
            f,
            "bandwidth: admittance {:.4} rad/s, inner loop {:.4} rad/s, ratio {:.1}",
            self.admittance_bandwidth_rad_s, self.inner_bandwidth_rad_s, self.bandwidth_ratio
        )?;
        writeln!(
            f,
            "tool: translation {:?} m, rotation {:?}",
            self.tool.translation_m, self.tool.rotation
        )?;
        writeln!(
            f,
            "effector (last DH frame): translation {:?} m, rotation {:?}",
            self.effector.translation_m, self.effector.rotation
        )?;
        writeln!(f, "desired pose: {}", self.desired_pose)?;
        writeln!(f, "sensor: {}", self.sensor)?;
        writeln!(
            f,
            "limits: joint_velocity {:?} rad/s, joint_acceleration {:?} rad/s^2",
            self.joint_velocity, self.joint_acceleration
        )?;
        let others: Vec<String> = self
            .limits
            .iter()
            .map(|(k, v, u)| format!("{k} {v} {u}"))
            .collect();
        writeln!(f, "        {}", others.join(", "))?;
        writeln!(f, "reload: gains blended in over {} s", self.reload_ramp_s)?;
        for n in &self.notes {
            writeln!(f, "note: {n}")?;
        }
        for w in &self.warnings {
            writeln!(f, "warning: {w}")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_matches_closed_forms() {
        let a = AxisBehaviour::second_order("x", 1.5, 300.0, 80.0);
        assert!((a.natural_frequency_rad_s - (80.0f64 / 1.5).sqrt()).abs() < 1e-12);
        assert!((a.damping_ratio - 300.0 / (2.0 * (120.0f64).sqrt())).abs() < 1e-12);
        assert_eq!(a.regime, "overdamped");
        // Slow pole ≈ K/B for heavy damping; the exact root of 1.5 s² + 300 s + 80.
        let disc = (300.0f64 * 300.0 - 4.0 * 1.5 * 80.0).sqrt();
        let slow_pole = (-300.0 + disc) / 3.0;
        assert!((a.slow_time_constant_s + 1.0 / slow_pole).abs() < 1e-9);
        let fast_pole = (-300.0 - disc) / 3.0;
        assert!((a.fast_time_constant_s.unwrap() + 1.0 / fast_pole).abs() < 1e-12);
        // -3 dB point: |K / (K - M w² + j B w)| = 1/√2.
        let w = a.bandwidth_rad_s;
        let mag = 80.0 / ((80.0 - 1.5 * w * w).powi(2) + (300.0 * w).powi(2)).sqrt();
        assert!((mag - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);

        let c = AxisBehaviour::second_order("x", 1.0, 10.0, 25.0);
        assert_eq!(c.regime, "critically damped");
        assert!((c.slow_time_constant_s - 0.2).abs() < 1e-12);
        let u = AxisBehaviour::second_order("x", 1.0, 1.0, 25.0);
        assert_eq!(u.regime, "underdamped");
        assert!((u.damped_frequency_rad_s.unwrap() - (25.0f64 - 0.25).sqrt()).abs() < 1e-12);
        assert!((u.slow_time_constant_s - 2.0).abs() < 1e-12);
    }

    #[test]
    fn linearised_stiffness_is_k_phi_and_k_p_for_both_laws() {
        let mut spec = control::GainSpec::paper();
        spec.admittance.k_phi = dq::Matrix3::from_diagonal(&Vector3::new(10.0, 20.0, 30.0));
        spec.admittance.k_p = dq::Matrix3::from_diagonal(&Vector3::new(40.0, 50.0, 60.0));
        let gains = Gains::new(spec).unwrap();
        let expected = Vector6::new(10.0, 20.0, 30.0, 40.0, 50.0, 60.0);
        for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
            let g = gains.with_options(control::Options {
                law,
                ..*gains.options()
            });
            let k = linearised_stiffness(&g);
            for i in 0..6 {
                assert!(
                    (k[(i, i)].abs() - expected[i]).abs() < 1e-4,
                    "{law:?} axis {i}: {}",
                    k[(i, i)]
                );
            }
            assert!(off_diagonal_max(&k) < 1e-4, "{law:?}: {k}");
        }
    }

    #[test]
    fn shipped_config_behaves_like_the_paper_without_warnings() {
        let b = behaviour(&Config::shipped().unwrap());
        for a in &b.admittance {
            assert!(
                (a.natural_frequency_rad_s - 7.302967433402214).abs() < 1e-5,
                "{a:?}"
            );
            assert!((a.damping_ratio - 13.693063937629153).abs() < 1e-5, "{a:?}");
        }
        for a in &b.inner_loop {
            assert!((a.natural_frequency_rad_s - 5.0).abs() < 1e-12);
            assert_eq!(a.regime, "critically damped");
        }
        assert!(b.bandwidth_ratio > MIN_BANDWIDTH_RATIO);
        assert!(b.warnings.is_empty(), "{:?}", b.warnings);
        assert!(
            b.notes.iter().all(|n| !n.contains("not diagonal")),
            "{:?}",
            b.notes
        );
    }
}
