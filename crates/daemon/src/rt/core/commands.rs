//! Commands from the side thread, applied between cycles: new gains (ramped), tare,
//! clear-fault, shutdown.

use control::Gains;
use fri::Mode;
use telemetry::EventKind;

use super::{CycleCore, EventList, Ramp};
use crate::rt::RtCommand;
use crate::rt::monitor::RtState;

impl CycleCore {
    /// One cycle of a gain ramp. Called once per command-mode cycle whether the controller
    /// runs or a fault hold does, so a ramp always ends `ramp_s` after the reload (a latched
    /// fault does not freeze it half-way).
    pub(super) fn advance_ramp(&mut self) {
        let Some(mut ramp) = self.ramp else { return };
        ramp.done += 1;
        if ramp.done >= ramp.cycles {
            self.gains = ramp.to;
            self.ramp = None;
            return;
        }
        let s = f64::from(ramp.done) / f64::from(ramp.cycles);
        if let Ok(g) = Gains::new(ramp.from.blend(ramp.to.spec(), s)) {
            self.gains = g;
        }
        self.ramp = Some(ramp);
    }

    /// Applies a command from the side thread between two cycles and logs it as an event
    /// (with the cycles processed before it, for replay). Returns the events it raised.
    pub fn apply(&mut self, command: RtCommand) -> EventList {
        let after = self.cycles_processed;
        // A command prepared ahead was made for the state before this one.
        self.prepared = None;
        match command {
            RtCommand::Update {
                gains,
                safety,
                filtering,
                ramp_s,
            } => {
                // Validated by the side thread already; a refusal here keeps the old.
                let _ = self
                    .conditioner
                    .set_filtering(filtering.low_pass_cutoff_hz, filtering.deadband);
                let old = self.gains;
                let cycles = (ramp_s / self.dt())
                    .ceil()
                    .max(1.0)
                    .min(f64::from(u32::MAX)) as u32;
                self.ramp = Some(Ramp {
                    from: *old.spec(),
                    to: gains,
                    cycles,
                    done: 0,
                });
                if self.controller.is_none() {
                    // Not commanding: nothing to blend from.
                    self.gains = gains;
                    self.ramp = None;
                }
                let _ = self.supervisor.set_config(safety);
                self.counters.gain_updates += 1;
                self.event(EventKind::GainsApplied {
                    after_cycles: after,
                    ramp_cycles: cycles,
                });
            }
            RtCommand::Tare { samples } => {
                self.conditioner
                    .request_tare(samples, netft::TareTool::Attached);
                self.event(EventKind::TareRequested {
                    after_cycles: after,
                    samples,
                });
            }
            RtCommand::ClearFault => {
                self.event(EventKind::ClearFaultRequested {
                    after_cycles: after,
                });
                self.clear_fault();
            }
            RtCommand::CalibrationMismatch { running, found } => {
                self.event(EventKind::CalibrationMismatch {
                    after_cycles: after,
                    running,
                    found,
                });
                // The first number that differs is the fault's value (found) and limit (in use).
                let i = usize::from(running[0] == found[0]);
                let fault = control::safety::Fault {
                    kind: control::safety::FaultKind::Calibration,
                    cycle: self.counters.cycle,
                    value: found[i],
                    limit: running[i],
                };
                self.calibration_fault = Some(fault);
                // It replaces a latched fault (the stale sensor of the reboot, typically):
                // it is the one the operator must see, and clear-fault cannot end it.
                if self.supervisor.clear().is_some() {
                    self.counters.fault.bits = 0;
                }
                self.latch(fault);
            }
            RtCommand::ArrivalRate {
                mean_period_s,
                announced_s,
            } => {
                self.event(EventKind::ArrivalRate {
                    after_cycles: after,
                    mean_period_s,
                    announced_s,
                });
                self.latch(control::safety::Fault {
                    kind: control::safety::FaultKind::ArrivalRate,
                    cycle: self.counters.cycle,
                    value: mean_period_s,
                    limit: announced_s,
                });
            }
            RtCommand::Motion(input) => self.apply_motion(input),
            RtCommand::Shutdown => {
                self.event(EventKind::ShutdownRequested {
                    after_cycles: after,
                });
                self.shutting_down = true;
                self.set_state(RtState::Stopping);
                if self.session.mode() == Mode::Monitor {
                    self.stop_requested = true;
                }
            }
        }
        self.take_events()
    }

    /// Ends a ramp at once with its target gains (no controller is running to blend for).
    pub(super) fn finish_ramp(&mut self) {
        if let Some(ramp) = self.ramp.take() {
            self.gains = ramp.to;
        }
    }

    pub(super) fn clear_fault(&mut self) {
        let Some(fault) = self.supervisor.clear() else {
            return;
        };
        self.conditioner.clear_fault();
        self.counters.fault.bits = 0;
        self.event(EventKind::FaultCleared {
            flags: fault.kind.bit(),
        });
        if let Some(calibration) = self.calibration_fault {
            self.latch(calibration);
            return;
        }
        if self.shutting_down {
            return;
        }
        self.hold = None;
        self.start_requested = false;
        if self.session.mode() == Mode::Command {
            // Bumpless: re-seed from the measured pose, keep x_d.
            let measured = self.record.measured_joints();
            self.enter_command_mode(measured);
            self.set_state(RtState::Commanding);
        } else {
            self.set_state(RtState::Monitor);
        }
    }
}
