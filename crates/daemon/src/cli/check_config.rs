//! `dq-admittance check-config PATH [--json]`: validate a configuration file and print the
//! behaviour it implies (per-axis natural frequency and damping ratio of the admittance, the
//! inner-loop bandwidth, the effector and the limits), with warnings for doubtful tuning.
//!
//! Exit status: 0 when the file is valid (warnings included), 1 when it is not (every
//! problem on stderr, one `path:line: key: message` per line; with `--json` also a JSON
//! object on stdout), 2 for bad arguments (clap).

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use dq_admittance::config::{Config, derived};

use dq_admittance::output;

/// Exit status for an invalid configuration.
const EXIT_INVALID: u8 = 1;

/// Options of the `check-config` subcommand.
#[derive(Debug, Args)]
pub(crate) struct CheckConfigArgs {
    /// The TOML file (e.g. /etc/dq-admittance/dq-admittance.toml).
    path: PathBuf,
    /// Print the report (or the errors) as one JSON object on stdout.
    #[arg(long)]
    json: bool,
}

/// Runs the subcommand.
pub(crate) fn run(args: &CheckConfigArgs) -> ExitCode {
    let mut out = output::Stdout;
    match Config::load(&args.path) {
        Ok(config) => {
            let report = derived::behaviour(&config);
            let written = if args.json {
                serde_json::to_writer_pretty(
                    &mut out,
                    &serde_json::json!({
                        "valid": true,
                        "behaviour": report,
                    }),
                )
                .map_err(io::Error::other)
                .and_then(|()| writeln!(out))
            } else {
                write!(out, "{report}")
            };
            match written.and_then(|()| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => output::exit_after(&e, "dq-admittance check-config"),
            }
        }
        Err(errors) => {
            eprintln!("{errors}");
            if args.json {
                let json = serde_json::json!({ "valid": false, "errors": errors });
                // The errors are on stderr already; a closed stdout changes nothing.
                let _ = serde_json::to_writer_pretty(&mut out, &json)
                    .map_err(io::Error::other)
                    .and_then(|()| writeln!(out));
            }
            ExitCode::from(EXIT_INVALID)
        }
    }
}
