//! The experiment's report: JSON layout and the printed table.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::runs::Setup;
use super::sampling::SamplingSpread;
use super::special_cases::SpecialCase;
use super::statistical::StatisticalReport;
use super::stiffness::StiffnessReport;
use super::through_stack::ThroughStackReport;
use super::unwinding::UnwindingCase;
use super::{DissipationArg, ExperimentArgs, ExperimentError};

/// Significance level of the rank-sum and equivalence tests (the paper's α).
pub const ALPHA: f64 = 0.05;

/// `settings.plant` with `--through-stack`.
pub const STACK_PLANT: &str = "fri-emulator in lockstep (delay servo: msrJntPos(t + dt) = cmdJntPos(t) as f32, encoder noise \
     1e-6 rad; Net F/T Mini45 SI-145-5 with its noise and quantisation, RDT at 200 Hz) and the daemon (RT cycle, FRI and RDT \
     over loopback UDP, sensor filter 30 Hz and zero-mode deadband, supervisor, session log); no wrench but the push-release's";

/// The settings a run used (everything needed to repeat it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Settings {
    /// Seed of the configuration draws.
    pub seed: u64,
    /// Sample time (s).
    pub dt_s: f64,
    /// Length of each run (s).
    pub duration_s: f64,
    /// Initial configuration (rad).
    pub q0: [f64; 7],
    /// vec8 of x0 = FK(q0).
    pub x0: [f64; 8],
    /// The robot model.
    pub robot: &'static str,
    /// Plant model.
    pub plant: &'static str,
    /// Gains, as the paper states them.
    pub gains: &'static str,
    /// Joint speed saturation (rad/s).
    pub joint_velocity_limit: f64,
    /// Joint acceleration limit of the integrator (rad/s², not in the paper).
    pub joint_acceleration_limit: f64,
    /// Inner-loop dissipative term.
    pub dissipation: &'static str,
    /// When each command is computed (`--answer`: `on_arrival` or `ahead`).
    pub answer: &'static str,
    /// How e and e_d are defined.
    pub error_definition: &'static str,
}

/// Everything the experiment found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExperimentReport {
    /// How it was run.
    pub settings: Settings,
    /// Section IV-D.1-5.
    pub statistical: StatisticalReport,
    /// Section IV-D.6.
    pub special_cases: Vec<SpecialCase>,
    /// Section IV-A (Fig. 2).
    pub unwinding: Vec<UnwindingCase>,
    /// Push-release: the apparent stiffness.
    pub stiffness: Option<StiffnessReport>,
    /// Whether section IV-D ran through the daemon and fri-emulator (`--through-stack`).
    pub through_stack: bool,
    /// With `--through-stack`: the in-process twins, the differences, the conclusions and
    /// the throughput.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub comparison: Option<ThroughStackReport>,
}

impl ExperimentReport {
    /// Assembles the report.
    pub fn new(
        setup: &Setup,
        args: &ExperimentArgs,
        statistical: StatisticalReport,
        special_cases: Vec<SpecialCase>,
        unwinding: Vec<UnwindingCase>,
    ) -> Self {
        let x0 = setup.x0.vec8();
        let spec = setup.gains.spec();
        let settings = Settings {
            seed: args.seed,
            dt_s: setup.dt,
            duration_s: setup.duration,
            q0: setup.q0,
            x0: std::array::from_fn(|i| x0[i]),
            robot: "DQ Robotics KukaLw4Robot (standard DH) with the 0.078 m flange as effector",
            plant: "ideal joint position servo: q_measured(t + dt) = q_cmd(t); no wrench (free motion)",
            gains: "M_d = 1.5 I, B_d = 300 I, K_p = K_phi = 80 I, K_P = 25 I, K_D = 10 I, k_dis = 1",
            joint_velocity_limit: spec.limits.joint_velocity.max(),
            joint_acceleration_limit: spec.limits.joint_acceleration.max(),
            dissipation: match args.dissipation {
                DissipationArg::NullSpace => "null-space: (I - N6# N6)(-k_dis q_dot)",
                DissipationArg::Printed => "printed: k_dis (1 ||y_tilde|| - q_dot)",
            },
            answer: args.answer.name(),
            error_definition: "e = 2 vec6(log x_d^r), x_d^r = x_r* x_d taken the short way (eq. 17); e_d solves \
                               M_d e'' + B_d e' + diag(K_phi, K_p) e = 0 exactly from e(0), e'(0) = 0",
        };
        Self {
            settings,
            statistical,
            special_cases,
            unwinding,
            stiffness: None,
            through_stack: false,
            comparison: None,
        }
    }
}

/// Writes the report as pretty JSON.
///
/// # Errors
/// [`ExperimentError::Output`] if the file cannot be written.
pub fn write_json(report: &ExperimentReport, path: &Path) -> Result<(), ExperimentError> {
    let output = |reason: String| ExperimentError::Output {
        path: path.display().to_string(),
        reason,
    };
    let text = serde_json::to_string_pretty(report).map_err(|e| output(e.to_string()))?;
    std::fs::write(path, text + "\n").map_err(|e| output(e.to_string()))
}

fn label(key: &str) -> &'static str {
    match key {
        "discrepancy_integral" => "discrepancy sqrt(int e~^2 dt)",
        "discrepancy_max" => "discrepancy max e~",
        "discrepancy_mean" => "discrepancy mean e~",
        "outer_effort_integral" => "outer sqrt(int |x_r''|^2 dt)",
        "outer_effort_max" => "outer max |x_r''|",
        "outer_effort_mean" => "outer mean |x_r''|",
        "inner_effort_integral" => "inner sqrt(int |u|^2 dt)",
        "inner_effort_max" => "inner max |u|",
        "inner_effort_mean" => "inner mean |u|",
        _ => "?",
    }
}

/// The human-readable summary printed by the command.
pub fn render_table(report: &ExperimentReport) -> String {
    let mut s = String::new();
    let st = &report.statistical;
    let set = &report.settings;
    // Writing into a String cannot fail.
    let reading = match st.spread {
        SamplingSpread::Std => "standard deviation",
        SamplingSpread::Variance => "variance",
    };
    let _ = writeln!(
        s,
        "Statistical comparison (section IV-D): {} desired poses, q ~ N(q0, {}) per joint with {} read as the {} (sd {:.4} rad), seed {}, {} s at {} ms, answer {} ({} draws rejected at the joint limits)",
        st.samples,
        st.spread_parameter,
        st.spread_parameter,
        reading,
        st.sigma_rad,
        set.seed,
        set.duration_s,
        set.dt_s * 1e3,
        set.answer,
        st.rejected_draws
    );
    let _ = writeln!(
        s,
        "{:<32} {:>12} {:>12} {:>12} {:>20}  {:<6} {:<6}",
        "metric (median)", "ACLog", "ACIm", "p-value", "equiv. p (delta)", "differ", "equiv."
    );
    let yes = |p: f64| if p < ALPHA { "yes" } else { "no" };
    for (key, m) in st.metrics.named() {
        let (equivalence, equivalent) = match (m.equivalence_p, m.delta) {
            (Some(p), Some(delta)) => (format!("{p:.4e} ({delta})"), yes(p)),
            _ => ("- (none)".to_string(), "-"),
        };
        let _ = writeln!(
            s,
            "{:<32} {:>12.5e} {:>12.5e} {:>12.4e} {:>20}  {:<6} {:<6}",
            label(key),
            m.aclog_median,
            m.acim_median,
            m.p_value,
            equivalence,
            yes(m.p_value),
            equivalent
        );
    }
    let _ = writeln!(
        s,
        "  (p-value: two-sided Wilcoxon rank-sum, differ: p < {ALPHA}; equiv. p: paired equivalence test, two one-sided signed-rank tests of ACLog - ACIm against +-delta, the paper's minimally interesting effect, equiv.: equiv. p < {ALPHA})"
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Special cases (section IV-D.6, closed loop, x_d = x0 x_d^r)"
    );
    let _ = writeln!(
        s,
        "{:<5} {:<6} {:>10} {:>12} {:>12} {:>12} {:>10}",
        "case", "law", "|e(0)|", "|e(T)|", "|e_x(T)|", "turned rad", "settle s"
    );
    for case in &report.special_cases {
        for (law, o) in [("ACLog", &case.aclog), ("ACIm", &case.acim)] {
            let settle = o
                .settling_time_s
                .map_or_else(|| "-".to_string(), |t| format!("{t:.2}"));
            let _ = writeln!(
                s,
                "{:<5} {:<6} {:>10.4} {:>12.4e} {:>12.4e} {:>12.4} {:>10}",
                case.case,
                law,
                o.initial_error_norm,
                o.final_error_norm,
                o.final_tracking_error_norm,
                o.rotation_travel_rad,
                settle
            );
        }
    }
    let _ = writeln!(
        s,
        "  (|e_x(T)|: the measured end-effector's final error; settle: |e| <= 2% of |e(0)| for good)"
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Unwinding (section IV-A, Fig. 2, free-flying body under ACLog)"
    );
    let _ = writeln!(
        s,
        "{:<12} {:<18} {:>12} {:>12} {:>12}",
        "case", "eq. 17", "turned rad", "path m", "|e(T)|"
    );
    for case in &report.unwinding {
        for (mode, o) in [
            ("with switching", &case.with_switching),
            ("without switching", &case.without_switching),
        ] {
            let _ = writeln!(
                s,
                "{:<12} {:<18} {:>12.4} {:>12.4} {:>12.4e}",
                case.case, mode, o.rotation_travel_rad, o.translation_travel_m, o.final_error_norm
            );
        }
    }
    s
}
