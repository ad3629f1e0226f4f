//! The session log writer: runs on the side thread, drains cycle records and events, writes
//! one MCAP file per session part, rotating by size and duration.
//!
//! Durability: the open chunk is closed and handed to the OS at least every
//! [`LogOptions::chunk_duration`] of log time (and whenever it reaches
//! [`LogOptions::chunk_bytes`]), so a `kill -9` loses at most that chunk: once
//! [`SessionLogWriter::write_cycle`] has returned for a cycle stamped `t`, every message with
//! a log time at or before `t - chunk_duration` is in the file. Chunks are written whole and
//! the file only grows, so a file cut that way ends after its last complete chunk (plus at
//! most a cut record): it has no summary, and streaming readers (the `mcap` crate's, and
//! [`crate::LogReader`]) read everything before the cut.
//!
//! Order: messages are written in log-time order across all channels. Cycle records arrive
//! in order; an event stamped later than the latest cycle written waits in a small queue
//! until a cycle at or after its stamp is written, or until [`SessionLogWriter::release_events`]
//! says its time has passed; one that arrives after later messages were written is logged
//! at the latest log time (its stamp stays its publish time) and counted in
//! [`WriterStats::late_messages`].
//! Failure: the first error (a full disk is [`TelemetryError::DiskFull`]) stops the writer;
//! later calls return [`TelemetryError::Stopped`] at once, so the daemon can keep controlling.

mod held;
mod options;
mod segment;
mod tap;
mod tracked;

use options::encode_buffer_bytes;
pub use options::{LogOptions, WriterStats};
pub use segment::SESSION_METADATA;
pub use tap::{MessageTap, TappedMessage};

use std::collections::{BTreeMap, VecDeque};
use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{SystemTime, UNIX_EPOCH};

use crate::error::TelemetryError;
use crate::naming;
use crate::record::{CycleRecord, Event, EventKind};
use crate::schemas;
use held::HeldEvents;

pub(crate) use segment::{Segment, SessionStatics, Tracked};

type FileSink = Tracked<LogSink>;

/// Where a segment's bytes go: its file, or nowhere when the writer runs for its tap alone
/// ([`SessionLogWriter::without_files`]).
#[derive(Debug)]
enum LogSink {
    File(BufWriter<File>),
    Nowhere { pos: u64, end: u64 },
}

impl Write for LogSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Self::File(f) => f.write(buf),
            Self::Nowhere { pos, end } => {
                *pos += buf.len() as u64;
                *end = (*end).max(*pos);
                Ok(buf.len())
            }
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Self::File(f) => f.flush(),
            Self::Nowhere { .. } => Ok(()),
        }
    }
}

impl Seek for LogSink {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        match self {
            Self::File(f) => f.seek(to),
            Self::Nowhere { pos, end } => {
                let base = match to {
                    SeekFrom::Start(n) => Some(n),
                    SeekFrom::End(d) => end.checked_add_signed(d),
                    SeekFrom::Current(d) => pos.checked_add_signed(d),
                };
                *pos = base.ok_or(std::io::ErrorKind::InvalidInput)?;
                Ok(*pos)
            }
        }
    }
}

/// Writes one session's log: see the module documentation.
#[derive(Debug)]
pub struct SessionLogWriter {
    dir: PathBuf,
    session_stamp: String,
    next_part: u32,
    options: LogOptions,
    config_toml: String,
    config_metadata: BTreeMap<String, String>,
    session_info: BTreeMap<String, String>,
    urdf: String,
    segment: Option<Segment<FileSink>>,
    stopped: bool,
    buf: Vec<u8>,
    recorder: VecDeque<CycleRecord>,
    stats: WriterStats,
    last_cycle: Option<u64>,
    /// Latest cycle or event stamp written, or the session start: the time of a config
    /// snapshot, epoch ns.
    last_stamp_ns: u64,
    /// Latest cycle or event stamp written (`None` before the first), epoch ns.
    written_ns: Option<u64>,
    rt_drops_seen: u64,
    paths: Vec<PathBuf>,
    /// Events stamped after `written_ns`, in stamp order.
    held: HeldEvents,
    /// `late_messages` of the files already finished.
    late_before: u64,
    /// `false`: no files, the tap alone ([`Self::without_files`]).
    files: bool,
    tap: Option<Arc<dyn MessageTap>>,
}

/// Epoch nanoseconds of a system time (0 before 1970).
fn epoch_ns(t: SystemTime) -> u64 {
    t.duration_since(UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

/// Flattens a TOML document into dotted keys (`controller.gains.k = 2.0`) for MCAP metadata.
fn flatten_toml(toml_text: &str) -> Result<BTreeMap<String, String>, TelemetryError> {
    fn walk(prefix: &str, value: &toml::Value, out: &mut BTreeMap<String, String>) {
        match value {
            toml::Value::Table(table) => {
                for (k, v) in table {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            toml::Value::String(s) => {
                out.insert(prefix.to_owned(), s.clone());
            }
            other => {
                out.insert(prefix.to_owned(), other.to_string());
            }
        }
    }
    let table: toml::Table = toml_text
        .parse()
        .map_err(|e: toml::de::Error| TelemetryError::ConfigToml(e.to_string()))?;
    let mut out = BTreeMap::new();
    walk("", &toml::Value::Table(table), &mut out);
    Ok(out)
}

impl SessionLogWriter {
    /// Starts a session log in `dir` (created if missing), named by the current UTC time.
    /// `config_toml` is the full config text, `urdf` the robot description.
    pub fn create(
        dir: &Path,
        config_toml: &str,
        urdf: &str,
        options: LogOptions,
    ) -> Result<Self, TelemetryError> {
        Self::create_at(dir, config_toml, urdf, options, SystemTime::now())
    }

    /// As [`Self::create`], with the session start time given (file name, and log time of the
    /// first file's static records).
    pub fn create_at(
        dir: &Path,
        config_toml: &str,
        urdf: &str,
        options: LogOptions,
        start: SystemTime,
    ) -> Result<Self, TelemetryError> {
        Self::start(Some(dir), config_toml, urdf, options, start, None)
    }

    /// As [`Self::create_at`], with every message written also handed to `tap` (from the
    /// first static record of the first file on).
    pub fn create_tapped(
        dir: &Path,
        config_toml: &str,
        urdf: &str,
        options: LogOptions,
        start: SystemTime,
        tap: Arc<dyn MessageTap>,
    ) -> Result<Self, TelemetryError> {
        Self::start(Some(dir), config_toml, urdf, options, start, Some(tap))
    }

    /// A writer that decides and encodes every message as a log would, for `tap` alone: no
    /// file is written (a live view while logging is disabled, or after the log stopped).
    pub fn without_files(
        config_toml: &str,
        urdf: &str,
        options: LogOptions,
        start: SystemTime,
        tap: Arc<dyn MessageTap>,
    ) -> Result<Self, TelemetryError> {
        Self::start(None, config_toml, urdf, options, start, Some(tap))
    }

    fn start(
        dir: Option<&Path>,
        config_toml: &str,
        urdf: &str,
        options: LogOptions,
        start: SystemTime,
        tap: Option<Arc<dyn MessageTap>>,
    ) -> Result<Self, TelemetryError> {
        options.validate()?;
        let config_metadata = flatten_toml(config_toml)?;
        if let Some(dir) = dir {
            std::fs::create_dir_all(dir).map_err(|e| TelemetryError::from_io(dir, e))?;
        }
        let recorder = VecDeque::with_capacity(options.flight_recorder_cycles);
        let buf = Vec::with_capacity(encode_buffer_bytes(options.flight_recorder_cycles));
        let mut writer = Self {
            dir: dir.map(Path::to_path_buf).unwrap_or_default(),
            session_stamp: naming::utc_stamp(start),
            next_part: 0,
            options,
            config_toml: config_toml.to_owned(),
            config_metadata,
            session_info: BTreeMap::new(),
            urdf: urdf.to_owned(),
            segment: None,
            stopped: false,
            buf,
            recorder,
            stats: WriterStats::default(),
            last_cycle: None,
            last_stamp_ns: epoch_ns(start),
            written_ns: None,
            rt_drops_seen: 0,
            paths: Vec::new(),
            held: HeldEvents::new(),
            late_before: 0,
            files: dir.is_some(),
            tap,
        };
        writer.open_segment(epoch_ns(start))?;
        Ok(writer)
    }

    /// Records facts about the session that the config text does not hold (e.g. the KRL
    /// convention and a calibration read from the sensor), as the metadata record
    /// [`SESSION_METADATA`] of this file and of every later one.
    ///
    /// # Errors
    /// Writing the record failed (the writer stops).
    pub fn set_session_info(
        &mut self,
        info: BTreeMap<String, String>,
    ) -> Result<(), TelemetryError> {
        self.session_info = info;
        let info = self.session_info.clone();
        self.with_segment(|seg, _| seg.write_metadata(SESSION_METADATA, info))
    }

    /// Changes the `/tf` rate from the next cycle on (a live reload of the log rate).
    ///
    /// # Errors
    /// `cycles` is 0.
    pub fn set_tf_decimation(&mut self, cycles: u32) -> Result<(), TelemetryError> {
        let mut options = self.options.clone();
        options.tf_decimation = cycles;
        options.validate()?;
        self.options = options;
        Ok(())
    }

    /// Counters so far.
    pub fn stats(&self) -> WriterStats {
        let open = self.segment.as_ref().map_or(0, |s| s.late_messages);
        WriterStats {
            late_messages: self.late_before + open,
            ..self.stats
        }
    }

    /// Every file this session has started, in order.
    pub fn paths(&self) -> &[PathBuf] {
        &self.paths
    }

    /// True once an error stopped the writer.
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    fn open_segment(&mut self, at_ns: u64) -> Result<(), TelemetryError> {
        let (sink, path) = if self.files {
            let (file, path) = self.create_file()?;
            (
                LogSink::File(BufWriter::with_capacity(256 * 1024, file)),
                path,
            )
        } else {
            self.next_part += 1;
            let sink = LogSink::Nowhere { pos: 0, end: 0 };
            (sink, PathBuf::from("(no file: live view only)"))
        };
        let (sink, extent) = Tracked::new(sink);
        let statics = SessionStatics {
            config_toml: &self.config_toml,
            config_metadata: &self.config_metadata,
            urdf: &self.urdf,
            session_stamp: &self.session_stamp,
            part: self.next_part - 1,
            session_info: &self.session_info,
            tap: self.tap.as_ref(),
        };
        if self.files {
            self.paths.push(path.clone());
        }
        self.stats.files += 1;
        let segment = Segment::start(
            sink,
            extent,
            &path,
            &self.options,
            &statics,
            at_ns,
            &mut self.buf,
        )?;
        self.segment = Some(segment);
        Ok(())
    }

    /// The next free file name of the session, created.
    fn create_file(&mut self) -> Result<(File, PathBuf), TelemetryError> {
        loop {
            if self.next_part > 999 {
                return Err(TelemetryError::NamesExhausted {
                    dir: self.dir.clone(),
                    stem: naming::file_name(&self.session_stamp, 0),
                });
            }
            let path = self
                .dir
                .join(naming::file_name(&self.session_stamp, self.next_part));
            self.next_part += 1;
            // create_new: never overwrite a file, even one of another session started in the
            // same second; that session's numbering simply continues.
            match OpenOptions::new()
                .read(true)
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(file) => return Ok((file, path)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(TelemetryError::from_io(&path, e)),
            }
        }
    }

    /// Runs `f` on the open segment; the first error stops the writer for good.
    fn with_segment<T>(
        &mut self,
        f: impl FnOnce(&mut Segment<FileSink>, &mut Vec<u8>) -> Result<T, TelemetryError>,
    ) -> Result<T, TelemetryError> {
        let Some(segment) = self.segment.as_mut().filter(|_| !self.stopped) else {
            return Err(TelemetryError::Stopped);
        };
        let result = f(segment, &mut self.buf);
        if result.is_err() {
            self.stop();
        }
        result
    }

    fn stop(&mut self) {
        self.stopped = true;
        self.late_before += self.segment.as_ref().map_or(0, |s| s.late_messages);
        // Dropping the mcap writer tries to finish the file and ignores failures; on a full
        // disk that fails quietly, and the reader recovers the file's prefix.
        self.segment = None;
    }

    fn rotate_if_due(&mut self, at_ns: u64) -> Result<(), TelemetryError> {
        let Some(segment) = self.segment.as_mut() else {
            return Err(TelemetryError::Stopped);
        };
        if !segment.has_cycles() {
            // A file's age counts from its first cycle, on the log's clock (which is
            // simulated time in lockstep, not the wall clock the file was opened at).
            segment.first_ns = at_ns;
            return Ok(());
        }
        let age = at_ns.saturating_sub(segment.first_ns);
        let due = segment.bytes() >= self.options.max_file_bytes
            || u128::from(age) >= self.options.max_file_duration.as_nanos();
        if !due {
            return Ok(());
        }
        self.late_before += segment.late_messages;
        let finished = self.segment.take().map(Segment::finish).transpose();
        let result = finished.and_then(|_| self.open_segment(at_ns));
        if result.is_err() {
            self.stop();
        }
        result
    }

    /// Notices records lost between the RT thread and here, and logs them as an event.
    fn account_losses(&mut self, rec: &CycleRecord) -> Result<(), TelemetryError> {
        let gap = match self.last_cycle {
            Some(last) if rec.cycle > last + 1 => rec.cycle - last - 1,
            _ => 0,
        };
        let rt_new = rec.timing.log_drops.saturating_sub(self.rt_drops_seen);
        self.rt_drops_seen = self.rt_drops_seen.max(rec.timing.log_drops);
        let lost = gap.max(rt_new);
        if lost == 0 {
            return Ok(());
        }
        self.stats.records_lost += lost;
        let ev = Event {
            stamp_ns: rec.stamp_ns,
            cycle: rec.cycle,
            kind: EventKind::RecordsLost {
                lost,
                total: self.stats.records_lost,
            },
        };
        self.write_event(&ev)
    }

    /// Writes one cycle: the controller state always, the viewing channels and `/tf` when
    /// their decimation is due. Rotates first if the file is full or old enough. Held events
    /// stamped before the cycle are written before it, those stamped with its time after it
    /// (a fault's flight-recorder dump then ends with the faulting cycle).
    pub fn write_cycle(&mut self, rec: &CycleRecord) -> Result<(), TelemetryError> {
        if self.stopped {
            return Err(TelemetryError::Stopped);
        }
        self.rotate_if_due(rec.stamp_ns)?;
        self.account_losses(rec)?;
        self.write_held(|stamp| stamp < rec.stamp_ns)?;
        let view = rec
            .cycle
            .is_multiple_of(u64::from(self.options.view_decimation));
        let tf = rec
            .cycle
            .is_multiple_of(u64::from(self.options.tf_decimation));
        let chunk_limit = self.options.chunk_duration.as_nanos();
        self.with_segment(|seg, buf| {
            seg.write_cycle(rec, view, tf, buf)?;
            let chunk_age = seg
                .chunk_start_ns()
                .map_or(0, |s| rec.stamp_ns.saturating_sub(s));
            if u128::from(chunk_age) >= chunk_limit {
                seg.flush()?;
            }
            Ok(())
        })?;
        if self.options.flight_recorder_cycles > 0 {
            if self.recorder.len() == self.options.flight_recorder_cycles {
                self.recorder.pop_front();
            }
            self.recorder.push_back(*rec);
        }
        self.stats.cycles += 1;
        self.last_cycle = Some(rec.cycle);
        self.last_stamp_ns = self.last_stamp_ns.max(rec.stamp_ns);
        self.written_ns = self.written_ns.max(Some(rec.stamp_ns));
        self.write_held(|stamp| stamp <= rec.stamp_ns)
    }

    /// Writes the held events whose stamp `due` accepts, earliest first.
    fn write_held(&mut self, due: impl Fn(u64) -> bool) -> Result<(), TelemetryError> {
        while let Some(ev) = self.held.pop_due(&due) {
            self.write_event_now(&ev)?;
        }
        Ok(())
    }

    /// Writes the held events stamped at or before `until_ns` (epoch ns): the caller's
    /// "no cycle stamped before this can still come" (the daemon passes its clock minus a
    /// margin, so events are logged while no cycles arrive, e.g. before the robot connects).
    ///
    /// # Errors
    /// Writing failed (the writer stops).
    pub fn release_events(&mut self, until_ns: u64) -> Result<(), TelemetryError> {
        if self.stopped {
            return Err(TelemetryError::Stopped);
        }
        self.write_held(|stamp| stamp <= until_ns)?;
        // While no cycles come, this is what closes a chunk of events in time.
        let chunk_limit = self.options.chunk_duration.as_nanos();
        self.with_segment(|seg, _| match seg.chunk_start_ns() {
            Some(start) if u128::from(until_ns.saturating_sub(start)) >= chunk_limit => seg.flush(),
            _ => Ok(()),
        })
    }

    /// Events held back, waiting for their log time.
    pub fn held_events(&self) -> usize {
        self.held.len()
    }

    /// Writes an event on `/lwr/events` and `/rosout`: at once if it is stamped at or before
    /// the latest log time written, else when its time comes (see the module documentation).
    /// A fault also writes the flight-recorder dump (the last
    /// [`LogOptions::flight_recorder_cycles`] cycles) and closes the chunk, so the fault
    /// survives a crash that follows it.
    pub fn write_event(&mut self, ev: &Event) -> Result<(), TelemetryError> {
        if self.stopped {
            return Err(TelemetryError::Stopped);
        }
        if self.written_ns.is_some_and(|w| ev.stamp_ns <= w) {
            return self.write_event_now(ev);
        }
        if self.held.is_full()
            && let Some(earliest) = self.held.pop_due(|_| true)
        {
            self.write_event_now(&earliest)?;
        }
        self.held.insert(*ev);
        Ok(())
    }

    fn write_event_now(&mut self, ev: &Event) -> Result<(), TelemetryError> {
        let Some(seg) = self.segment.as_mut().filter(|_| !self.stopped) else {
            return Err(TelemetryError::Stopped);
        };
        let (buf, recorder) = (&mut self.buf, &self.recorder);
        let result = seg.write_event(ev, buf).and_then(|()| match ev.kind {
            EventKind::Fault { flags } => {
                seg.write_flight_recorder(ev, flags, recorder.iter(), buf)?;
                seg.flush()
            }
            _ => Ok(()),
        });
        if result.is_err() {
            self.stop();
        }
        result?;
        self.stats.events += 1;
        self.last_stamp_ns = self.last_stamp_ns.max(ev.stamp_ns);
        self.written_ns = self.written_ns.max(Some(ev.stamp_ns));
        Ok(())
    }

    /// Records a new config (after a reload): `/lwr/config`, a `config` metadata record and a
    /// `config-NNN.toml` attachment, stamped with the latest log time seen. Later files start
    /// with this config.
    pub fn config_changed(&mut self, config_toml: &str) -> Result<(), TelemetryError> {
        let mut meta = flatten_toml(config_toml)?;
        self.stats.config_changes += 1;
        let change = self.stats.config_changes;
        let at = self.last_stamp_ns;
        meta.insert("session".into(), self.session_stamp.clone());
        meta.insert("change".into(), change.to_string());
        meta.insert("toml".into(), config_toml.to_owned());
        self.with_segment(|seg, buf| {
            seg.write_config(at, change, config_toml, buf)?;
            seg.write_metadata("config", meta)?;
            seg.attach(
                at,
                &format!("config-{change:03}.toml"),
                "application/toml",
                config_toml,
            )?;
            seg.write_notice(
                at,
                schemas::LOG_INFO,
                &format!("config snapshot {change} ({} bytes)", config_toml.len()),
                buf,
            )
        })?;
        self.config_metadata = flatten_toml(config_toml)?;
        self.config_toml = config_toml.to_owned();
        Ok(())
    }

    /// Writes the held events, closes the open chunk and flushes to the OS now.
    pub fn flush(&mut self) -> Result<(), TelemetryError> {
        self.release_events(u64::MAX)?;
        self.with_segment(|seg, _| seg.flush())
    }

    /// Writes the held events, finishes the current file (summary, footer) and returns every
    /// file of the session.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, TelemetryError> {
        if self.stopped {
            return Err(TelemetryError::Stopped);
        }
        self.release_events(u64::MAX)?;
        if let Some(segment) = self.segment.take() {
            segment.finish()?;
        }
        Ok(std::mem::take(&mut self.paths))
    }
}

#[cfg(test)]
mod tests;
