//! `dq-lab experiment`: the paper's section IV-A and IV-D reproduced in simulation.
//!
//! Three parts, all with the paper's gains (M_d = 1.5 I, B_d = 300 I, K_p = K_φ = 80 I,
//! K_P = 25 I, K_D = 10 I, k_dis = 1, 5 ms, joint speed saturated at 0.2 rad/s):
//!
//! 1. [`statistical`]: `--samples` desired poses drawn around q0 (see [`sampling`]); free
//!    motion from x_r(0) = x0 = FK(q0) towards each, under ACLog and ACIm on the same poses; the
//!    metrics of Table I / Figs. 5-6, their Wilcoxon rank-sum p-values ([`wilcoxon`]) and
//!    the paired equivalence tests against Table I's minimally interesting effects
//!    ([`equivalence`]).
//! 2. [`special_cases`]: the four displacements of section IV-D.6, both laws (Fig. 7).
//! 3. [`unwinding`]: the two free-flying-body cases of Fig. 2, with and without eq. 17.
//!
//! Parts 1 and 2 run the full closed loop ([`runs::Setup`]: the LWR4+ with an ideal joint
//! position servo, the inner loop, joint speed saturation); part 3 runs the outer loop alone,
//! its reference pose being the body (perfect tracking, as in the paper's Fig. 2).
//!
//! The error is `e = 2 vec6(log x_d^r)` (section IV-D.3), the log taken of the short-way
//! representative of `x_d^r = x_r* x_d` (eq. 17) for both laws, so that `e` measures the pose
//! displacement and not the sign of the dual quaternion (case 3, `x_d^r = −1`, has e = 0 as in
//! Fig. 7c). Its desired behaviour `e_d(t)` solves `M_d ë + B_d ė + K_d e = 0`,
//! `K_d = diag(K_φ, K_p)`, from the same `e(0)` with `ė(0) = 0` ([`desired`]).

pub mod desired;
pub mod equivalence;
pub mod metrics;
pub mod plots;
pub mod report;
pub mod runs;
pub mod sampling;
pub mod special_cases;
pub mod stack;
pub mod statistical;
pub mod stiffness;
pub mod through_stack;
pub mod unwinding;
pub mod wilcoxon;

pub(crate) mod plot_helpers;

use std::path::PathBuf;
use std::time::Instant;

use dq_admittance::progress::{Progress, Unit};

/// Errors of the experiment: bad arguments, failed runs, output problems.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExperimentError {
    /// A parameter is out of range.
    #[error("invalid {name}: {reason}")]
    InvalidParameter {
        /// The parameter (CLI flag or matrix name).
        name: &'static str,
        /// Why it was refused.
        reason: &'static str,
    },
    /// A statistical sample is empty.
    #[error("sample {sample} of the Wilcoxon test is empty")]
    EmptySample {
        /// "a", "b" or "d" (paired differences).
        sample: &'static str,
    },
    /// A statistical sample holds NaN or an infinity.
    #[error("sample {sample} of the Wilcoxon test has a non-finite value at index {index}")]
    NonFiniteSample {
        /// "a", "b" or "d" (paired differences).
        sample: &'static str,
        /// Position of the first bad value.
        index: usize,
    },
    /// The two samples of a paired test have different lengths.
    #[error("paired samples differ in length: {a} and {b}")]
    UnpairedSamples {
        /// Length of the first sample.
        a: usize,
        /// Length of the second sample.
        b: usize,
    },
    /// No configuration inside the joint limits was drawn.
    #[error("could not draw desired configuration {sample} inside the joint limits")]
    SamplingFailed {
        /// Index of the configuration.
        sample: usize,
    },
    /// The controller reported a fault during a run.
    #[error("run '{run}' faulted at t = {time:.3} s: {fault}")]
    ControlFault {
        /// Which run.
        run: String,
        /// Simulated time of the fault (s).
        time: f64,
        /// The controller's fault, formatted.
        fault: String,
    },
    /// Writing the JSON or the plots failed.
    #[error("could not write {path}: {reason}")]
    Output {
        /// The file or folder.
        path: String,
        /// The underlying error, formatted.
        reason: String,
    },
}

/// Which form of the inner loop's dissipative term to use (control crate's `Dissipation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DissipationArg {
    /// Null-space projection of −k_dis q̇ (leaves the task-space error dynamics untouched).
    NullSpace,
    /// The paper's printed k_dis (1 ||ỹ|| − q̇).
    Printed,
}

/// When the command answering a measurement is computed (the daemon's `realtime.answer`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AnswerArg {
    /// From that measurement (the paper's loop).
    #[value(name = "on_arrival")]
    OnArrival,
    /// One cycle earlier, from the measurement before (one sample time more delay).
    #[value(name = "ahead")]
    Ahead,
}

impl AnswerArg {
    /// The simulated loop's timing.
    pub fn timing(self) -> control::simulation::AnswerTiming {
        match self {
            Self::OnArrival => control::simulation::AnswerTiming::OnArrival,
            Self::Ahead => control::simulation::AnswerTiming::Ahead,
        }
    }

    /// The value of `realtime.answer` (and of `--answer`).
    pub fn name(self) -> &'static str {
        match self {
            Self::OnArrival => "on_arrival",
            Self::Ahead => "ahead",
        }
    }
}

/// Arguments of `dq-lab experiment`.
#[derive(Debug, Clone, clap::Args)]
pub struct ExperimentArgs {
    /// Number of random desired poses for the statistical comparison.
    #[arg(long, default_value_t = 30, value_parser = dq_admittance::args::sample_count)]
    pub samples: usize,
    /// Length of every free-motion run (s).
    #[arg(long, default_value_t = 35.0, value_parser = dq_admittance::args::simulated_seconds)]
    pub duration: f64,
    /// Sample time (s).
    #[arg(long, default_value_t = 0.005, value_parser = dq_admittance::args::step_seconds)]
    pub dt: f64,
    /// Spread of each joint of the desired configurations around q0: the paper's 0.5 in
    /// N(q0, 0.5), a standard deviation (rad) or a variance (rad²) as --sampling-spread says.
    #[arg(long, default_value_t = 0.5, value_parser = dq_admittance::args::sigma_rad)]
    pub sigma: f64,
    /// How to read --sigma: `std` (standard deviation) or `variance` (σ = √sigma).
    #[arg(long, value_enum, default_value_t = sampling::SamplingSpread::Std)]
    pub sampling_spread: sampling::SamplingSpread,
    /// Seed of the ChaCha20 stream that draws the desired configurations.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Inner-loop dissipative term.
    #[arg(long, value_enum, default_value_t = DissipationArg::NullSpace)]
    pub dissipation: DissipationArg,
    /// Write the full results as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write PNG figures (like the paper's Figs. 2, 5, 6, 7) into this folder.
    #[arg(long)]
    pub plots: Option<PathBuf>,
    /// Run section IV-D through the daemon and fri-emulator (lockstep, loopback UDP, one
    /// daemon configuration per run) instead of the in-process loop, each result beside its
    /// in-process twin.
    #[arg(long)]
    pub through_stack: bool,
    /// When each command is computed: `on_arrival` (from the measurement it answers) or
    /// `ahead` (from the one before: the daemon's `realtime.answer = "ahead"`, in the
    /// simulated loop and, with --through-stack, in the daemon's configuration).
    #[arg(long, value_enum, default_value_t = AnswerArg::OnArrival)]
    pub answer: AnswerArg,
}

/// One closed-loop run of the comparison or the special cases: (law, x_d, label) to its
/// outcome, in process or through the stack.
pub type Runner<'a> = dyn FnMut(
        control::AdmittanceLaw,
        &dq::DualQuaternion,
        &str,
    ) -> Result<runs::ClosedLoopRun, ExperimentError>
    + 'a;

impl ExperimentArgs {
    /// Checks the numeric arguments.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidParameter`] naming the flag.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.samples == 0 {
            return Err(ExperimentError::InvalidParameter {
                name: "--samples",
                reason: "must be at least 1",
            });
        }
        if !(self.dt.is_finite() && self.dt > 0.0 && self.dt <= 0.1) {
            return Err(ExperimentError::InvalidParameter {
                name: "--dt",
                reason: "must be in (0, 0.1] s",
            });
        }
        if !(self.duration.is_finite() && self.duration >= self.dt && self.duration <= 3600.0) {
            return Err(ExperimentError::InvalidParameter {
                name: "--duration",
                reason: "must be in [dt, 3600] s",
            });
        }
        if !(self.sigma.is_finite() && self.sigma >= 0.0) {
            return Err(ExperimentError::InvalidParameter {
                name: "--sigma",
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

/// Exit status for bad arguments (clap's own status for them).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for a failed run or unwritable output.
pub const EXIT_FAILURE: u8 = 1;

/// The CLI entry point: [`run`], with the error printed on stderr and mapped to the exit
/// status (2 for a bad argument, 1 otherwise).
pub fn run_cli(args: &ExperimentArgs) -> std::process::ExitCode {
    match run(args) {
        Ok(_) => std::process::ExitCode::SUCCESS,
        // Stdout's reader has gone (`experiment | head`): it has what it wanted.
        Err(_) if dq_admittance::output::closed() => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("dq-lab experiment: {error}");
            let status = if matches!(error, ExperimentError::InvalidParameter { .. }) {
                EXIT_BAD_INPUT
            } else {
                EXIT_FAILURE
            };
            std::process::ExitCode::from(status)
        }
    }
}

/// Runs the whole experiment, prints the table, writes the JSON and plots when asked, and
/// returns the report.
///
/// # Errors
/// Any [`ExperimentError`] from validation, a run or the output.
pub fn run(args: &ExperimentArgs) -> Result<report::ExperimentReport, ExperimentError> {
    args.validate()?;
    let started = Instant::now();
    let setup = runs::Setup::paper(args)?;
    // One step per closed-loop run: both laws on every sample and on every special case.
    let runs = 2 * (args.samples + special_cases::cases().len()) as u64;
    let bar = Progress::new("experiment", runs, Unit::Steps("runs"), true);
    let (statistical, special, special_traces, stiffness, stack) = if args.through_stack {
        let (st, special, traces, stiffness, stack) = through_stack::run(&setup, args, &bar)?;
        (st, special, traces, stiffness, Some(stack))
    } else {
        let statistical = statistical::run(&setup, args, &bar)?;
        let (special, traces) = special_cases::run(&setup, &bar)?;
        bar.set_message("push-release");
        let stiffness = stiffness::in_process(&setup, 0.0)?;
        (statistical, special, traces, stiffness, None)
    };
    bar.set_message("unwinding cases");
    let (unwinding, unwinding_paths) = unwinding::run(&setup)?;
    bar.clear();
    let mut report = report::ExperimentReport::new(&setup, args, statistical, special, unwinding);
    if stack.is_some() {
        report.settings.plant = report::STACK_PLANT;
    }
    report.stiffness = Some(stiffness);
    report.through_stack = stack.is_some();
    report.comparison = stack;
    let stdout = |e: std::io::Error| ExperimentError::Output {
        path: "stdout".into(),
        reason: e.to_string(),
    };
    dq_admittance::out!("{}", report::render_table(&report)).map_err(stdout)?;
    if let Some(stiffness) = &report.stiffness {
        dq_admittance::out!("\n{}", stiffness::render(stiffness)).map_err(stdout)?;
    }
    if let Some(stack) = &report.comparison {
        let text = through_stack::render(stack, &report.statistical, &report.special_cases);
        dq_admittance::out!("\n{text}").map_err(stdout)?;
    }
    if let Some(path) = &args.json {
        report::write_json(&report, path)?;
        dq_admittance::outln!("JSON written to {}", path.display()).map_err(stdout)?;
    }
    if let Some(dir) = &args.plots {
        let files = plots::write_all(dir, &report, &special_traces, &unwinding_paths)?;
        dq_admittance::outln!("Plots written to {}: {}", dir.display(), files.join(", "))
            .map_err(stdout)?;
    }
    dq_admittance::outln!("Experiment took {:.1} s", started.elapsed().as_secs_f64())
        .map_err(stdout)?;
    Ok(report)
}
