//! The MCAP session log on the side thread: records and events from the RT channels into
//! `telemetry::SessionLogWriter`. An error (disk full) stops logging with a clear message;
//! control goes on and the channels keep being drained.
//!
//! The live view is fed by the writer's tap, so it needs a writer even without a log: with
//! `logging.enabled = false`, when the log cannot be started, and after it stopped, a writer
//! without files ([`SessionLogWriter::without_files`]) runs for the tap alone.
//!
//! A log file deleted under the writer (its directory removed, the file unlinked or replaced)
//! gives no write error: the writes go on into an inode nobody can open. So every second the
//! open file is compared with its path ([`super::log_watch`]); a file that is gone is a log
//! error at once, and logging resumes in a new file (the directory created again, as at
//! start) as soon as that succeeds, tried every second.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use crossbeam_channel::Receiver;
use telemetry::{CycleRecord, Event, EventKind, LogOptions, MessageTap, SessionLogWriter};

use super::log_watch::{FileWatch, LINK_CHECK_EVERY};
use super::{ReloadOutcome, SideOutcome};
use crate::config::Config;
use crate::rt::Monitor;

/// The robot description attached to every log file.
const URDF: &str = include_str!("../../../../config/lwr4plus.urdf");
/// Flight recorder length, s.
const FLIGHT_RECORDER_S: f64 = 2.0;
/// An event stamped later than every cycle logged is held (for log-time order) until a later
/// cycle is logged, or until it is this old: while no cycles come (the robot not connected),
/// events still reach the log. A record or event that comes later still with an older stamp
/// (the RT thread stalled, or an event stamped with the last measurement's time but raised
/// long after it) is logged at the latest log time by the writer, and counted.
const EVENT_HOLD_NS: u64 = 100_000_000;

/// `/tf` every this many cycles for `logging.tf_rate_hz`.
fn tf_decimation(config: &Config) -> u32 {
    let rate = 1.0 / config.robot.sample_time_s;
    ((rate / config.logging.tf_rate_hz.max(1e-3)).round() as u32).max(1)
}

/// The writer, or why there is none.
#[derive(Debug)]
pub(super) struct Logger {
    writer: Option<SessionLogWriter>,
    /// Whether `writer` writes files (else it runs for the tap alone).
    files: bool,
    error: Option<String>,
    paths: Vec<PathBuf>,
    /// The live view's observer, and what a writer for it alone needs.
    tap: Option<Arc<dyn MessageTap>>,
    options: LogOptions,
    text: String,
    session_info: std::collections::BTreeMap<String, String>,
    /// `logging.dir` (empty: no files).
    dir: PathBuf,
    /// Files of the writers before the current one (a log that was lost and resumed).
    earlier: Vec<PathBuf>,
    /// The current file, compared with its path every [`LINK_CHECK_EVERY`].
    watch: Option<FileWatch>,
    last_check: Instant,
    /// Since the current file was found gone: waiting to resume in a new one.
    lost: Option<Lost>,
    /// The events said on the journal, and what status keeps of them.
    journal: super::journal::Journal,
}

/// A log file found gone, logging not resumed yet.
#[derive(Debug)]
struct Lost {
    /// What the error said when it was found.
    message: String,
    /// Whether a failure to resume was warned of already.
    warned: bool,
}

impl Logger {
    /// No log (yet): the session has not started.
    pub(super) fn idle() -> Self {
        Self {
            writer: None,
            files: false,
            error: None,
            paths: Vec::new(),
            tap: None,
            options: LogOptions::default(),
            text: String::new(),
            session_info: std::collections::BTreeMap::new(),
            dir: PathBuf::new(),
            earlier: Vec::new(),
            watch: None,
            last_check: Instant::now(),
            lost: None,
            journal: super::journal::Journal::default(),
        }
    }

    pub(super) fn start(
        config: &Config,
        text: &str,
        session_info: &std::collections::BTreeMap<String, String>,
        tap: Option<Arc<dyn MessageTap>>,
    ) -> Self {
        let l = &config.logging;
        let dt = config.robot.sample_time_s;
        let options = LogOptions {
            max_file_bytes: l.rotate_size_mb.saturating_mul(1 << 20).max(64 * 1024),
            max_file_duration: Duration::from_secs_f64(l.rotate_duration_s.max(1.0)),
            tf_decimation: tf_decimation(config),
            flight_recorder_cycles: (FLIGHT_RECORDER_S / dt).ceil() as usize,
            ..LogOptions::default()
        };
        let mut logger = Self {
            options,
            text: text.to_owned(),
            session_info: session_info.clone(),
            tap,
            dir: if l.enabled {
                l.dir.clone()
            } else {
                PathBuf::new()
            },
            ..Self::idle()
        };
        if !l.enabled {
            logger.start_without_files();
            return logger;
        }
        match logger.open_writer() {
            Ok(w) => logger.take_writer(w),
            Err(e) => {
                let msg = format!(
                    "logging disabled: cannot start a log in {}: {e}",
                    l.dir.display()
                );
                tracing::warn!("{msg}");
                logger.error = Some(msg);
                logger.start_without_files();
            }
        }
        logger
    }

    /// A new writer with files in `logging.dir` (created if missing), its statics written.
    fn open_writer(&self) -> Result<SessionLogWriter, telemetry::TelemetryError> {
        let (options, info) = (self.options.clone(), self.session_info.clone());
        let created = match &self.tap {
            Some(tap) => SessionLogWriter::create_tapped(
                &self.dir,
                &self.text,
                URDF,
                options,
                SystemTime::now(),
                tap.clone(),
            ),
            None => SessionLogWriter::create(&self.dir, &self.text, URDF, options),
        };
        created.and_then(|mut w| w.set_session_info(info).map(|()| w))
    }

    /// Makes `w` (writing files) the writer; its file is watched from now on.
    fn take_writer(&mut self, w: SessionLogWriter) {
        self.watch = w.paths().last().and_then(|p| FileWatch::open(p).ok());
        self.writer = Some(w);
        self.files = true;
        self.refresh_paths();
    }

    /// The files of every writer of this session, in order.
    fn refresh_paths(&mut self) {
        if let Some(w) = self.writer.as_ref().filter(|_| self.files) {
            self.paths = self.earlier.iter().chain(w.paths()).cloned().collect();
        }
    }

    /// A writer for the live view alone (no files), if there is a live view.
    fn start_without_files(&mut self) {
        let Some(tap) = self.tap.clone() else {
            return;
        };
        let (text, options) = (&self.text, self.options.clone());
        let created = SessionLogWriter::without_files(text, URDF, options, SystemTime::now(), tap)
            .and_then(|mut w| w.set_session_info(self.session_info.clone()).map(|()| w));
        match created {
            Ok(w) => {
                self.writer = Some(w);
                self.files = false;
            }
            Err(e) => tracing::warn!("live view: no messages: {e}"),
        }
    }

    pub(super) fn paths(&self) -> Vec<PathBuf> {
        self.paths.clone()
    }

    /// What status keeps of the events (foreign senders, stalls, clock steps).
    pub(super) fn notes(&self) -> &super::journal::EventNotes {
        &self.journal.notes
    }

    /// The wall clock was stepped by `step_s` (s): an event in the log, a warning, a note.
    pub(super) fn clock_stepped(&mut self, step_s: f64) {
        let notes = &mut self.journal.notes;
        notes.clock_steps = (notes.clock_steps.0 + 1, Some(step_s));
        tracing::warn!(
            step_s,
            "the wall clock was stepped by {step_s:+.3} s (NTP, chrony or by hand): cycle timing, ages and log stamps run on the monotonic clock and are unaffected; wall-clock times in the log's metadata differ by the step from here on"
        );
        self.event(&Event {
            stamp_ns: crate::rt::sys::session_ns(),
            cycle: 0,
            kind: EventKind::ClockStepped { step_s },
        });
    }

    /// How many files the session has started (without copying their paths).
    pub(super) fn path_count(&self) -> usize {
        self.paths.len()
    }

    pub(super) fn error(&self) -> Option<String> {
        self.error.clone()
    }

    fn fail(&mut self, e: &telemetry::TelemetryError) {
        if self.files && self.lost.is_none() && !self.dir.is_dir() {
            // A rotation into a directory deleted since: the same loss the check finds.
            self.file_lost(&format!("could not be followed by a new part ({e})"));
            return;
        }
        let text = e.to_string();
        let msg = if text.contains("logging stopped") {
            text
        } else {
            format!("logging stopped: {text}; control goes on without a log")
        };
        // Once: the writer is dropped here, later records are not written (nor reported).
        tracing::warn!("{msg}");
        self.error = Some(msg);
        self.refresh_paths();
        let files = self.files;
        if self.writer.take().is_some() && files {
            self.watch = None;
            self.start_without_files();
        }
    }

    /// Drains both channels in log-time order: before each record, every event already sent.
    /// The RT thread sends a cycle's events before its record, so they are all here by then;
    /// the writer puts each one between the cycles its stamp falls between.
    pub(super) fn drain(
        &mut self,
        records: &Receiver<CycleRecord>,
        events: &Receiver<Event>,
        monitor: &Monitor,
    ) {
        self.take_events(events, monitor);
        while let Ok(rec) = records.try_recv() {
            self.take_events(events, monitor);
            if let Some(w) = self.writer.as_mut()
                && let Err(e) = w.write_cycle(&rec)
            {
                self.fail(&e);
            }
        }
        self.take_events(events, monitor);
        let until = crate::rt::sys::session_ns().saturating_sub(EVENT_HOLD_NS);
        if let Some(w) = self.writer.as_mut()
            && let Err(e) = w.release_events(until)
        {
            self.fail(&e);
        }
        self.refresh_paths();
        if self.last_check.elapsed() >= LINK_CHECK_EVERY {
            self.last_check = Instant::now();
            self.check_file();
        }
    }

    /// Whether the current file is still the one at its path; if not, the log error, and
    /// while it lasts, an attempt to resume in a new file.
    fn check_file(&mut self) {
        if self.lost.is_some() {
            self.resume();
            return;
        }
        let Some(current) = self
            .writer
            .as_ref()
            .filter(|_| self.files)
            .and_then(|w| w.paths().last())
        else {
            return;
        };
        // A rotation started another file: watch that one.
        if self
            .watch
            .as_ref()
            .is_none_or(|w| w.path() != current.as_path())
        {
            match FileWatch::open(current) {
                Ok(w) => self.watch = Some(w),
                Err(e) => {
                    self.file_lost(&format!("cannot be opened to be watched ({e})"));
                    return;
                }
            }
        }
        if let Some(gone) = self.watch.as_ref().and_then(FileWatch::gone) {
            self.file_lost(&gone);
        }
    }

    /// The current file is gone (`what` happened to it): the log error, the writer dropped,
    /// and a first attempt to resume in a new file.
    fn file_lost(&mut self, what: &str) {
        let current = self
            .writer
            .as_ref()
            .and_then(|w| w.paths().last().cloned())
            .unwrap_or_default();
        let parts = self
            .writer
            .as_ref()
            .map_or(0, |w| w.paths().iter().filter(|p| !p.exists()).count());
        let message = format!(
            "log file {} {what} (logging.dir {}): {parts} file(s) of this session's log lost; \
             logging resumes in a new file once {} can be written again",
            current.display(),
            self.dir.display(),
            self.dir.display()
        );
        tracing::error!("{message}");
        self.error = Some(message.clone());
        self.refresh_paths();
        self.earlier.clone_from(&self.paths);
        // Nobody can read what it would still write; dropping it frees the inode.
        self.writer = None;
        self.watch = None;
        self.start_without_files();
        self.lost = Some(Lost {
            message,
            warned: false,
        });
        self.resume();
    }

    /// Tries to start logging again in a new file in `logging.dir`.
    fn resume(&mut self) {
        if self.lost.is_none() {
            return;
        }
        let opened = self.open_writer();
        let Some(lost) = self.lost.as_mut() else {
            return;
        };
        match opened {
            Ok(w) => {
                let path = w.paths().last().cloned().unwrap_or_default();
                let message = format!(
                    "{}; logging resumed in {} at {}",
                    lost.message,
                    path.display(),
                    telemetry::naming::utc_stamp(SystemTime::now())
                );
                tracing::info!(notice = true, "log: resumed in {}", path.display());
                self.error = Some(message);
                self.lost = None;
                self.take_writer(w);
            }
            Err(e) if !lost.warned => {
                lost.warned = true;
                tracing::warn!(
                    "log: cannot resume in {}: {e}; trying again every second",
                    self.dir.display()
                );
            }
            Err(_) => {}
        }
    }

    /// The events waiting, to the journal and the log. A fault's joint and values come from
    /// `monitor`, which the RT thread updates before it sends the event.
    fn take_events(&mut self, events: &Receiver<Event>, monitor: &Monitor) {
        while let Ok(ev) = events.try_recv() {
            if matches!(ev.kind, EventKind::Fault { .. }) {
                self.journal.fault = super::journal::FaultDetail::of(&monitor.snapshot());
            }
            self.journal.event(&ev);
            self.event(&ev);
        }
    }

    fn event(&mut self, ev: &Event) {
        if let Some(w) = self.writer.as_mut()
            && let Err(e) = w.write_event(ev)
        {
            self.fail(&e);
        }
    }

    pub(super) fn reload(&mut self, outcome: &ReloadOutcome, text: &str, config: &Config) {
        let stamp_ns = crate::rt::sys::session_ns();
        self.event(&Event {
            stamp_ns,
            cycle: 0,
            kind: EventKind::Reload {
                accepted: outcome.accepted,
            },
        });
        if outcome.accepted && !outcome.changed.is_empty() {
            // What a writer started later (for the live view alone) begins with.
            self.text = text.to_owned();
            self.options.tf_decimation = tf_decimation(config);
        }
        if outcome.accepted
            && !outcome.changed.is_empty()
            && let Some(w) = self.writer.as_mut()
            && let Err(e) = w
                .config_changed(text)
                .and_then(|()| w.set_tf_decimation(tf_decimation(config)))
        {
            self.fail(&e);
        }
    }

    pub(super) fn finish(mut self) -> SideOutcome {
        if let Some(w) = self.writer.take() {
            let late = w.stats().late_messages;
            if late > 0 {
                tracing::info!(
                    "log: {late} messages reached the writer after later ones and are logged at the later time (their stamps kept)"
                );
            }
            match w.finish() {
                Ok(paths) if self.files => {
                    self.paths = self.earlier.iter().cloned().chain(paths).collect();
                }
                Ok(_) => {}
                Err(e) if self.files => self.error = Some(format!("finishing the log: {e}")),
                Err(_) => {}
            }
        }
        SideOutcome {
            log_files: self.paths,
            log_error: self.error,
        }
    }
}
