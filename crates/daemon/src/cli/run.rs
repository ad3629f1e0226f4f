//! `dq-admittance run`: the daemon.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::config::Config;
use dq_admittance::rt::KrlChoice;
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};

/// Default configuration path.
pub(crate) const DEFAULT_CONFIG: &str = "/etc/dq-admittance/dq-admittance.toml";

/// `run` arguments.
#[derive(Debug, clap::Args)]
pub(crate) struct RunArgs {
    /// Configuration file.
    #[arg(long, value_name = "PATH", default_value = DEFAULT_CONFIG)]
    config: PathBuf,
    /// Overrides `network.fri_bind`.
    #[arg(long, value_name = "ADDR")]
    fri_bind: Option<SocketAddr>,
    /// Overrides `network.sensor_address` (the Net F/T RDT endpoint).
    #[arg(long, value_name = "ADDR")]
    netft: Option<SocketAddr>,
    /// Overrides `network.sensor_http` (the Net F/T web server).
    #[arg(long, value_name = "ADDR")]
    netft_http: Option<SocketAddr>,
    /// Overrides `network.robot_address`; `IP:PORT` also pins the KRC's source port (needed
    /// on loopback, where every sender has the same address).
    #[arg(long, value_name = "IP[:PORT]")]
    robot_address: Option<String>,
    /// Overrides `logging.dir`.
    #[arg(long, value_name = "DIR")]
    log_dir: Option<PathBuf>,
    /// Overrides `control_socket.path`.
    #[arg(long, value_name = "PATH")]
    control_socket: Option<PathBuf>,
    /// The KRL program on the KRC: `auto` (it enters command mode itself) or `stanford`
    /// (request/acknowledge; lets the daemon leave command mode on SIGTERM).
    /// Overrides `robot.krl` (`auto` when neither sets it).
    #[arg(long, value_enum)]
    krl: Option<KrlChoice>,
}

/// Parses `IP` or `IP:PORT`.
pub(crate) fn parse_robot(text: &str) -> Result<(std::net::IpAddr, Option<u16>), String> {
    if let Ok(a) = text.parse::<SocketAddr>() {
        return Ok((a.ip(), Some(a.port())));
    }
    text.parse::<std::net::IpAddr>()
        .map(|ip| (ip, None))
        .map_err(|_| format!("--robot-address {text:?} is neither IP nor IP:PORT"))
}

pub(crate) fn run(args: &RunArgs) -> ExitCode {
    // The session clock's anchor: every time the daemon measures and every log stamp counts
    // from here on the monotonic clock (`rt_sys::clock`).
    let _ = rt_sys::session_ns();
    // Before any other thread exists: one allocator arena, so locked memory is memory used.
    if let Err(e) = rt_sys::single_allocator_arena() {
        tracing::warn!("{e}; each thread keeps its own allocator arena");
    }
    let text = match Config::read_text(&args.config) {
        Ok(t) => t,
        Err(e) => {
            tracing::error!("{e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let config = match Config::from_toml_str(&text, &args.config.display().to_string()) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("{e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let robot = match args.robot_address.as_deref().map(parse_robot).transpose() {
        Ok(r) => r,
        Err(e) => {
            tracing::error!("{e}");
            return ExitCode::from(super::EXIT_BAD_INPUT);
        }
    };
    let overrides = Overrides {
        fri_bind: args.fri_bind,
        robot,
        krl: args.krl,
        netft: args.netft,
        netft_http: args.netft_http,
        log_dir: args.log_dir.clone(),
        control_socket: args.control_socket.clone(),
    };
    let config = overrides.apply(config);
    let daemon = match launch(LaunchOptions {
        config_path: Some(args.config.clone()),
        config,
        config_text: text,
        overrides,
    }) {
        Ok(d) => d,
        Err(e) => {
            tracing::error!("cannot start: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    if let Some(a) = daemon.fri_addr {
        tracing::info!("running; FRI on {a}");
    }
    let outcome = daemon.wait();
    for f in &outcome.log_files {
        tracing::info!("log {}", f.display());
    }
    if let Some(e) = outcome.log_error {
        // Warned when it happened; the exit status stays 0: control ended in order, only the
        // log is short.
        tracing::info!("the session log is incomplete: {e}");
    }
    tracing::info!("stopped");
    ExitCode::SUCCESS
}
