//! `fri-emulator`: the command line lives in [`fri_emulator::cli`], whose settings an
//! in-process emulator (`fri_emulator::io::InProcess`, used by the test rig and `dq-lab demo`)
//! parses the same way.

fn main() -> std::process::ExitCode {
    diag::init("fri-emulator");
    fri_emulator::cli::main_from(std::env::args_os())
}
