//! Command-line interface: one variant of [`Command`] per subcommand, each in its own module.

mod check_config;
mod demo;
mod emulator;
mod kinematics;
mod latency_bench;
mod replay;
mod run;
mod status;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status for bad input (the same status clap uses for bad arguments).
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for I/O failures (e.g. stdout closed).
pub(crate) const EXIT_IO: u8 = 1;

/// Dual-quaternion admittance control (ACLog) for the KUKA LWR4+.
#[derive(Debug, Parser)]
#[command(name = "dq-admittance", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Read joint vectors from stdin and print the LWR4+ pose, pose Jacobian (and its
    /// derivative) as one JSON object per line.
    Kinematics(kinematics::KinematicsArgs),
    /// Reproduce the paper's section IV-A and IV-D in simulation: ACLog against ACIm on random
    /// desired poses (Wilcoxon rank-sum tests), the four special cases and the unwinding cases.
    Experiment(dq_admittance::experiment::ExperimentArgs),
    /// Run the daemon: FRI + Net F/T real-time loop, control socket, MCAP log.
    Run(run::RunArgs),
    /// Validate a configuration file and print the behaviour it implies (per-axis natural
    /// frequency and damping ratio, inner-loop bandwidth); exit 1 naming every bad key.
    CheckConfig(check_config::CheckConfigArgs),
    /// Print the running daemon's status (control socket).
    Status(status::SocketArgs),
    /// Tare the force/torque sensor (arm still, tool attached, no contact).
    Tare(status::SocketArgs),
    /// Clear a latched fault (the controller restarts bumplessly from the measured pose).
    ClearFault(status::SocketArgs),
    /// Run the daemon against the emulator on loopback and print a summary.
    Demo(demo::DemoArgs),
    /// Summarise a session log; --verify re-runs the RT core on it bit for bit, --config
    /// re-simulates it with other gains, --csv/--plot export it.
    Replay(replay::ReplayArgs),
    /// The fri-emulator, in this process (used by `demo`).
    #[command(hide = true)]
    Emulator(emulator::EmulatorArgs),
    /// Bare UDP echo with the shape of FRI: the floor of the end-to-end latency benchmark.
    #[command(hide = true)]
    LatencyFloor(latency_bench::FloorArgs),
    /// The daemon's response time of every cycle in an MCAP session log, as JSON.
    #[command(hide = true)]
    LogTiming(latency_bench::LogTimingArgs),
}

/// Runs the chosen subcommand and maps its outcome to the process exit status.
pub(crate) fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Kinematics(args) => kinematics::run(&args),
        Command::Experiment(args) => dq_admittance::experiment::run_cli(&args),
        Command::Run(args) => run::run(&args),
        Command::CheckConfig(args) => check_config::run(&args),
        Command::Status(args) => status::run(&args, "status"),
        Command::Tare(args) => status::run(&args, "tare"),
        Command::ClearFault(args) => status::run(&args, "clear-fault"),
        Command::Demo(args) => demo::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Emulator(args) => emulator::run(&args),
        Command::LatencyFloor(args) => latency_bench::run_floor(&args),
        Command::LogTiming(args) => latency_bench::run_log_timing(&args),
    }
}
