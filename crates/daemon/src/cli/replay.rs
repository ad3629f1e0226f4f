//! `dq-admittance replay`.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::output;
use dq_admittance::replay::{ReplayOptions, run as run_replay};

/// `replay` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct ReplayArgs {
    /// The session log (its first part; later parts of the session next to it are followed).
    #[arg(value_name = "LOG.mcap")]
    log: PathBuf,
    /// Re-run the RT core on the logged inputs and compare joint command, x_r and zeta bit
    /// for bit; exit 1 naming the first cycle that differs.
    #[arg(long)]
    verify: bool,
    /// What-if: re-simulate the session with the gains of this file and with the logged ones.
    #[arg(long, value_name = "OTHER.toml")]
    config: Option<PathBuf>,
    /// With --config: write both runs as CSV into this folder.
    #[arg(long, value_name = "DIR", requires = "config")]
    write_runs: Option<PathBuf>,
    /// One CSV row per cycle.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// PNG figures (poses, wrench, error norms, energy, latency histogram) into this folder.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// No summary and no progress bar: results and errors only.
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn run(args: &ReplayArgs) -> ExitCode {
    let options = ReplayOptions {
        log: args.log.clone(),
        verify: args.verify,
        config: args.config.clone(),
        write_runs: args.write_runs.clone(),
        csv: args.csv.clone(),
        plot: args.plot.clone(),
        quiet: args.quiet,
    };
    let mut stdout = output::Stdout;
    let outcome = run_replay(&options, &mut stdout);
    let _ = stdout.flush();
    match outcome {
        // The reader has gone (`replay LOG | head`): it has what it wanted.
        _ if output::closed() => ExitCode::SUCCESS,
        Ok(o) if matches!(o.verify, Some(Err(_))) => ExitCode::FAILURE,
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("dq-admittance replay: {e}");
            ExitCode::from(super::EXIT_BAD_INPUT)
        }
    }
}
