//! `dq-lab path`: a square through the stack, in free motion and under a push
//! ([`dq_lab::path`]).

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::output;
use dq_lab::path::{DEFAULT_FORCE_N, PathOptions};

/// `path` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct PathArgs {
    /// Folder for the figures and path_report.txt (created if missing).
    #[arg(long, value_name = "DIR", default_value = "dq-lab-path")]
    out: PathBuf,
    /// Run B's push along base +z, N.
    #[arg(long, value_name = "F", default_value_t = DEFAULT_FORCE_N, value_parser = force)]
    force_n: f64,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
}

/// A push in (0, 20] N: at K = 80 N/m, 20 N moves the reference 0.24 m, within the shipped
/// bound on its displacement (`limits.max_translation_m = 0.3`).
fn force(text: &str) -> Result<f64, String> {
    let f: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if f.is_finite() && f > 0.0 && f <= 20.0 {
        Ok(f)
    } else {
        Err(format!("{f} N: give a push in (0, 20] N"))
    }
}

pub(crate) fn run(args: &PathArgs) -> ExitCode {
    let options = PathOptions {
        out: args.out.clone(),
        force_n: args.force_n,
        progress: !args.quiet,
        ..PathOptions::default()
    };
    match dq_lab::path::run(&options) {
        Ok(outcome) => match dq_admittance::out!("{}", outcome.report.render()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => output::exit_after(&e, "dq-lab path"),
        },
        Err(e) => {
            tracing::error!("path: {e:#}");
            ExitCode::FAILURE
        }
    }
}
