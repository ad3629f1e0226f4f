//! `dq-lab demo`.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::output;
use dq_lab::demo::{DemoOptions, run as run_demo};

/// `demo` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct DemoArgs {
    /// Emulator scenario: a shipped name (config/scenarios/NAME.toml) or a scenario file's path.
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
    /// Address of the live view (Foxglove WebSocket; port 0: the OS picks, the line
    /// `live view: ws://...` says which).
    #[arg(
        long,
        value_name = "IP:PORT",
        default_value = "127.0.0.1:8765",
        conflicts_with = "no_live"
    )]
    live: SocketAddr,
    /// No live view.
    #[arg(long)]
    no_live: bool,
    /// Where the daemon listens for a streamed reference (UDP; port 0: the OS picks, and
    /// `dq-admittance status` says which).
    #[arg(
        long,
        value_name = "IP:PORT",
        default_value = "127.0.0.1:30300",
        conflicts_with = "no_stream"
    )]
    stream: SocketAddr,
    /// No streamed reference.
    #[arg(long)]
    no_stream: bool,
    /// Move the desired pose by DX,DY,DZ (m, base frame) during the run, as
    /// `dq-admittance move --by` does (e.g. with `--scenario move-and-push`).
    #[arg(long, value_name = "DX,DY,DZ", allow_hyphen_values = true, value_parser = parse_xyz)]
    move_by: Option<[f64; 3]>,
    /// When to send the move, s of emulated time.
    #[arg(long, value_name = "S", default_value = "2", requires = "move_by")]
    move_at: f64,
    /// The move's duration, s (default: as short as the motion limits allow).
    #[arg(long, value_name = "S", requires = "move_by")]
    move_duration: Option<f64>,
}

fn parse_xyz(text: &str) -> Result<[f64; 3], String> {
    let v: Result<Vec<f64>, _> = text.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v.as_deref() {
        Ok([x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(format!(
            "expected three numbers DX,DY,DZ in m, found `{text}`"
        )),
    }
}

pub(crate) fn run(args: &DemoArgs) -> ExitCode {
    match run_demo(&DemoOptions {
        scenario: args.scenario.clone(),
        seconds: args.seconds,
        lockstep: args.lockstep,
        log_dir: args.log_dir.clone(),
        live: (!args.no_live).then_some(args.live),
        stream: (!args.no_stream).then_some(args.stream),
        move_by: args.move_by.map(|by_m| dq_lab::demo::DemoMove {
            by_m,
            at_s: args.move_at,
            duration_s: args.move_duration,
        }),
        progress: true,
    }) {
        Ok(summary) => match dq_admittance::out!("{}", summary.render()) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => output::exit_after(&e, "dq-lab demo"),
        },
        Err(e) => {
            tracing::error!("demo: {e:#}");
            ExitCode::FAILURE
        }
    }
}
