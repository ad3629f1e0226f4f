//! `--verify`: the RT core ([`CycleCore`], the very code of the daemon's cycle) rebuilt from
//! the first config snapshot and the session metadata, fed every logged cycle's inputs, with
//! the logged commands applied at the boundary they carry; its joint command, x_r and zeta
//! must equal the logged ones bit for bit.

use std::collections::VecDeque;
use std::net::{IpAddr, Ipv4Addr};

use telemetry::{ConfigSnapshot, CycleRecord, Event, EventKind, robot::JOINT_NAMES};

use super::ReplayError;
use super::measurement::{measurement_of, same_bits, sample_of};
use super::source::Session;
use super::summary::{Scan, command_boundary};
use crate::config::{Config, reload};
use crate::rt::core::{CycleCore, CycleInput};
use crate::rt::{RobotFilter, RtCommand, RtSettings};

/// The first difference between the replay and the log.
#[derive(Debug, Clone, PartialEq)]
pub struct Mismatch {
    /// The cycle index (as logged).
    pub cycle: u64,
    /// Cycles verified bit-exact before it.
    pub verified: u64,
    /// What differs, and by how much.
    pub message: String,
}

/// `--verify` refuses a later part of a session (the core's state cannot be rebuilt mid-way).
///
/// # Errors
/// [`ReplayError::Missing`] naming the first part to use instead.
pub(super) fn require_first_part(session: &Session) -> Result<(), ReplayError> {
    match session.part.as_ref().filter(|(_, p)| *p > 0) {
        Some((stamp, part)) => Err(ReplayError::Missing(format!(
            "--verify needs the session from its first part: {} is part {part} of session {stamp}; run it on {} (later parts are followed)",
            session.files[0].display(),
            telemetry::naming::file_name(stamp, 0)
        ))),
        None => Ok(()),
    }
}

/// The verifier of the second pass.
#[derive(Debug)]
pub(super) struct Verifier {
    core: CycleCore,
    commands: VecDeque<Event>,
    configs: VecDeque<ConfigSnapshot>,
    config: Config,
    snapshot_index: usize,
    tx: Box<[u8; 512]>,
    verified: u64,
    last_cycle: Option<u64>,
    mismatch: Option<Mismatch>,
    /// The log's `EventsLost` reports: (cycle, events).
    events_lost: Vec<(u64, u64)>,
}

impl Verifier {
    /// Rebuilds the core as the daemon started it.
    ///
    /// # Errors
    /// [`ReplayError::Missing`]: not the first part, not from cycle 1, no config snapshot, no
    /// session metadata, or a config or metadata entry the daemon would not have started with.
    pub(super) fn new(session: &Session, scan: &Scan) -> Result<Self, ReplayError> {
        require_first_part(session)?;
        let given = session.files[0].display().to_string();
        let first = scan
            .first
            .ok_or_else(|| ReplayError::Missing(format!("{given}: no cycle record to verify")))?;
        if first.cycle != 1 {
            return Err(ReplayError::Missing(format!(
                "--verify needs the session from its first cycle, and the first cycle in {given} is {}",
                first.cycle
            )));
        }
        let mut configs: VecDeque<ConfigSnapshot> = scan.configs.iter().cloned().collect();
        let initial = configs.pop_front().ok_or_else(|| {
            ReplayError::Missing(format!("{given}: no /lwr/config snapshot in the log"))
        })?;
        let config =
            Config::from_logged_toml(&initial.toml, "the log's first /lwr/config snapshot")
                .map_err(|e| ReplayError::Missing(e.to_string()))?;
        let info = scan.session_info.as_ref().ok_or_else(|| {
            ReplayError::Missing(format!(
                "{given}: no `{}` metadata record (KRL convention, sensor calibration), so the session cannot be rebuilt",
                telemetry::SESSION_METADATA
            ))
        })?;
        let (krl, calibration) = crate::session_info::from_map(info)
            .map_err(|e| ReplayError::Missing(format!("{given}: {e}")))?;
        let settings = RtSettings {
            config: config.clone(),
            robot: RobotFilter {
                ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
                port: None,
            },
            krl,
            calibration,
        };
        let core = CycleCore::new(settings)
            .map_err(|e| ReplayError::Missing(format!("rebuilding the RT core: {e}")))?;
        Ok(Self {
            core,
            commands: scan.commands.iter().copied().collect(),
            configs,
            config,
            snapshot_index: 1,
            tx: Box::new([0; 512]),
            verified: 0,
            last_cycle: None,
            mismatch: None,
            events_lost: scan.summary.events_lost.clone(),
        })
    }

    fn fail(&mut self, cycle: u64, message: String) {
        // Events the RT thread lost are not in the log: one of them may be a command the
        // replay needed. Then the difference is no mismatch of the code, and says so.
        let message = match self.events_lost.first() {
            Some(&(reported, _)) => {
                let n: u64 = self.events_lost.iter().map(|(_, n)| n).sum();
                format!(
                    "cannot verify cycle {cycle} and after: the RT thread lost {n} events before the logger (the first report at cycle {reported}; its event channel was full), and a lost command (a reload, a tare, a clear-fault, a motion input) cannot be applied by the replay. What differs: {message}"
                )
            }
            None => message,
        };
        self.mismatch = Some(Mismatch {
            cycle,
            verified: self.verified,
            message,
        });
    }

    /// The command a logged event stands for.
    fn command_of(&mut self, ev: &Event) -> Result<RtCommand, String> {
        Ok(match ev.kind {
            EventKind::GainsApplied { after_cycles, .. } => {
                let snapshot = self.configs.pop_front().ok_or_else(|| {
                    format!(
                        "gains were applied after cycle {after_cycles} but the log holds no new /lwr/config snapshot for them"
                    )
                })?;
                self.snapshot_index += 1;
                let name = format!("/lwr/config snapshot {} of the log", self.snapshot_index);
                let new =
                    Config::from_logged_toml(&snapshot.toml, &name).map_err(|e| e.to_string())?;
                let update = reload::plan(&self.config, &new)
                    .map_err(|keys| format!("{name}: {}", reload::refusal_message(&keys)))?;
                if update.is_empty() {
                    return Err(format!(
                        "{name} changes no live key, yet gains were applied after cycle {after_cycles}"
                    ));
                }
                let command = crate::side::update_command(&update, &new);
                self.config = new;
                command
            }
            EventKind::TareRequested { samples, .. } => RtCommand::Tare { samples },
            EventKind::ClearFaultRequested { .. } => RtCommand::ClearFault,
            EventKind::ShutdownRequested { .. } => RtCommand::Shutdown,
            EventKind::CalibrationMismatch { running, found, .. } => {
                RtCommand::CalibrationMismatch { running, found }
            }
            EventKind::ArrivalRate {
                mean_period_s,
                announced_s,
                ..
            } => RtCommand::ArrivalRate {
                mean_period_s,
                announced_s,
            },
            EventKind::MotionInput(input) => RtCommand::Motion(input),
            other => return Err(format!("not a command event: {other}")),
        })
    }

    /// Applies the commands logged at the current boundary.
    fn apply_commands(&mut self, cycle: u64) -> Result<(), String> {
        let processed = self.core.cycles_processed();
        while let Some(ev) = self.commands.front().copied() {
            let Some(boundary) = command_boundary(&ev.kind) else {
                self.commands.pop_front();
                continue;
            };
            if boundary > processed {
                break;
            }
            self.commands.pop_front();
            if boundary < processed {
                return Err(format!(
                    "the logged `{}` comes after cycles logged past its boundary ({boundary} cycles, replay at {processed} before cycle {cycle})",
                    ev.kind
                ));
            }
            let command = self.command_of(&ev)?;
            let _ = self.core.apply(command);
        }
        Ok(())
    }

    /// Feeds one logged cycle; after a mismatch, does nothing.
    pub(super) fn step(&mut self, rec: &CycleRecord) {
        if self.mismatch.is_some() {
            return;
        }
        let expected = self.last_cycle.map_or(1, |c| c + 1);
        if rec.cycle != expected {
            let message = if rec.cycle > expected {
                format!(
                    "cycle records {expected}..{} are missing from the log (dropped or cut), so the replay cannot follow past cycle {}",
                    rec.cycle - 1,
                    expected - 1
                )
            } else {
                format!("cycle {} logged after cycle {}", rec.cycle, expected - 1)
            };
            self.fail(rec.cycle, message);
            return;
        }
        self.last_cycle = Some(rec.cycle);
        if let Err(message) = self.apply_commands(rec.cycle) {
            self.fail(rec.cycle, message);
            return;
        }
        let msr = match measurement_of(&rec.fri) {
            Ok(m) => m,
            Err(e) => {
                self.fail(rec.cycle, format!("cycle {}: logged {e}", rec.cycle));
                return;
            }
        };
        let input = CycleInput {
            msr: &msr,
            sample: sample_of(rec),
            sensor_lost_total: u64::from(rec.sensor.lost_total),
            rx_ns: rec.stamp_ns,
        };
        // The events the core raises are in the log already; only the outputs are compared.
        let outcome = self.core.step(&input, &mut self.tx[..]);
        if !outcome.recorded {
            self.fail(
                rec.cycle,
                format!(
                    "cycle {}: the replayed session takes the logged measurement (sendSeqCount {}) as stale",
                    rec.cycle, rec.fri.send_seq
                ),
            );
            return;
        }
        let replayed = *self.core.record();
        if replayed.cycle != rec.cycle || !same_bits(&replayed.fri, &rec.fri) {
            self.fail(
                rec.cycle,
                format!(
                    "cycle {}: the replay could not rebuild the logged inputs (replayed cycle index {})",
                    rec.cycle, replayed.cycle
                ),
            );
            return;
        }
        let (r, l) = (&replayed.output, &rec.output);
        let checks: [(&str, &[f64], &[f64]); 3] = [
            (
                "joint command",
                &r.joint_position_command,
                &l.joint_position_command,
            ),
            ("x_r", &r.x_r, &l.x_r),
            ("zeta", &r.zeta, &l.zeta),
        ];
        for (what, replayed, logged) in checks {
            if let Some(i) = first_difference(replayed, logged) {
                let (a, b) = (replayed[i], logged[i]);
                let element = if what == "joint command" {
                    format!("joint {} ({})", i + 1, JOINT_NAMES[i])
                } else {
                    format!("{what}[{i}]")
                };
                self.fail(
                    rec.cycle,
                    format!(
                        "cycle {}: {what} differs at {element}: replayed {a:e}, logged {b:e}, difference {:e} (replayed - logged)",
                        rec.cycle,
                        a - b
                    ),
                );
                return;
            }
        }
        self.verified += 1;
    }

    /// The outcome: cycles verified, or the first mismatch.
    pub(super) fn finish(self) -> Result<u64, Mismatch> {
        match self.mismatch {
            Some(m) => Err(m),
            None => Ok(self.verified),
        }
    }
}

fn first_difference(a: &[f64], b: &[f64]) -> Option<usize> {
    a.iter()
        .zip(b)
        .position(|(x, y)| x.to_bits() != y.to_bits())
}

/// The result line.
pub(super) fn render(result: &Result<u64, Mismatch>) -> String {
    match result {
        Ok(n) => format!("verified {n} cycles bit-exact (joint command, x_r, zeta)"),
        Err(m) => format!(
            "verify FAILED at cycle {} ({} cycles bit-exact before it): {}",
            m.cycle, m.verified, m.message
        ),
    }
}
