//! The `replay` command line shared by `dq-admittance replay` and `dq-lab replay` (which adds
//! the exports): its arguments and its exit statuses.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use super::{ExportFactory, ReplayOptions, run_with_exports};
use crate::output;

/// Exit status when the log or an option is unusable (the status clap uses for bad arguments).
const EXIT_BAD_INPUT: u8 = 2;

/// The arguments of `replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The session log (its first part; later parts of the session next to it are followed).
    #[arg(value_name = "LOG.mcap")]
    pub log: PathBuf,
    /// Re-run the RT core on the logged inputs and compare joint command, x_r and zeta bit
    /// for bit; exit 1 naming the first cycle that differs.
    #[arg(long)]
    pub verify: bool,
    /// What-if: re-simulate the session with the gains of this file and with the logged ones.
    #[arg(long, value_name = "OTHER.toml")]
    pub config: Option<PathBuf>,
    /// With --config: write both runs as CSV into this folder.
    #[arg(long, value_name = "DIR", requires = "config")]
    pub write_runs: Option<PathBuf>,
    /// No summary and no progress bar: results and errors only.
    #[arg(long)]
    pub quiet: bool,
}

impl ReplayArgs {
    /// The options these arguments ask for.
    #[must_use]
    pub fn options(&self) -> ReplayOptions {
        ReplayOptions {
            log: self.log.clone(),
            verify: self.verify,
            config: self.config.clone(),
            write_runs: self.write_runs.clone(),
            quiet: self.quiet,
        }
    }
}

/// Runs `replay` with `exports` and maps the outcome to the exit status: 0 done (also when
/// the reader of stdout has gone), 1 a `--verify` mismatch, 2 an unusable log or option
/// (named on stderr after `who`).
pub fn run(args: &ReplayArgs, exports: Option<Box<ExportFactory<'_>>>, who: &str) -> ExitCode {
    let mut stdout = output::Stdout;
    let outcome = run_with_exports(&args.options(), exports, &mut stdout);
    let _ = stdout.flush();
    match outcome {
        // The reader has gone (`replay LOG | head`): it has what it wanted.
        _ if output::closed() => ExitCode::SUCCESS,
        Ok(o) if matches!(o.verify, Some(Err(_))) => ExitCode::FAILURE,
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{who}: {e}");
            ExitCode::from(EXIT_BAD_INPUT)
        }
    }
}
