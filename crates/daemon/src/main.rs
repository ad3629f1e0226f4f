//! `dq-admittance`: the ACLog admittance-control daemon's command line.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    diag::init("dq-admittance");
    cli::run(cli::Cli::parse())
}
