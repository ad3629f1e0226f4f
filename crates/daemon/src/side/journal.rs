//! The RT thread's events as diagnostics, with the priority an operator filters by
//! (`journalctl -u dq-admittance -p warning` lists faults and lost records and nothing
//! routine) and the fields a query selects by (`CYCLE`, `FAULT_KIND`, `STATE`).

use control::safety::FaultKind;
use telemetry::{Event, EventKind};

use super::status::fault_names;
use crate::rt::RtState;

/// A fallback within this long after a stall of the RT thread is named as its consequence, ns.
const STALL_EXPLAINS_FALLBACK_NS: u64 = 10_000_000_000;

/// What the events said that status shows beside the RT counters: foreign senders by
/// address, the last stall, the wall clock's steps.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct EventNotes {
    /// Foreign FRI senders, `(address, datagrams at the last report)`, in order of appearance.
    pub foreign_senders: Vec<(String, u64)>,
    /// The last stall: `(cycle, gap ms, cycles missed, session-clock stamp ns)`.
    pub last_stall: Option<(u64, u64, u32, u64)>,
    /// Steps of the wall clock seen, and the last one, s.
    pub clock_steps: (u64, Option<f64>),
}

/// A stall at least this long is a journal warning (shorter ones are info), ms.
const STALL_WARN_MS: u64 = 100;

/// Foreign senders listed in [`EventNotes`] (the RT thread tracks 8).
const FOREIGN_LISTED: usize = 8;

/// The latched fault as the RT thread published it: bits, joint (0-based), value, limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FaultDetail {
    pub(super) bits: u32,
    pub(super) joint: Option<u64>,
    pub(super) value: f64,
    pub(super) limit: f64,
}

impl FaultDetail {
    /// From the monitor's fault fields (`None`: no fault latched).
    pub(super) fn of(s: &crate::rt::MonitorSnapshot) -> Option<Self> {
        use crate::rt::monitor::f64_of;
        (s.fault_bits != 0).then(|| Self {
            bits: u32::try_from(s.fault_bits).unwrap_or(u32::MAX),
            joint: s.fault_joint.checked_sub(1),
            value: f64_of(s.fault_value),
            limit: f64_of(s.fault_limit),
        })
    }

    /// `, joint 3, value 199.94, limit 0.8` (the parts that are known).
    fn text(&self) -> String {
        let mut t = String::new();
        if let Some(j) = self.joint {
            t.push_str(&format!(", joint {j}"));
        }
        if self.value.is_finite() {
            t.push_str(&format!(", value {}", self.value));
        }
        if self.limit.is_finite() {
            t.push_str(&format!(", limit {}", self.limit));
        }
        t
    }
}

/// Says the RT thread's events on the journal and keeps [`EventNotes`].
#[derive(Debug, Default)]
pub(super) struct Journal {
    pub(super) notes: EventNotes,
    /// The fault latched now, as last published (a `Fault` event names its joint and values
    /// from it when the bits agree).
    pub(super) fault: Option<FaultDetail>,
}

impl Journal {
    /// Says `ev` on the journal (or the terminal); events that are routine for every cycle of
    /// a session's life (quality changes, tare requests, gain ramps) are left to the log.
    pub(super) fn event(&mut self, ev: &Event) {
        match ev.kind {
            EventKind::Fault { flags } => self.fault(ev, flags),
            EventKind::Stall {
                gap_ms,
                missed_cycles,
            } => {
                self.notes.last_stall = Some((ev.cycle, gap_ms, missed_cycles, ev.stamp_ns));
                // Short gaps are a loaded machine without real-time settings more often than
                // a fault: said, counted and logged, but a warning only from STALL_WARN_MS.
                if gap_ms >= STALL_WARN_MS {
                    tracing::warn!(
                        cycle = ev.cycle,
                        gap_ms,
                        missed_cycles,
                        "RT thread stalled for {gap_ms} ms before cycle {}: {missed_cycles} cycles went unanswered (the KRC may fall back out of command mode)",
                        ev.cycle
                    );
                } else {
                    tracing::info!(
                        cycle = ev.cycle,
                        gap_ms,
                        missed_cycles,
                        "RT thread stalled for {gap_ms} ms before cycle {}: {missed_cycles} cycles went unanswered",
                        ev.cycle
                    );
                }
            }
            EventKind::ForeignSender {
                ip: [a, b, c, d],
                port,
                datagrams,
            } => {
                let address = format!("{a}.{b}.{c}.{d}:{port}");
                tracing::warn!(
                    datagrams,
                    "FRI datagrams from {address}, which is not the session's KRC: {datagrams} so far, ignored (network.robot_address names the KRC; with an IP alone the session takes the first port that sent a measurement)"
                );
                let listed = &mut self.notes.foreign_senders;
                if let Some(i) = listed.iter().position(|(a, _)| *a == address) {
                    listed[i].1 = datagrams;
                } else if listed.len() < FOREIGN_LISTED {
                    listed.push((address, datagrams));
                }
            }
            EventKind::ArrivalRate {
                mean_period_s,
                announced_s,
                ..
            } => tracing::error!(
                cycle = ev.cycle,
                "measurements arrive every {:.3} ms on average but announce a sample time of {:.3} ms: every limit per second assumes one cycle per sample time",
                mean_period_s * 1e3,
                announced_s * 1e3
            ),
            _ => event(ev),
        }
    }

    fn fault(&self, ev: &Event, flags: u32) {
        let cycle = ev.cycle;
        let detail = self
            .fault
            .filter(|f| f.bits == flags)
            .map(|f| f.text())
            .unwrap_or_default();
        let kind = fault_names(u64::from(flags));
        let after_stall = self
            .notes
            .last_stall
            .filter(|s| ev.stamp_ns.saturating_sub(s.3) <= STALL_EXPLAINS_FALLBACK_NS);
        match after_stall {
            Some((at, gap_ms, missed, _)) if flags & FaultKind::Fallback.bit() != 0 => {
                tracing::error!(
                    cycle,
                    fault_kind = kind.as_str(),
                    "FAULT {kind} at cycle {cycle}{detail}: the KRC fell back out of command mode after the RT thread stalled for {gap_ms} ms before cycle {at} ({missed} cycles unanswered); holding; `dq-admittance clear-fault` to resume"
                );
            }
            _ => tracing::error!(
                cycle,
                fault_kind = kind.as_str(),
                "FAULT {kind} at cycle {cycle}{detail}: holding; `dq-admittance clear-fault` to resume"
            ),
        }
    }
}

/// Says `ev` on the journal: the events whose line needs nothing remembered.
fn event(ev: &Event) {
    let cycle = ev.cycle;
    match ev.kind {
        EventKind::FaultCleared { flags } => {
            let kind = fault_names(u64::from(flags));
            tracing::info!(
                notice = true,
                cycle,
                fault_kind = kind.as_str(),
                "fault {kind} cleared at cycle {cycle}"
            );
        }
        EventKind::ControllerStateChanged { from, to } => {
            let (from, to) = (state_name(from), state_name(to));
            tracing::info!(
                notice = true,
                cycle,
                state = to,
                "controller {from} -> {to} at cycle {cycle}"
            );
        }
        EventKind::RecordsLost { lost, total } => tracing::warn!(
            cycle,
            lost,
            total,
            "the log lost {lost} cycle records before cycle {cycle} ({total} in this session)"
        ),
        EventKind::Motion { change, .. } => {
            let text = ev.kind.to_string();
            if matches!(
                change,
                telemetry::motion_change::REFUSED | telemetry::motion_change::FAULTED
            ) {
                tracing::warn!(cycle, "{text} at cycle {cycle}");
            } else {
                tracing::info!(notice = true, cycle, "{text} at cycle {cycle}");
            }
        }
        EventKind::Tare { bias } => tracing::info!(
            notice = true,
            cycle,
            "sensor tared at cycle {cycle}: bias [{:.3}, {:.3}, {:.3}] N, [{:.4}, {:.4}, {:.4}] Nm",
            bias[0],
            bias[1],
            bias[2],
            bias[3],
            bias[4],
            bias[5]
        ),
        _ => {}
    }
}

fn state_name(code: u8) -> &'static str {
    RtState::from_code(u64::from(code)).name()
}
