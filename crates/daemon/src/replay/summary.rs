//! The first pass: what is in the log (summary), plus what the second pass needs ahead of the
//! cycles (config snapshots, session metadata, command events).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use telemetry::{ConfigSnapshot, CycleRecord, Event, EventKind, LogItem, SESSION_METADATA};

use super::ReplayError;
use super::source::{FileReport, Session, for_each_item};
use crate::progress::Progress;
use crate::rt::RtState;
use crate::side::status::fault_name;

/// Entries of a list shown before "... and N more".
const LIST_MAX: usize = 8;

/// What the log holds.
#[derive(Debug, Clone, Default)]
pub struct Summary {
    /// How each file was read.
    pub files: Vec<FileReport>,
    /// Cycle records read.
    pub cycles: u64,
    /// First and last cycle index.
    pub cycle_range: Option<(u64, u64)>,
    /// Cycle indices missing between the first and the last (dropped records).
    pub missing_cycles: u64,
    /// Records in command mode (status bit 0).
    pub command_cycles: u64,
    /// Receive stamps of the first and the last record, epoch ns.
    pub first_stamp_ns: u64,
    /// See `first_stamp_ns`.
    pub last_stamp_ns: u64,
    /// KRC time (`intf.timestamp`) of the first and the last record, s.
    pub krc_time_s: (f64, f64),
    /// Sample time of the first record, s.
    pub sample_time_s: f64,
    /// `(cycle, fault bits)` of every fault that latched, from the `Fault` events (every
    /// occurrence, also one that re-latches in the cycle after a clear); from the records'
    /// fault flags when the log holds no `Fault` event.
    pub faults: Vec<(u64, u32)>,
    /// `(cycle, fault bits)` where a fault was cleared.
    pub faults_cleared: Vec<(u64, u32)>,
    /// `(cycle, from, to)` of the FRI state (`intf.state`).
    pub fri_changes: Vec<(u64, u16, u16)>,
    /// `(cycle, from, to)` of the controller state.
    pub state_changes: Vec<(u64, u8, u8)>,
    /// Reloads accepted and refused (`Reload` events).
    pub reloads: (u64, u64),
    /// `(after_cycles, ramp_cycles)` of each gain change.
    pub gains_applied: Vec<(u64, u32)>,
    /// `after_cycles` of each tare requested, and tares done.
    pub tares: (Vec<u64>, u64),
    /// Clear-fault and shutdown requests, `after_cycles`.
    pub clear_faults: Vec<u64>,
    /// See `clear_faults`.
    pub shutdowns: Vec<u64>,
    /// Latency percentiles of `timing.receive_to_send_ns`: p50, p99, p99.9, max, ns.
    pub latency_ns: Option<[u32; 4]>,
    /// Deadline misses at the last record (cumulative).
    pub deadline_misses: u32,
    /// Records the RT thread could not hand to the logger (`timing.log_drops`, largest).
    pub log_drops: u64,
    /// Records lost according to `RecordsLost` events.
    pub records_lost: u64,
    /// `EventsLost` reports: (cycle, events lost since the previous report).
    pub events_lost: Vec<(u64, u64)>,
    /// Sensor records lost (sequence gaps) at the last record.
    pub sensor_lost: u32,
    /// Cycles without a new sensor record.
    pub sensor_stale_cycles: u64,
    /// New config snapshots (the first and each changed text).
    pub config_snapshots: usize,
    /// Distinct config texts among them (two texts that alternate are 2, however often).
    pub config_distinct: usize,
    /// `(cycle, gap ns)` where a record's receive stamp is more than
    /// [`GAP_SAMPLE_TIMES`] sample times after the one before (a stall, a silent robot).
    pub stamp_gaps: Vec<(u64, u64)>,
    /// Sample times inside those gaps without a record (each gap's length in sample times,
    /// less one).
    pub gap_cycles: u64,
    /// `(cycle, gap ms, cycles missed)` of every `Stall` event.
    pub stalls: Vec<(u64, u64, u32)>,
    /// Steps of the wall clock (`ClockStepped` events), s.
    pub clock_steps: Vec<f64>,
    /// Motion inputs: plans by source (move, trajectory), their waypoints, stops, streamed
    /// samples applied; plans finished, refused, ended by a fault.
    pub motion: super::motion_tally::MotionTally,
}

/// A gap between two records' receive stamps longer than this many sample times is listed
/// (the KRC sends one measurement per sample time; single losses stay below it).
pub(crate) const GAP_SAMPLE_TIMES: f64 = 3.0;

/// The first pass's findings.
#[derive(Debug, Clone, Default)]
pub(super) struct Scan {
    /// The summary.
    pub(super) summary: Summary,
    /// `timing.receive_to_send_ns` of every cycle, in order.
    pub(super) latencies_ns: Vec<u32>,
    /// The config snapshots whose text differs from the one before, in order.
    pub(super) configs: Vec<ConfigSnapshot>,
    /// Hashes of the distinct config texts seen.
    config_hashes: std::collections::HashSet<u64>,
    /// The first [`SESSION_METADATA`] record.
    pub(super) session_info: Option<BTreeMap<String, String>>,
    /// Command events (gains applied, tare, clear-fault, shutdown), in log order.
    pub(super) commands: Vec<Event>,
    /// The first cycle record.
    pub(super) first: Option<CycleRecord>,
    /// `(cycle, fault bits)` where the records' fault flags turn to a new non-zero value (a
    /// fault re-latched within a cycle of its clear does not show here).
    record_faults: Vec<(u64, u32)>,
}

/// Occurrences of one fault kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultTally {
    /// The fault bits.
    pub flags: u32,
    /// How many times it latched.
    pub count: u64,
    /// Cycle of the first occurrence.
    pub first_cycle: u64,
    /// Cycle of the last occurrence.
    pub last_cycle: u64,
}

/// Reads the session once.
///
/// # Errors
/// A file cannot be opened, or nothing at all is readable.
pub(super) fn scan(session: &Session, bar: &mut Progress) -> Result<Scan, ReplayError> {
    let mut scan = Scan::default();
    let mut last: Option<CycleRecord> = None;
    let files = for_each_item(session, bar, |item| {
        match item {
            LogItem::Cycle(rec) => {
                scan.cycle(&rec, last.as_ref());
                last = Some(rec);
            }
            LogItem::Event(ev) => scan.event(ev),
            LogItem::Config(c) => scan.config(c),
            LogItem::Metadata(m) if m.name == SESSION_METADATA => {
                scan.session_info.get_or_insert(m.entries);
            }
            LogItem::Metadata(_) | LogItem::FlightRecorder(_) => {}
        }
        Ok(())
    })?;
    let messages: u64 = files.iter().map(|f| f.recovery.messages).sum();
    if messages == 0 {
        let f = &files[0];
        let why = f
            .decode_error
            .clone()
            .or_else(|| f.recovery.stopped_by.clone())
            .unwrap_or_else(|| "no messages".into());
        return Err(ReplayError::Input {
            path: f.path.display().to_string(),
            reason: format!(
                "nothing readable in {} bytes ({why})",
                f.recovery.file_bytes
            ),
        });
    }
    scan.settle_faults();
    let s = &mut scan.summary;
    s.files = files;
    s.config_snapshots = scan.configs.len();
    s.config_distinct = scan.config_hashes.len();
    if let Some(l) = last {
        s.last_stamp_ns = l.stamp_ns;
        s.krc_time_s.1 = f64::from(l.fri.timestamp);
        s.deadline_misses = l.timing.deadline_misses;
        s.sensor_lost = l.sensor.lost_total;
    }
    s.latency_ns = percentiles(&scan.latencies_ns);
    Ok(scan)
}

impl Scan {
    /// A config snapshot: kept when its text differs from the one before (a change), and
    /// counted by its content.
    fn config(&mut self, c: ConfigSnapshot) {
        use std::hash::{Hash as _, Hasher as _};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        c.toml.hash(&mut h);
        self.config_hashes.insert(h.finish());
        if self.configs.last().is_none_or(|l| l.toml != c.toml) {
            self.configs.push(c);
        }
    }

    /// The records' fault transitions stand in when the log has no `Fault` event.
    fn settle_faults(&mut self) {
        if self.summary.faults.is_empty() {
            self.summary.faults = std::mem::take(&mut self.record_faults);
        }
    }

    fn cycle(&mut self, rec: &CycleRecord, last: Option<&CycleRecord>) {
        let s = &mut self.summary;
        s.cycles += 1;
        self.latencies_ns.push(rec.timing.receive_to_send_ns);
        s.log_drops = s.log_drops.max(rec.timing.log_drops);
        s.command_cycles += u64::from(rec.output.status_flags & 1);
        s.sensor_stale_cycles += u64::from(rec.sensor.fresh == 0);
        let Some(last) = last else {
            s.cycle_range = Some((rec.cycle, rec.cycle));
            s.first_stamp_ns = rec.stamp_ns;
            s.sample_time_s = rec.sample_time_s;
            s.krc_time_s = (f64::from(rec.fri.timestamp), f64::from(rec.fri.timestamp));
            self.first = Some(*rec);
            if rec.output.fault_flags != 0 {
                self.record_faults.push((rec.cycle, rec.output.fault_flags));
            }
            return;
        };
        if let Some((a, b)) = s.cycle_range {
            s.cycle_range = Some((a.min(rec.cycle), b.max(rec.cycle)));
        }
        s.missing_cycles += rec.cycle.saturating_sub(last.cycle + 1);
        let gap_ns = rec.stamp_ns.saturating_sub(last.stamp_ns);
        let gap_s = gap_ns as f64 * 1e-9;
        if s.sample_time_s > 0.0 && gap_s > GAP_SAMPLE_TIMES * s.sample_time_s {
            s.stamp_gaps.push((rec.cycle, gap_ns));
            s.gap_cycles += ((gap_s / s.sample_time_s).round() as u64).saturating_sub(1);
        }
        let (from, to) = (last.output.fault_flags, rec.output.fault_flags);
        if from != to {
            if to != 0 {
                self.record_faults.push((rec.cycle, to));
            } else {
                s.faults_cleared.push((rec.cycle, from));
            }
        }
        if last.fri.state != rec.fri.state {
            s.fri_changes
                .push((rec.cycle, last.fri.state, rec.fri.state));
        }
        if last.output.state != rec.output.state {
            s.state_changes
                .push((rec.cycle, last.output.state, rec.output.state));
        }
    }

    fn event(&mut self, ev: Event) {
        let s = &mut self.summary;
        match ev.kind {
            EventKind::Reload { accepted: true } => s.reloads.0 += 1,
            EventKind::Reload { accepted: false } => s.reloads.1 += 1,
            EventKind::Tare { .. } => s.tares.1 += 1,
            EventKind::Fault { flags } => s.faults.push((ev.cycle, flags)),
            EventKind::RecordsLost { lost, .. } => s.records_lost += lost,
            EventKind::EventsLost { lost, .. } => s.events_lost.push((ev.cycle, lost)),
            EventKind::GainsApplied {
                after_cycles,
                ramp_cycles,
            } => s.gains_applied.push((after_cycles, ramp_cycles)),
            EventKind::TareRequested { after_cycles, .. } => s.tares.0.push(after_cycles),
            EventKind::ClearFaultRequested { after_cycles } => s.clear_faults.push(after_cycles),
            EventKind::ShutdownRequested { after_cycles } => s.shutdowns.push(after_cycles),
            // A command for replay; the fault it latched is in the records.
            EventKind::CalibrationMismatch { .. } | EventKind::ArrivalRate { .. } => {}
            EventKind::Stall {
                gap_ms,
                missed_cycles,
            } => s.stalls.push((ev.cycle, gap_ms, missed_cycles)),
            EventKind::ClockStepped { step_s } => s.clock_steps.push(step_s),
            EventKind::MotionInput(m) => s.motion.input(&m),
            EventKind::Motion { change, .. } => s.motion.change(change),
            _ => return,
        }
        if command_boundary(&ev.kind).is_some() {
            self.commands.push(ev);
        }
    }
}

/// The boundary (`after_cycles`) of a command event, `None` for other events.
pub(super) fn command_boundary(kind: &EventKind) -> Option<u64> {
    match *kind {
        EventKind::GainsApplied { after_cycles, .. }
        | EventKind::TareRequested { after_cycles, .. }
        | EventKind::ClearFaultRequested { after_cycles }
        | EventKind::ShutdownRequested { after_cycles }
        | EventKind::CalibrationMismatch { after_cycles, .. }
        | EventKind::ArrivalRate { after_cycles, .. } => Some(after_cycles),
        EventKind::MotionInput(m) => Some(m.after_cycles),
        _ => None,
    }
}

/// p50, p99, p99.9 and max (nearest rank).
fn percentiles(values: &[u32]) -> Option<[u32; 4]> {
    if values.is_empty() {
        return None;
    }
    let mut sorted = values.to_vec();
    sorted.sort_unstable();
    let rank = |p: f64| {
        let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        sorted[i - 1]
    };
    Some([rank(0.5), rank(0.99), rank(0.999), sorted[sorted.len() - 1]])
}

fn rt_state_name(code: u8) -> String {
    RtState::from_code(u64::from(code)).name().to_owned()
}

/// `a; b; c ... and N more`.
fn list(items: impl ExactSizeIterator<Item = String>) -> String {
    let n = items.len();
    if n == 0 {
        return "none".into();
    }
    let mut text: Vec<String> = items.take(LIST_MAX).collect();
    if n > LIST_MAX {
        text.push(format!("... and {} more", n - LIST_MAX));
    }
    text.join("; ")
}

fn name(path: &std::path::Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into(),
    )
}

impl Summary {
    /// Every fault kind with its count and first and last cycle, in order of first
    /// occurrence.
    pub fn fault_tallies(&self) -> Vec<FaultTally> {
        let mut tallies: Vec<FaultTally> = Vec::new();
        for &(cycle, flags) in &self.faults {
            match tallies.iter_mut().find(|t| t.flags == flags) {
                Some(t) => {
                    t.count += 1;
                    t.first_cycle = t.first_cycle.min(cycle);
                    t.last_cycle = t.last_cycle.max(cycle);
                }
                None => tallies.push(FaultTally {
                    flags,
                    count: 1,
                    first_cycle: cycle,
                    last_cycle: cycle,
                }),
            }
        }
        tallies
    }

    /// True when every file ended with its footer.
    pub fn complete(&self) -> bool {
        self.files
            .iter()
            .all(|f| f.recovery.complete && f.decode_error.is_none())
    }

    /// Text for the terminal.
    pub fn render(&self, session: &Session) -> String {
        let mut o = String::new();
        let later = self.files.len().saturating_sub(1);
        let _ = write!(o, "files:            {}", self.files.len());
        match &session.part {
            Some((stamp, part)) if later > 0 => {
                let _ = writeln!(
                    o,
                    " (part {part} of session {stamp} and {later} later part(s) of it in the same folder, followed)"
                );
            }
            Some((stamp, part)) => {
                let _ = writeln!(o, " (part {part} of session {stamp}; no later part found)");
            }
            None => o.push_str(" (name outside the session scheme: read alone)\n"),
        }
        for f in &self.files {
            let r = &f.recovery;
            let range = r
                .cycle_range
                .map_or("no cycle".into(), |(a, b)| format!("cycles {a}..{b}"));
            if r.complete && f.decode_error.is_none() {
                let _ = writeln!(
                    o,
                    "  {}: complete, {} bytes, {} records, {range}",
                    name(&f.path),
                    r.file_bytes,
                    r.cycles
                );
                continue;
            }
            let pct = 100.0 * r.readable_bytes as f64 / r.file_bytes.max(1) as f64;
            let _ = writeln!(
                o,
                "  {}: TRUNCATED: recovered {} of {} bytes ({pct:.1} %), {} records, {range}; lost {} bytes",
                name(&f.path),
                r.readable_bytes,
                r.file_bytes,
                r.cycles,
                r.lost_bytes()
            );
            if let Some(why) = f.decode_error.as_ref().or(r.stopped_by.as_ref()) {
                let _ = writeln!(o, "    stopped: {why}");
            }
        }
        let duration = self.last_stamp_ns.saturating_sub(self.first_stamp_ns) as f64 / 1e9;
        let (k0, k1) = self.krc_time_s;
        let _ = writeln!(
            o,
            "duration:         {:.3} s of KRC time ({k0:.3} .. {k1:.3} s), {duration:.3} s of receive stamps",
            k1 - k0
        );
        let (first, last) = self.cycle_range.unwrap_or((0, 0));
        let _ = writeln!(
            o,
            "cycles:           {} (first {first}, last {last}), {} in command mode, {} missing",
            self.cycles, self.command_cycles, self.missing_cycles
        );
        let _ = writeln!(o, "sample time:      {} s", self.sample_time_s);
        if let Some(&(cycle, longest)) = self.stamp_gaps.iter().max_by_key(|(_, g)| *g) {
            let _ = writeln!(
                o,
                "gaps:             {} longer than {GAP_SAMPLE_TIMES} sample times between records ({} sample times without a record; longest {:.3} s, before cycle {cycle})",
                self.stamp_gaps.len(),
                self.gap_cycles,
                longest as f64 * 1e-9
            );
        }
        if !self.stalls.is_empty() {
            let stalls = self.stalls.iter().map(|(c, ms, missed)| {
                format!("{ms} ms ({missed} cycles unanswered) before cycle {c}")
            });
            let _ = writeln!(o, "RT stalls:        {}", list(stalls));
        }
        if !self.clock_steps.is_empty() {
            let steps = self.clock_steps.iter().map(|s| format!("{s:+.3} s"));
            let _ = writeln!(
                o,
                "wall clock steps: {} (log stamps count on regardless)",
                list(steps)
            );
        }
        let m = &self.motion;
        if !m.is_empty() {
            let _ = writeln!(
                o,
                "motion:           {} moves, {} trajectories ({} waypoints in all), {} stops, {} streamed samples; {} reached their target, {} refused, {} ended by a fault",
                m.moves,
                m.trajectories,
                m.waypoints,
                m.stops,
                m.samples,
                m.finished,
                m.refused,
                m.faulted
            );
        }
        let tallies = self.fault_tallies();
        let faults = tallies.iter().map(|t| {
            let kind = fault_name(u64::from(t.flags));
            if t.count == 1 {
                format!("{kind} at cycle {}", t.first_cycle)
            } else {
                format!(
                    "{kind} {} times (first at cycle {}, last at cycle {})",
                    t.count, t.first_cycle, t.last_cycle
                )
            }
        });
        let _ = writeln!(o, "faults:           {}", list(faults));
        if !self.faults_cleared.is_empty() {
            let cleared = self
                .faults_cleared
                .iter()
                .map(|(c, f)| format!("{} at cycle {c}", fault_name(u64::from(*f))));
            let _ = writeln!(o, "faults cleared:   {}", list(cleared));
        }
        let fri = self.fri_changes.iter().map(|(c, a, b)| {
            format!(
                "{} -> {} at cycle {c}",
                fri::FriState::wire_name(*a),
                fri::FriState::wire_name(*b)
            )
        });
        let _ = writeln!(o, "FRI mode changes: {}", list(fri));
        let states = self.state_changes.iter().map(|(c, a, b)| {
            format!(
                "{} -> {} at cycle {c}",
                rt_state_name(*a),
                rt_state_name(*b)
            )
        });
        let _ = writeln!(o, "state changes:    {}", list(states));
        let gains = self
            .gains_applied
            .iter()
            .map(|(a, r)| format!("gains applied after cycle {a} (ramp {r} cycles)"));
        let _ = writeln!(
            o,
            "reloads:          {} accepted, {} refused; {}",
            self.reloads.0,
            self.reloads.1,
            list(gains)
        );
        let tares = self
            .tares
            .0
            .iter()
            .map(|a| format!("requested after cycle {a}"));
        let _ = writeln!(
            o,
            "tares:            {} done; {}",
            self.tares.1,
            list(tares)
        );
        let requests = self
            .clear_faults
            .iter()
            .map(|a| format!("clear-fault after cycle {a}"))
            .chain(
                self.shutdowns
                    .iter()
                    .map(|a| format!("shutdown after cycle {a}")),
            )
            .collect::<Vec<_>>();
        let _ = writeln!(o, "requests:         {}", list(requests.into_iter()));
        match self.latency_ns {
            Some([p50, p99, p999, max]) => {
                let us = |v: u32| f64::from(v) / 1000.0;
                let _ = writeln!(
                    o,
                    "latency:          receive to send p50 {:.1} us, p99 {:.1} us, p99.9 {:.1} us, max {:.1} us",
                    us(p50),
                    us(p99),
                    us(p999),
                    us(max)
                );
            }
            None => o.push_str("latency:          no cycle\n"),
        }
        let _ = writeln!(o, "deadline misses:  {}", self.deadline_misses);
        let _ = writeln!(
            o,
            "log drops:        {} (RecordsLost events: {} records)",
            self.log_drops, self.records_lost
        );
        if let Some((cycle, _)) = self.events_lost.first() {
            let n: u64 = self.events_lost.iter().map(|(_, n)| n).sum();
            let _ = writeln!(
                o,
                "events lost:      {n} before the logger (first reported at cycle {cycle}): a command among them cannot be replayed"
            );
        }
        let _ = writeln!(
            o,
            "sensor:           {} records lost, {} cycles without a new record",
            self.sensor_lost, self.sensor_stale_cycles
        );
        let _ = writeln!(
            o,
            "config snapshots: {} distinct, {} changes",
            self.config_distinct,
            self.config_snapshots.saturating_sub(1)
        );
        o
    }
}

#[cfg(test)]
#[path = "summary_tests.rs"]
mod tests;
