//! `dq-admittance demo`.

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::demo::{DemoOptions, run as run_demo};

/// `demo` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct DemoArgs {
    /// Emulator scenario (config/scenarios/NAME.toml).
    #[arg(long, default_value = "push-release")]
    scenario: String,
    /// Emulated time, s (default: the scenario's; at most a day).
    #[arg(long, value_name = "N", value_parser = dq_admittance::args::run_seconds)]
    seconds: Option<f64>,
    /// Lockstep: simulated time, as fast as the daemon answers.
    #[arg(long)]
    lockstep: bool,
    /// Where the MCAP log goes.
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
}

pub(crate) fn run(args: &DemoArgs) -> ExitCode {
    match run_demo(&DemoOptions {
        scenario: args.scenario.clone(),
        seconds: args.seconds,
        lockstep: args.lockstep,
        log_dir: args.log_dir.clone(),
        progress: true,
    }) {
        Ok(summary) => {
            print!("{}", summary.render());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("dq-admittance demo: {e:#}");
            ExitCode::FAILURE
        }
    }
}
