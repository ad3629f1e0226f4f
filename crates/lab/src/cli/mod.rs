//! Command-line interface of `dq-lab`: one variant of [`Command`] per subcommand, each in its
//! own module.

mod demo;
mod kinematics;
mod latency_bench;
mod margin;
mod path;
mod replay;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status for bad input (the same status clap uses for bad arguments).
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for I/O failures (e.g. stdout closed).
pub(crate) const EXIT_IO: u8 = 1;

/// The lab bench around dq-admittance: the daemon on the emulator, the paper's experiment,
/// session logs as CSV and figures, kinematics and latency tools.
#[derive(Debug, Parser)]
#[command(name = "dq-lab", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the daemon against the emulator on loopback and print a summary.
    Demo(demo::DemoArgs),
    /// Reproduce the paper's section IV-A and IV-D in simulation: ACLog against ACIm on random
    /// desired poses (Wilcoxon rank-sum and equivalence tests), the special and unwinding cases.
    Experiment(dq_lab::experiment::ExperimentArgs),
    /// The stability margin answering one cycle ahead (`realtime.answer = "ahead"`) costs the
    /// shipped gains: the stiffest stable contact and the delay margin, linearised per axis.
    Margin(margin::MarginArgs),
    /// A square path through the stack (emulator and daemon in lockstep), in free motion and
    /// under a push perpendicular to it: tracking error, apparent stiffness, figures.
    Path(path::PathArgs),
    /// `dq-admittance replay` (summary, --verify, --config what-if) plus --csv and --plot
    /// exports of every cycle.
    Replay(replay::LabReplayArgs),
    /// Read joint vectors from stdin and print the LWR4+ pose, pose Jacobian (and its
    /// derivative) as one JSON object per line.
    Kinematics(kinematics::KinematicsArgs),
    /// Bare UDP echo with the shape of FRI: the floor of the end-to-end latency benchmark.
    #[command(hide = true)]
    LatencyFloor(latency_bench::FloorArgs),
    /// The daemon's response time of every cycle in an MCAP session log, as JSON.
    #[command(hide = true)]
    LogTiming(latency_bench::LogTimingArgs),
}

/// Runs the chosen subcommand and maps its outcome to the process exit status.
pub(crate) fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Experiment(args) => dq_lab::experiment::run_cli(&args),
        Command::Margin(args) => margin::run(&args),
        Command::Path(args) => path::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Kinematics(args) => kinematics::run(&args),
        Command::LatencyFloor(args) => latency_bench::run_floor(&args),
        Command::LogTiming(args) => latency_bench::run_log_timing(&args),
    }
}
