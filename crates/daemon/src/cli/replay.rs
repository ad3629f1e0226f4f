//! `dq-admittance replay`: summary, `--verify` and the `--config` what-if. The CSV and figure
//! exports are `dq-lab replay`'s (plotting stays out of the service binary).

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::replay::command::{self, ReplayArgs};

/// `replay` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct Args {
    #[command(flatten)]
    replay: ReplayArgs,
    /// Moved to `dq-lab replay` (kept to say so).
    #[arg(long, value_name = "FILE", hide = true)]
    csv: Option<PathBuf>,
    /// Moved to `dq-lab replay` (kept to say so).
    #[arg(long, value_name = "DIR", hide = true)]
    plot: Option<PathBuf>,
}

pub(crate) fn run(args: &Args) -> ExitCode {
    if args.csv.is_some() || args.plot.is_some() {
        eprintln!(
            "dq-admittance replay: --csv and --plot are exports of the lab tools: run `dq-lab replay {} --csv FILE --plot DIR`",
            args.replay.log.display()
        );
        return ExitCode::from(super::EXIT_BAD_INPUT);
    }
    command::run(&args.replay, None, "dq-admittance replay")
}
