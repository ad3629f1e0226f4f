//! `dq-admittance replay LOG.mcap`: a summary of a session log, and optionally a bit-exact
//! re-run of the RT core on the logged inputs (`--verify`) and a what-if with other gains
//! (`--config`). Other consumers of every cycle plug in as [`CycleExport`]s (the lab's
//! `dq-lab replay --csv/--plot`, which keeps plotting out of the service binary). See
//! `docs/replay.md`.
//!
//! Reading is streamed (a 10-minute session at 1 kHz holds 600 000 records, far too many to
//! keep): a first pass over the files gathers the summary, the config snapshots, the session
//! metadata and the command events (which the writer logs a little after the cycle they apply
//! to); a second pass, only when asked for, feeds every cycle to the verifier, the what-if
//! runs and the exports.

pub mod command;
mod measurement;
mod motion_tally;
mod source;
mod summary;
mod verify;
mod whatif;

use std::io::Write;
use std::path::PathBuf;

use crate::progress::{Progress, Unit};

pub use source::{FileReport, Session};
pub use summary::Summary;
pub use verify::Mismatch;

/// What to do with a log.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// The log file (first part of a session, or any file).
    pub log: PathBuf,
    /// Re-run the core and compare bit for bit.
    pub verify: bool,
    /// What-if: these gains against the logged ones.
    pub config: Option<PathBuf>,
    /// Write both what-if runs as CSV into this folder.
    pub write_runs: Option<PathBuf>,
    /// No summary and no progress bar: results and errors only.
    pub quiet: bool,
}

/// Why a replay could not be done (exit status 2; a verify mismatch is not an error).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A log file cannot be opened or holds nothing readable.
    #[error("{path}: {reason}")]
    Input {
        /// The file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// The log lacks something a requested step needs (config, session metadata, part 0).
    #[error("{0}")]
    Missing(String),
    /// The `--config` file is unreadable or invalid.
    #[error("{0}")]
    Config(String),
    /// Writing an output failed.
    #[error("cannot write {path}: {reason}")]
    Output {
        /// The file or folder.
        path: String,
        /// The OS or encoder error.
        reason: String,
    },
}

impl ReplayError {
    /// A `map_err` for writing `path`.
    pub fn output(path: &std::path::Path) -> impl Fn(std::io::Error) -> Self + '_ {
        move |e| Self::Output {
            path: path.display().to_string(),
            reason: e.to_string(),
        }
    }
}

/// What the first pass learnt that an export needs before the second pass.
#[derive(Debug, Clone, Copy)]
pub struct ScanInfo<'a> {
    /// Stamp of the first cycle, ns (the CSV's time origin).
    pub first_stamp_ns: u64,
    /// Cycles in the session.
    pub cycles: u64,
    /// The daemon's response time of every cycle, ns (in log order).
    pub latencies_ns: &'a [u32],
}

/// A consumer of every cycle record of the second pass.
pub trait CycleExport {
    /// One cycle, in log order.
    ///
    /// # Errors
    /// Writing the output failed.
    fn cycle(&mut self, record: &telemetry::CycleRecord) -> Result<(), ReplayError>;
    /// After the last cycle: finish the output; the returned lines are printed
    /// (e.g. `csv: PATH`).
    ///
    /// # Errors
    /// Writing the output failed.
    fn finish(self: Box<Self>, scan: &ScanInfo<'_>) -> Result<Vec<String>, ReplayError>;
}

/// Makes the exports once the first pass is done (they need its [`ScanInfo`]).
pub type ExportFactory<'a> =
    dyn FnOnce(&ScanInfo<'_>) -> Result<Vec<Box<dyn CycleExport>>, ReplayError> + 'a;

/// What a replay found.
#[derive(Debug)]
pub struct ReplayOutcome {
    /// The summary of what was read.
    pub summary: Summary,
    /// `Some(Ok(n))`: `n` cycles verified bit-exact; `Some(Err(m))`: the first mismatch.
    pub verify: Option<Result<u64, Mismatch>>,
}

/// Runs a replay, printing to `out` (the summary unless quiet, then each result).
///
/// # Errors
/// [`ReplayError`]: the log, the `--config` file or an output.
pub fn run(options: &ReplayOptions, out: &mut dyn Write) -> Result<ReplayOutcome, ReplayError> {
    run_with_exports(options, None, out)
}

/// [`run`], with `exports` fed every cycle of the second pass and finished at the end.
///
/// # Errors
/// [`ReplayError`]: the log, the `--config` file or an output.
pub fn run_with_exports(
    options: &ReplayOptions,
    exports: Option<Box<ExportFactory<'_>>>,
    out: &mut dyn Write,
) -> Result<ReplayOutcome, ReplayError> {
    let session = Session::discover(&options.log)?;
    if options.verify {
        verify::require_first_part(&session)?;
    }
    let second_pass = second_pass_needed(options) || exports.is_some();
    let passes = 1 + u64::from(second_pass);
    let mut bar = Progress::new(
        "replay",
        session.total_bytes() * passes,
        Unit::Bytes,
        !options.quiet,
    );
    let scan = summary::scan(&session, &mut bar)?;
    let io = |e: std::io::Error| ReplayError::Output {
        path: "stdout".into(),
        reason: e.to_string(),
    };
    if !options.quiet {
        bar.suspend(|| write!(out, "{}", scan.summary.render(&session)))
            .map_err(io)?;
    }
    let mut verifier = if options.verify {
        Some(verify::Verifier::new(&session, &scan)?)
    } else {
        None
    };
    let mut what_if = match &options.config {
        Some(path) => Some(whatif::WhatIf::new(
            path,
            &scan,
            options.write_runs.as_deref(),
        )?),
        None => None,
    };
    let info = ScanInfo {
        first_stamp_ns: scan.summary.first_stamp_ns,
        cycles: scan.summary.cycles,
        latencies_ns: &scan.latencies_ns,
    };
    let mut exports = match exports {
        Some(make) => make(&info)?,
        None => Vec::new(),
    };
    if second_pass {
        source::for_each_item(&session, &mut bar, |item| {
            let telemetry::LogItem::Cycle(rec) = item else {
                return Ok(());
            };
            if let Some(v) = verifier.as_mut() {
                v.step(&rec);
            }
            if let Some(w) = what_if.as_mut() {
                w.step(&rec)?;
            }
            for e in &mut exports {
                e.cycle(&rec)?;
            }
            Ok(())
        })?;
    }
    bar.clear();
    let verify = verifier.map(|v| {
        let result = v.finish();
        let _ = writeln!(out, "{}", verify::render(&result));
        if result.is_err() && !scan.summary.complete() {
            let _ = writeln!(
                out,
                "note: the log is truncated; a command event is logged a little after its cycle, so one cut off with the tail would show as a difference near the end"
            );
        }
        result
    });
    if let Some(w) = what_if {
        write!(out, "{}", w.finish()?).map_err(io)?;
    }
    for e in exports {
        for line in e.finish(&info)? {
            writeln!(out, "{line}").map_err(io)?;
        }
    }
    Ok(ReplayOutcome {
        summary: scan.summary,
        verify,
    })
}

fn second_pass_needed(options: &ReplayOptions) -> bool {
    options.verify || options.config.is_some()
}
