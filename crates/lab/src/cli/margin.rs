//! `dq-lab margin`: the stability margin answering ahead costs, for the shipped gains
//! ([`dq_lab::margin`]).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::EXIT_IO;

/// Options of the `margin` subcommand.
#[derive(Debug, Args)]
pub(crate) struct MarginArgs {
    /// Sample times (s), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [0.005, 0.001], value_parser = dq_admittance::args::step_seconds)]
    dt: Vec<f64>,
    /// Also write the table as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
}

pub(crate) fn run(args: &MarginArgs) -> ExitCode {
    let rows = dq_lab::margin::shipped_table(&args.dt);
    if dq_admittance::out!("{}", dq_lab::margin::render(&rows)).is_err() {
        return ExitCode::from(EXIT_IO);
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows).unwrap_or_default();
        if let Err(e) = std::fs::write(path, text) {
            eprintln!("dq-lab margin: cannot write {}: {e}", path.display());
            return ExitCode::from(EXIT_IO);
        }
    }
    ExitCode::SUCCESS
}
