//! `dq-lab`: the lab bench around the dq-admittance service (demo, experiment, replay with
//! exports, kinematics, latency tools).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    diag::init("dq-lab");
    cli::run(cli::Cli::parse())
}
