//! Command-line interface: one variant of [`Command`] per subcommand, each in its own module.

mod check_config;
mod motion;
mod replay;
mod run;
mod status;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status for bad input (the same status clap uses for bad arguments).
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status for I/O failures (e.g. stdout closed).
pub(crate) const EXIT_IO: u8 = 1;

/// Dual-quaternion admittance control (ACLog) for the KUKA LWR4+: the service and the
/// operator's commands next to it. The demo, the paper's experiment, log exports and the
/// kinematics and latency tools are `dq-lab`'s.
#[derive(Debug, Parser)]
#[command(name = "dq-admittance", version, about)]
pub(crate) struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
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
    /// Move the desired pose to a pose (--to) or by a displacement (--by), compliant all the
    /// way; exit 0 when accepted (after the dry run), 1 naming why it was refused.
    Move(motion::MoveArgs),
    /// Follow the waypoints of a CSV or TOML file (validated whole, and dry-run, first).
    Trajectory(motion::TrajectoryArgs),
    /// Bring the desired pose to rest within the acceleration limits and hold there.
    Stop(status::SocketArgs),
    /// Summarise a session log; --verify re-runs the RT core on it bit for bit, --config
    /// re-simulates it with other gains (CSV and figures: `dq-lab replay`).
    Replay(replay::Args),
}

/// Runs the chosen subcommand and maps its outcome to the process exit status.
pub(crate) fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::CheckConfig(args) => check_config::run(&args),
        Command::Status(args) => status::run(&args, "status"),
        Command::Tare(args) => status::run(&args, "tare"),
        Command::ClearFault(args) => status::run(&args, "clear-fault"),
        Command::Move(args) => motion::run_move(&args),
        Command::Trajectory(args) => motion::run_trajectory(&args),
        Command::Stop(args) => motion::run_stop(&args),
        Command::Replay(args) => replay::run(&args),
    }
}
