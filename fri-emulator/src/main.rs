//! `fri-emulator`: the command line lives in [`fri_emulator::cli`] so that `dq-admittance
//! emulator ...` can run the same emulator in-process.

fn main() -> std::process::ExitCode {
    diag::init("fri-emulator");
    fri_emulator::cli::main_from(std::env::args_os())
}
