//! Command-line interface: one variant of [`Command`] per subcommand, each in its own module.

mod kinematics;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status for bad input (the same status clap uses for bad arguments).
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for I/O failures (e.g. stdout closed).
pub(crate) const EXIT_IO: u8 = 1;

/// Dual-quaternion admittance control (ACLog) for the KUKA LWR4+.
#[derive(Debug, Parser)]
#[command(name = "dq-admittance", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Read joint vectors from stdin and print the LWR4+ pose, pose Jacobian (and its
    /// derivative) as one JSON object per line.
    Kinematics(kinematics::KinematicsArgs),
    /// Reproduce the paper's section IV-A and IV-D in simulation: ACLog against ACIm on random
    /// desired poses (Wilcoxon rank-sum tests), the four special cases and the unwinding cases.
    Experiment(dq_admittance::experiment::ExperimentArgs),
}

/// Runs the chosen subcommand and maps its outcome to the process exit status.
pub(crate) fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Kinematics(args) => kinematics::run(&args),
        Command::Experiment(args) => dq_admittance::experiment::run_cli(&args),
    }
}
