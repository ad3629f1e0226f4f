//! The JSON report written at exit (`--report FILE`) and the once-a-second status line.

use std::fmt::Write as _;

use fri::{FriQuality, FriState};
use serde::Serialize;

use crate::faults::FaultCounters;
use crate::krc::{KrcCounters, KrcEvent, WindowStats};
use crate::netft_box::NetftCounters;

/// Events kept for the report; later ones are only counted.
pub const MAX_REPORT_EVENTS: usize = 1000;

/// Seconds spent in each state / quality.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct StateTime {
    /// Monitor mode, s.
    pub monitor: f64,
    /// Command mode, s.
    pub command: f64,
}

/// Seconds at each quality level.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct QualityTime {
    /// UNACCEPTABLE, s.
    pub unacceptable: f64,
    /// BAD, s.
    pub bad: f64,
    /// OK, s.
    pub ok: f64,
    /// PERFECT, s.
    pub perfect: f64,
}

impl StateTime {
    /// Adds `dt` to `state`'s bucket.
    pub fn add(&mut self, state: FriState, dt: f64) {
        match state {
            FriState::Command => self.command += dt,
            _ => self.monitor += dt,
        }
    }
}

impl QualityTime {
    /// Adds `dt` to `quality`'s bucket.
    pub fn add(&mut self, quality: FriQuality, dt: f64) {
        match quality {
            FriQuality::Unacceptable => self.unacceptable += dt,
            FriQuality::Bad => self.bad += dt,
            FriQuality::Ok => self.ok += dt,
            FriQuality::Perfect => self.perfect += dt,
        }
    }
}

/// Run parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunInfo {
    /// "lockstep" or "realtime".
    pub mode: &'static str,
    /// FRI sample time, s.
    pub sample_time_s: f64,
    /// Seed.
    pub seed: u64,
    /// Scenario name ("" without one).
    pub scenario: String,
    /// KRC time at the end, s.
    pub duration_s: f64,
    /// Wall-clock run time, s.
    pub wall_time_s: f64,
    /// FRI cycles run.
    pub cycles: u64,
    /// SCHED_FIFO was granted (real-time mode).
    pub realtime_priority: bool,
    /// Real time: cycles started more than one sample time late (rescheduled).
    pub overruns: u64,
    /// Real time: largest lateness of a cycle start, s.
    pub max_lateness_s: f64,
    /// Why the run ended: "duration", "signal", "krl_closed".
    pub end: &'static str,
}

/// FRI statistics at the end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FriSummary {
    /// Counters.
    #[serde(flatten)]
    pub counters: KrcCounters,
    /// Final `intf.state`.
    pub final_state: &'static str,
    /// Final quality.
    pub final_quality: &'static str,
    /// Window statistics of the last measurement.
    pub answer_rate: f64,
    /// Miss rate over the last 100.
    pub miss_rate: f64,
    /// Latency, s.
    pub latency_s: f64,
    /// Jitter, s.
    pub jitter_s: f64,
    /// Absolute miss counter.
    pub miss_counter: u32,
    /// Datagrams from a source other than the remote (dropped).
    pub foreign_datagrams: u64,
}

/// Faults injected.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct FaultSummary {
    /// Measurement link.
    pub fri: FaultCounters,
    /// Answers dropped on arrival.
    pub fri_answers_dropped: u64,
    /// Foreign measurement copies sent.
    pub fri_foreign_sent: u64,
    /// Garbage datagrams sent to the remote.
    pub fri_garbage_sent: u64,
    /// Stray measurement copies re-sent late (`faults.fri_resend`).
    pub fri_resent: u64,
    /// RDT link.
    pub netft: FaultCounters,
    /// Foreign RDT datagrams sent.
    pub netft_foreign_sent: u64,
    /// Garbage datagrams sent to the RDT client.
    pub netft_garbage_sent: u64,
}

/// The arm at the start and at the end.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmSummary {
    /// TCP position at start, base frame, m.
    pub initial_tcp_m: [f64; 3],
    /// TCP position at the end, m.
    pub final_tcp_m: [f64; 3],
    /// Joint positions at the end, rad.
    pub final_joints_rad: [f64; 7],
    /// Contact force at the end, base frame, N.
    pub final_contact_force_n: [f64; 3],
}

/// One event in the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportEvent {
    /// KRC time, s.
    pub t: f64,
    /// "state", "violation" or "closed".
    pub kind: &'static str,
    /// Details.
    pub message: String,
    /// Violation kind (for "violation").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub violation: Option<&'static str>,
    /// The violation ended command mode.
    #[serde(skip_serializing_if = "core::ops::Not::not")]
    pub fallback: bool,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Run parameters.
    pub run: RunInfo,
    /// FRI.
    pub fri: FriSummary,
    /// Time per state.
    pub state_time_s: StateTime,
    /// Time per quality.
    pub quality_time_s: QualityTime,
    /// Violations by kind.
    pub violations: std::collections::BTreeMap<&'static str, u64>,
    /// Events (at most [`MAX_REPORT_EVENTS`]).
    pub events: Vec<ReportEvent>,
    /// Events not kept.
    pub events_dropped: u64,
    /// Faults injected.
    pub faults_injected: FaultSummary,
    /// Net F/T.
    pub netft: NetftCounters,
    /// Real time only: round trip of each answered measurement, from just after the
    /// measurement's `send_to` to the return of the FRI receive thread's `recv_from` with the
    /// answer (both `Instant`, CLOCK_MONOTONIC); measurements without an answer in time are
    /// not counted (they are in `fri.misses`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub round_trip_us: Option<latency::Summary>,
    /// Arm.
    pub arm: ArmSummary,
}

/// Converts a KRC event for the report (and the log line).
pub fn report_event(e: &KrcEvent) -> ReportEvent {
    match *e {
        KrcEvent::StateChanged {
            time_s,
            from,
            to,
            quality,
        } => ReportEvent {
            t: time_s,
            kind: "state",
            message: format!(
                "{} -> {} (quality {})",
                from.name(),
                to.name(),
                quality.name()
            ),
            violation: None,
            fallback: false,
        },
        KrcEvent::Violation {
            time_s,
            violation,
            fallback,
            refused_start,
        } => {
            let what = if fallback {
                "; fallback to monitor mode"
            } else if refused_start {
                "; friStart refused"
            } else {
                ""
            };
            ReportEvent {
                t: time_s,
                kind: "violation",
                message: format!("KRC error: {violation}{what}"),
                violation: Some(violation.kind()),
                fallback,
            }
        }
        KrcEvent::Closed { time_s } => ReportEvent {
            t: time_s,
            kind: "closed",
            message: "friClose".into(),
            violation: None,
            fallback: false,
        },
    }
}

/// One status line: time, state, quality, statistics, counters.
pub fn status_line(
    t: f64,
    state: FriState,
    quality: FriQuality,
    stats: &WindowStats,
    c: &KrcCounters,
    netft: &NetftCounters,
    streaming: bool,
) -> String {
    let mut s = String::with_capacity(200);
    let _ = write!(
        s,
        "t={t:.1}s {} {} msr={} ans={:.1}% lat={:.3}ms jit={:.3}ms miss={} late={} fallbacks={} rdt={} rec={}",
        state.name(),
        quality.name(),
        c.measurements,
        stats.answer_rate * 100.0,
        stats.latency_s * 1e3,
        stats.jitter_s * 1e3,
        stats.miss_counter,
        c.late_answers,
        c.fallbacks,
        if streaming { "on" } else { "off" },
        netft.records,
    );
    s
}
