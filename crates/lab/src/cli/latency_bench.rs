//! Hidden subcommands of the end-to-end latency benchmark (`tools/bench/end_to_end.sh`):
//!
//! - `dq-lab latency-floor --sample-time S --seconds N --cpu C [--sender-cpu C]
//!   [--priority P] [--sender-priority P] [--idle-poll] [--json FILE]`: the bare UDP echo
//!   ([`dq_lab::latency_bench::echo_floor`]); one summary line on stdout.
//! - `dq-lab log-timing [--skip-s S] FILE...`: the daemon's response time of every
//!   cycle in an MCAP session log (the first S seconds apart), as one JSON object on stdout.
//!
//! Exit status: 0, 1 when the run or the read failed, 2 for bad arguments (clap).

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::args;
use dq_lab::latency_bench::{FloorOptions, ThreadPlacement, echo_floor, log_timing};

use dq_admittance::output;

use super::EXIT_IO;

/// Options of `latency-floor`.
#[derive(Debug, clap::Args)]
pub(crate) struct FloorArgs {
    /// Period of the sender, s (the FRI sample time).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.001, value_parser = args::sample_time)]
    sample_time: f64,
    /// Run length, s.
    #[arg(long, value_name = "N", default_value_t = 60.0, value_parser = args::run_seconds)]
    seconds: f64,
    /// CPU of the responder (the daemon's `realtime.cpu`), and of the sender unless
    /// `--sender-cpu` is given.
    #[arg(long, value_name = "C", value_parser = args::cpu)]
    cpu: Option<usize>,
    /// CPU of the sender (where the emulator runs).
    #[arg(long, value_name = "C", value_parser = args::cpu)]
    sender_cpu: Option<usize>,
    /// SCHED_FIFO priority of the responder (the daemon's `realtime.priority`); 0: none.
    #[arg(long, value_name = "P", default_value_t = 80, value_parser = args::priority)]
    priority: i32,
    /// SCHED_FIFO priority of the sender (the emulator's `timing.realtime_priority`); 0: none.
    #[arg(long, value_name = "P", default_value_t = 80, value_parser = args::priority)]
    sender_priority: i32,
    /// Skip `mlockall`.
    #[arg(long)]
    no_lock_memory: bool,
    /// Spin a SCHED_IDLE thread on the responder's CPU (the daemon's `realtime.idle_poll`).
    #[arg(long)]
    idle_poll: bool,
    /// Write the full report here as JSON.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// Runs `latency-floor`.
pub(crate) fn run_floor(args: &FloorArgs) -> ExitCode {
    let options = FloorOptions {
        sample_time_s: args.sample_time,
        seconds: args.seconds,
        sender: ThreadPlacement {
            cpu: args.sender_cpu.or(args.cpu),
            priority: args.sender_priority,
        },
        responder: ThreadPlacement {
            cpu: args.cpu,
            priority: args.priority,
        },
        lock_memory: !args.no_lock_memory,
        idle_poll: args.idle_poll,
    };
    let report = match echo_floor(&options) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("dq-lab latency-floor: {e:#}");
            return ExitCode::FAILURE;
        }
    };
    for w in &report.realtime.warnings {
        eprintln!("dq-lab latency-floor: warning: {w}");
    }
    let (r, t) = (&report.response_us, &report.round_trip_us);
    let printed = dq_admittance::outln!(
        "echo {} s at {} ms: response p50 {} p99 {} p99.9 {} max {:.1} us; round trip p50 {} p99 {} p99.9 {} max {:.1} us; {} sent, {} lost",
        report.seconds,
        report.sample_time_s * 1e3,
        r.p50,
        r.p99,
        r.p99_9,
        r.max,
        t.p50,
        t.p99,
        t.p99_9,
        t.max,
        report.sent,
        report.lost
    );
    if let Err(e) = printed {
        return output::exit_after(&e, "dq-lab latency-floor");
    }
    if let Some(path) = &args.json {
        let written = serde_json::to_string_pretty(&report)
            .map_err(std::io::Error::other)
            .and_then(|text| std::fs::write(path, text));
        if let Err(e) = written {
            eprintln!("dq-lab latency-floor: {}: {e}", path.display());
            return ExitCode::from(EXIT_IO);
        }
    }
    ExitCode::SUCCESS
}

/// Options of `log-timing`.
#[derive(Debug, clap::Args)]
pub(crate) struct LogTimingArgs {
    /// The session's MCAP files, in order.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Warm-up left out of the steady-state figures, s of the session.
    #[arg(long, value_name = "S", default_value_t = 0.0, value_parser = args::skip_seconds)]
    skip_s: f64,
}

/// Runs `log-timing`.
pub(crate) fn run_log_timing(args: &LogTimingArgs) -> ExitCode {
    let files: Vec<&std::path::Path> = args.files.iter().map(PathBuf::as_path).collect();
    match log_timing(&files, args.skip_s) {
        Ok(t) => match serde_json::to_string_pretty(&t) {
            Ok(text) => match dq_admittance::outln!("{text}") {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => output::exit_after(&e, "dq-lab log-timing"),
            },
            Err(e) => {
                eprintln!("dq-lab log-timing: {e}");
                ExitCode::from(EXIT_IO)
            }
        },
        Err(e) => {
            eprintln!("dq-lab log-timing: {e:#}");
            ExitCode::FAILURE
        }
    }
}
