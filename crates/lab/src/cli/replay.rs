//! `dq-lab replay`: the service's `replay` plus the per-cycle CSV and the figures.

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::replay::command::{self, ReplayArgs as ServiceArgs};

/// `replay` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct LabReplayArgs {
    #[command(flatten)]
    replay: ServiceArgs,
    /// One CSV row per cycle.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// PNG figures (poses, wrench, error norms, energy, latency histogram) into this folder.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

pub(crate) fn run(args: &LabReplayArgs) -> ExitCode {
    let exports = dq_lab::export::exports(args.csv.clone(), args.plot.clone());
    command::run(&args.replay, exports, "dq-lab replay")
}
