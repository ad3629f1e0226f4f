//! Hidden `dq-lab emulator ...`: the fri-emulator in this process (so `demo` works
//! from `cargo run -p dq-lab` without a separately built emulator).

use std::ffi::OsString;
use std::process::ExitCode;

/// Everything after `emulator` goes to the emulator's own command line.
#[derive(Debug, clap::Args)]
pub(crate) struct EmulatorArgs {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<OsString>,
}

pub(crate) fn run(args: &EmulatorArgs) -> ExitCode {
    let argv = std::iter::once(OsString::from("fri-emulator")).chain(args.args.iter().cloned());
    fri_emulator::cli::main_from(argv)
}
