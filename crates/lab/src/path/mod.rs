//! `dq-lab path`: a path through the whole stack, in free motion and under a push.
//!
//! Two runs of fri-emulator (in this process, lockstep at 5 ms) and the daemon with the
//! shipped configuration (`realtime.require = false`, `pacing = "lockstep"`, no live view, no
//! streamed reference), on loopback with ports the OS picks ([`run`]). In each the daemon
//! gets, over its control socket, a `trajectory`: a square of [`SIDE_M`] in the base x–y
//! plane from the desired pose it has and back, four segments of [`SEGMENT_S`] each (the
//! waypoints at 5, 10, 15 and 20 s), the rotation kept. Every segment is the motion
//! generator's quintic rest to rest, so the path stops at each corner.
//!
//! - Run A, free motion: no external wrench; the plan is sent after [`run::REST_BEFORE_S`]
//!   in command mode. Measured: the tracking error `|p(x) − p(x_d)|` (max, RMS) and the
//!   rotation error while the plan runs.
//! - Run B, a push: `--force-n` (8 N) along base +z, perpendicular to the path, from 1 s of
//!   emulated time to the end of the run (0.5 s ramp); the plan is sent after
//!   [`PUSH_SETTLE_S`] of emulated time (B/K = 3.75 s with the shipped gains, so the
//!   admittance has settled to 5e-4 of its step). Under ACLog the displacement from a moving
//!   x_d obeys the same dynamics as at rest, so `d_z = z(x) − z(x_d)` stays at `F/K` along
//!   the whole path: the apparent stiffness `F_z / d_z` per cycle, with `F_z` the
//!   conditioned force along base z the controller used (the cycle record's
//!   `sensor.wrench`, base frame: after the shipped 0.5 N "shrink" deadband), is compared
//!   with K = `stiffness_translation`, over the whole path and without the
//!   [`CORNER_WINDOW_S`] after each corner (the start and the waypoints at 5, 10, 15 s).
//!   The [`TOLERANCE`] applies to every cycle of the whole path.
//!
//! Figures ([`plots`]): `path_free.png`, `tracking_error.png`, `push_stiffness.png`; the
//! report ([`PathReport::render`]) goes to `path_report.txt` and stdout, and as JSON to
//! `path_report.json`.
//!
//! # Measured
//!
//! `dq-lab path` (defaults: `--force-n 8 --out dq-lab-path`) on the project VM (2 cores),
//! both runs about 3 s of wall time together in a debug build (run A 4.9k cycles, run B
//! 10.5k; the plan starts 0.6–1.5 s of emulated time after it is sent, while lockstep keeps
//! cycling through the dry run):
//!
//! - run A: tracking max 0.020 mm, RMS 0.013 mm (peaks at each segment's acceleration and
//!   deceleration; the daemon's dry run with an ideal servo says 0.02 mm), rotation error
//!   max 7.7e-6 rad;
//! - run B: apparent stiffness over the whole path mean 80.01 N/m (+0.01 %), min 78.97
//!   (−1.29 %), max 80.97 (+1.22 %); without 1 s after each corner the same to 0.01 %: no
//!   transient at the corners, so the 3 % is checked on every cycle of the whole path. The
//!   per-cycle spread is the conditioned force's noise (σ 0.027 N on 7.32 N) over a
//!   displacement that follows it through the B/K = 3.75 s lag; it scales as 1/F (2 N gives
//!   ±6.5 % per cycle with the mean still within 0.04 %).
//! - the force the controller used is 7.318 N along z and 0.184 N along x, not F − 0.5 N =
//!   7.5 N: the shipped "shrink" deadband acts per axis of the tool frame, whose z axis is
//!   30° from base −z at this pose, so the push loses 0.5 N on two tool axes and turns
//!   0.18 N sideways. The tool sits at F/K for that force on all three axes (mean
//!   p(x) − p(x_d) = [2.292, 0, 91.46] mm against F/K = [2.298, 0, 91.48] mm): the 2.3 mm
//!   in-plane offset of run B is that sideways force, not a tracking error.
//! - at 15 N run B's plan is refused: the dry run starts from the measured (pushed) joints,
//!   and about 0.18 m above x_d the inner loop's Jacobian is near singular ("at t = 0.005 s
//!   the arm would come near a singular configuration (the inner loop damps its
//!   pseudo-inverse; smallest singular value 0.0106)"); up to 13.5 N it runs, the stiffness
//!   within 0.8 % on every cycle.

pub mod metrics;
pub mod plots;
pub mod run;

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context as _;
use fri_emulator::scenario::WrenchSegment;
use serde::Serialize;

use metrics::{Sample, Stiffness, Tracking};
use run::{DT_S, RunLog, RunSpec};

/// Side of the square, m.
pub const SIDE_M: f64 = 0.08;
/// Duration of each of its four segments, s.
pub const SEGMENT_S: f64 = 5.0;
/// Emulated time at which run B's push starts, s, and its ramp, s.
pub const PUSH_START_S: f64 = 1.0;
/// See [`PUSH_START_S`].
pub const PUSH_RAMP_S: f64 = 0.5;
/// Run B sends the plan after this much emulated time, s (8 time constants B/K).
pub const PUSH_SETTLE_S: f64 = 30.0;
/// Cycles this long after each corner are left out of the second set of statistics, s.
pub const CORNER_WINDOW_S: f64 = 1.0;
/// Relative deviation of the apparent stiffness from K accepted on every cycle of the path.
pub const TOLERANCE: f64 = 0.03;
/// Default push, N.
pub const DEFAULT_FORCE_N: f64 = 8.0;

/// Settings of `dq-lab path`.
#[derive(Debug, Clone)]
pub struct PathOptions {
    /// Where the figures and the report go (created if missing).
    pub out: PathBuf,
    /// The push of run B along base +z, N.
    pub force_n: f64,
    /// Wall-clock bound of each run.
    pub wall_limit: Duration,
    /// Progress lines on stderr.
    pub progress: bool,
}

impl Default for PathOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("dq-lab-path"),
            force_n: DEFAULT_FORCE_N,
            wall_limit: Duration::from_secs(300),
            progress: false,
        }
    }
}

/// The square's waypoints: times from the plan's start (s) and offsets from its start (m).
pub fn square() -> Vec<(f64, [f64; 3])> {
    let (s, t) = (SIDE_M, SEGMENT_S);
    vec![
        (t, [s, 0.0, 0.0]),
        (2.0 * t, [s, s, 0.0]),
        (3.0 * t, [0.0, s, 0.0]),
        (4.0 * t, [0.0, 0.0, 0.0]),
    ]
}

/// The corners: the plan's start and every waypoint but the last (s from the start).
pub fn corners() -> Vec<f64> {
    std::iter::once(0.0)
        .chain(square().iter().map(|w| w.0))
        .take(4)
        .collect()
}

/// One run as the report has it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// Plan id the daemon gave.
    pub plan_id: u32,
    /// The daemon's message for the plan (its dry run).
    pub reply: String,
    /// Emulated time when the plan started (s, the daemon's cycles).
    pub plan_start_s: f64,
    /// Its duration, s (cycles between its start and end events).
    pub plan_duration_s: f64,
    /// Desired translation when it was sent, m.
    pub start_translation_m: [f64; 3],
    /// Cycles logged.
    pub cycles: usize,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// `|p(x) − p(x_d)|` over the plan.
    pub tracking: Tracking,
    /// The same in the path's plane (x–y).
    pub tracking_xy: Tracking,
}

impl RunReport {
    fn of(log: &RunLog, samples: &[Sample]) -> Self {
        let (first, last) = log.plan_cycles;
        Self {
            plan_id: log.plan_id,
            reply: log.reply.clone(),
            plan_start_s: first as f64 * DT_S,
            plan_duration_s: (last - first) as f64 * DT_S,
            start_translation_m: log.start_translation_m,
            cycles: log.records.len(),
            wall_s: log.wall_s,
            tracking: metrics::tracking(samples, Sample::error_norm),
            tracking_xy: metrics::tracking(samples, Sample::error_xy),
        }
    }
}

/// Run B's stiffness check.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PushReport {
    /// The push along base +z, N.
    pub force_n: f64,
    /// The shipped deadband on each force axis (N) and its mode.
    pub deadband_n: f64,
    /// See `deadband_n`.
    pub deadband_mode: &'static str,
    /// K = `stiffness_translation` (first diagonal entry), N/m.
    pub k: f64,
    /// Over every cycle of the plan.
    pub whole: Stiffness,
    /// Without [`CORNER_WINDOW_S`] after each corner.
    pub away_from_corners: Stiffness,
    /// Mean conditioned force over the plan, N (base frame).
    pub force_mean_n: [f64; 3],
    /// Mean `p(x) − p(x_d)` over the plan, mm.
    pub displacement_mean_mm: [f64; 3],
    /// Mean `F / K` over the plan, mm: the spring's displacement for the force used.
    pub predicted_mm: [f64; 3],
    /// Angle of the tool's z axis from base −z at the plan's start, degrees: the deadband
    /// acts per axis of the tool frame, so a tilted tool shrinks a base-z push by more
    /// than the band and turns part of it sideways.
    pub tool_z_from_down_deg: f64,
    /// Every cycle of the whole path within [`TOLERANCE`] of K.
    pub within_tolerance: bool,
}

/// What `dq-lab path` found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PathReport {
    /// Run A.
    pub free: RunReport,
    /// Run B.
    pub push: RunReport,
    /// Run B's apparent stiffness.
    pub stiffness: PushReport,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// The report and the samples behind the figures.
#[derive(Debug, Clone)]
pub struct PathOutcome {
    /// The numbers.
    pub report: PathReport,
    /// Run A's plan cycles.
    pub free: Vec<Sample>,
    /// Run B's plan cycles.
    pub push: Vec<Sample>,
}

/// Both runs, the figures and the report file.
///
/// # Errors
/// A run failed (see [`run::run`]), or the output folder or a file cannot be written.
pub fn run(options: &PathOptions) -> anyhow::Result<PathOutcome> {
    anyhow::ensure!(
        options.force_n.is_finite() && options.force_n > 0.0,
        "--force-n must be a positive number of newtons, not {}",
        options.force_n
    );
    let base = RunSpec {
        label: "free",
        wrench: Vec::new(),
        start_after_s: 0.0,
        waypoints: square(),
        wall_limit: options.wall_limit,
        progress: options.progress,
    };
    let free_log = run::run(&base)?;
    let push_spec = RunSpec {
        label: "push",
        wrench: vec![WrenchSegment {
            start_s: PUSH_START_S,
            // The end of the run: the emulator stops long before.
            end_s: 1e6,
            ramp_s: PUSH_RAMP_S,
            force_n: [0.0, 0.0, options.force_n],
            torque_nm: [0.0; 3],
        }],
        start_after_s: PUSH_SETTLE_S,
        ..base
    };
    let push_log = run::run(&push_spec)?;
    let free = metrics::samples(&free_log.records, free_log.plan_cycles);
    let push = metrics::samples(&push_log.records, push_log.plan_cycles);
    anyhow::ensure!(
        !free.is_empty() && !push.is_empty(),
        "no commanding cycle during a plan ({} free, {} push)",
        free.len(),
        push.len()
    );
    let config = &push_log.config;
    let k = config.gains.spec().admittance.k_p[(0, 0)];
    let corners = corners();
    let whole = metrics::stiffness(&push, k, |_| true);
    let away = metrics::stiffness(&push, k, |s| {
        !metrics::near_corner(s.t_s, &corners, CORNER_WINDOW_S)
    });
    let conditioning = &config.sensor.conditioning;
    let stiffness = PushReport {
        force_n: options.force_n,
        deadband_n: conditioning.deadband_force_n,
        deadband_mode: match conditioning.deadband_mode {
            dq_admittance::config::DeadbandMode::Shrink => "shrink",
            dq_admittance::config::DeadbandMode::Zero => "zero",
        },
        k,
        whole,
        away_from_corners: away,
        force_mean_n: metrics::mean(&push, |s| s.force_n),
        displacement_mean_mm: metrics::mean(&push, |s| s.error().map(|e| e * 1e3)),
        predicted_mm: metrics::mean(&push, |s| s.force_n.map(|f| f / k * 1e3)),
        tool_z_from_down_deg: push_log
            .records
            .iter()
            .find(|r| r.cycle == push_log.plan_cycles.0)
            .map_or(f64::NAN, |r| metrics::tool_z_from_down_deg(&r.output.x)),
        within_tolerance: whole.cycles > 0 && whole.worst_deviation <= TOLERANCE,
    };
    let mut report = PathReport {
        free: RunReport::of(&free_log, &free),
        push: RunReport::of(&push_log, &push),
        stiffness,
        files: Vec::new(),
    };
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("creating {}", options.out.display()))?;
    report.files = plots::write_all(&options.out, &free, &push, &report)?;
    let text_file = options.out.join("path_report.txt");
    let json_file = options.out.join("path_report.json");
    report.files.extend([text_file.clone(), json_file.clone()]);
    write_text(&text_file, &report.render())?;
    write_text(&json_file, &serde_json::to_string_pretty(&report)?)?;
    Ok(PathOutcome { report, free, push })
}

fn write_text(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

impl PathReport {
    /// The report as text.
    pub fn render(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let s = &self.stiffness;
        let _ = writeln!(
            out,
            "dq-lab path: square of {:.0} mm in the base x-y plane, 4 segments of {SEGMENT_S} s \
             (quintic, rest at each corner), rotation kept",
            SIDE_M * 1e3
        );
        let _ = writeln!(
            out,
            "emulator and daemon in lockstep at 5 ms, shipped config (ACLog, K = {} N/m)\n",
            s.k
        );
        for (name, r) in [
            ("Run A, free motion", &self.free),
            ("Run B, push", &self.push),
        ] {
            let p = r.start_translation_m;
            let _ = writeln!(
                out,
                "{name}: plan {} from [{:.4}, {:.4}, {:.4}] m at {:.2} s emulated, {:.2} s long; \
                 {} cycles, {:.1} s wall",
                r.plan_id, p[0], p[1], p[2], r.plan_start_s, r.plan_duration_s, r.cycles, r.wall_s
            );
            let _ = writeln!(out, "  daemon: {}", r.reply);
            let _ = writeln!(
                out,
                "  tracking |p(x) - p(x_d)|:   max {:.3} mm, RMS {:.3} mm over {} cycles",
                r.tracking.max_mm, r.tracking.rms_mm, r.tracking.cycles
            );
            let _ = writeln!(
                out,
                "  in the x-y plane:           max {:.3} mm, RMS {:.3} mm",
                r.tracking_xy.max_mm, r.tracking_xy.rms_mm
            );
            let _ = writeln!(
                out,
                "  rotation error:             max {:.2e} rad",
                r.tracking.rotation_max_rad
            );
        }
        let _ = writeln!(
            out,
            "\nRun B: {:.2} N along base +z from {PUSH_START_S} s (ramp {PUSH_RAMP_S} s); \
             plan sent after {PUSH_SETTLE_S} s",
            s.force_n
        );
        let _ = writeln!(
            out,
            "  F_z: the conditioned force along base z the controller used (cycle record \
             sensor.wrench, base frame);\n  the config's deadband is {} N ({}): F - deadband \
             would be {:.3} N",
            s.deadband_n,
            s.deadband_mode,
            s.force_n - s.deadband_n
        );
        let v = |a: [f64; 3], digits: usize| {
            format!("[{:.digits$}, {:.digits$}, {:.digits$}]", a[0], a[1], a[2])
        };
        let _ = writeln!(
            out,
            "  but it acts per axis of the tool frame, whose z axis is {:.1} deg from base -z:\n  \
             mean conditioned force {} N (base frame); mean p(x) - p(x_d) {} mm, mean F/K {} mm",
            s.tool_z_from_down_deg,
            v(s.force_mean_n, 4),
            v(s.displacement_mean_mm, 3),
            v(s.predicted_mm, 3)
        );
        let away = format!("without {CORNER_WINDOW_S} s after each corner");
        for (name, k) in [
            ("whole path", &s.whole),
            (away.as_str(), &s.away_from_corners),
        ] {
            let _ = writeln!(
                out,
                "  {name} ({} cycles): F_z mean {:.3} N, d_z mean {:.3} mm",
                k.cycles, k.force_mean_n, k.displacement_mean_mm
            );
            let _ = writeln!(
                out,
                "    apparent stiffness F_z/d_z: mean {:.3}, min {:.3}, max {:.3} N/m; vs K = {} \
                 N/m: {:+.3} %, {:+.3} %, {:+.3} % (worst cycle {:.3} %)",
                k.mean,
                k.min,
                k.max,
                s.k,
                100.0 * k.deviation[0],
                100.0 * k.deviation[1],
                100.0 * k.deviation[2],
                100.0 * k.worst_deviation
            );
        }
        let _ = writeln!(
            out,
            "  every cycle of the whole path within {:.0} % of K: {}",
            100.0 * TOLERANCE,
            if s.within_tolerance { "yes" } else { "NO" }
        );
        if !self.files.is_empty() {
            out.push('\n');
            for f in &self.files {
                let _ = writeln!(out, "wrote {}", f.display());
            }
        }
        out
    }
}
