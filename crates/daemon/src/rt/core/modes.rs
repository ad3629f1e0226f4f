//! Command and monitor mode: entering command mode, one command cycle (supervisor, then
//! controller or hold), the shutdown hold, and latching faults.

use control::safety::{Fault, FaultKind, Hold, PreCheck};
use control::{ControlInput, Controller};
use fri::FriQuality;
use telemetry::EventKind;

use super::{CycleCore, PublishedFault};
use crate::rt::KrlChoice;
use crate::rt::monitor::RtState;

/// Cycles the command stays still before the loop gives up waiting for monitor mode.
const STOP_WAIT_CYCLES: u32 = 400;

impl CycleCore {
    pub(super) fn enter_command_mode(&mut self, q: [f64; 7]) {
        match Controller::new(self.robot, q, self.x_d) {
            Ok(c) => {
                if self.x_d.is_none() {
                    // `desired_pose.source = "start"`: the pose at the first entry stays x_d.
                    self.x_d = Some(c.x_d());
                }
                self.reset_motion(&c.x_d());
                self.controller = Some(c);
            }
            Err(_) => self.controller = None,
        }
        self.last_command = q;
        self.last_qdot = [0.0; 7];
        if self.supervisor.fault().is_some() || self.shutting_down {
            self.hold = Some(Hold::start(q, [0.0; 7], self.hold_deceleration()));
        }
    }

    pub(super) fn hold_deceleration(&self) -> f64 {
        self.supervisor.config().hold_deceleration
    }

    /// One command-mode cycle on the inputs `pre` of cycle `cycle`; returns the joint
    /// command (rad).
    pub(super) fn command_cycle(&mut self, pre: &PreCheck, cycle: u64) -> [f64; 7] {
        let (q, wrench_base) = (pre.q_measured, pre.wrench);
        let dt = self.dt();
        self.counters.command_cycles += 1;
        // Before the fault check: a ramp advances in a hold too, so it never waits on
        // `clear-fault`s (the supervisor's checks do not use the gains).
        self.advance_ramp();
        if self.hold.is_none() && !self.shutting_down {
            if let Some(f) = self.supervisor.check_inputs(cycle, pre) {
                self.on_fault(f);
            } else if self.controller.is_some() {
                let gains = self.gains;
                let input = ControlInput {
                    q_measured: q,
                    wrench_base,
                    dt,
                };
                let desired = self.next_desired(dt);
                let stepped = self.controller.as_mut().map(|c| match &desired {
                    None => c.step(&input, &gains),
                    Some(d) => c.step_moving(&input, d, &gains),
                });
                if let Some(out) = stepped {
                    match self
                        .supervisor
                        .check_command(cycle, &out, &self.last_qdot, dt)
                    {
                        Some(f) => self.on_fault(f),
                        None => {
                            self.commit_command(&out);
                            return out.q_cmd;
                        }
                    }
                }
            } else {
                self.latch(Fault {
                    kind: FaultKind::NonFinite,
                    cycle,
                    value: f64::NAN,
                    limit: f64::NAN,
                });
            }
        }
        // Fault or shutdown: follow the hold.
        let fresh = Hold::start(self.last_command, self.last_qdot, self.hold_deceleration());
        let hold = self.hold.get_or_insert(fresh);
        let next = hold.step(dt);
        let still = hold.is_still();
        self.last_qdot = hold.qdot();
        self.track_step(&next);
        self.last_command = next;
        if self.shutting_down {
            self.still_cycles = if still { self.still_cycles + 1 } else { 0 };
            self.stop_when_still();
        }
        next
    }

    /// The controller's command `out` passed every check and is sent this cycle.
    pub(super) fn commit_command(&mut self, out: &control::ControlOutput) {
        self.commit_joint_command(&out.q_cmd, &out.qdot_cmd);
    }

    /// The joint command `q_cmd` (rad) with velocity `qdot_cmd` (rad/s) is sent this cycle.
    pub(super) fn commit_joint_command(&mut self, q_cmd: &[f64; 7], qdot_cmd: &[f64; 7]) {
        self.set_state(RtState::Commanding);
        self.track_step(q_cmd);
        self.last_command = *q_cmd;
        self.last_qdot = *qdot_cmd;
    }

    /// At a hold during a shutdown. Stanford KRL: ask to leave command mode and wait for
    /// the KRC's monitor mode. Auto KRL has no request, so the loop stops answering; the KRC
    /// then leaves command mode by its own timing supervision with the arm already still,
    /// and the loop ends at the first measurement in monitor mode (or after
    /// `STOP_WAIT_CYCLES` either way).
    pub(super) fn stop_when_still(&mut self) {
        if self.still_cycles == 1 && self.settings.krl == KrlChoice::Stanford {
            let _ = self.session.request_monitor_mode();
        }
        if self.settings.krl == KrlChoice::Auto && self.still_cycles >= 2 {
            self.silent = true;
        }
        if self.still_cycles >= STOP_WAIT_CYCLES {
            self.stop_requested = true;
        }
    }

    pub(super) fn monitor_cycle(&mut self, status: &fri::CycleStatus) {
        if self.shutting_down {
            // Out of command mode (or never in it): done.
            self.stop_requested = true;
            return;
        }
        if self.supervisor.fault().is_none() {
            self.set_state(RtState::Monitor);
        }
        // Out of command mode no controller runs: a ramp in progress ends with its target.
        self.finish_ramp();
        self.hold = None;
        if self.settings.krl == KrlChoice::Stanford
            && !self.start_requested
            && self.supervisor.fault().is_none()
            && status.quality == FriQuality::Perfect
            && self.conditioner.stats().new_samples > 0
        {
            self.start_requested = self.session.request_command_mode().is_ok();
        }
    }

    pub(super) fn track_step(&mut self, next: &[f64; 7]) {
        let step = next
            .iter()
            .zip(&self.last_command)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let max = &mut self.counters.max_command_step_rad;
        if step > *max || max.is_nan() {
            *max = step;
        }
    }

    pub(super) fn on_fault(&mut self, fault: Fault) {
        self.latch(fault);
    }

    pub(super) fn latch(&mut self, fault: Fault) {
        let latched = self.supervisor.latch(fault);
        self.halt_motion();
        if self.hold.is_none() {
            self.hold = Some(Hold::start(
                self.last_command,
                self.last_qdot,
                self.hold_deceleration(),
            ));
        }
        // The first fault since the last clear is the one shown (and counted).
        if self.counters.fault.bits == 0 {
            self.counters.fault = PublishedFault::of(&latched);
            self.counters.faults_total += 1;
            self.event(EventKind::Fault {
                flags: latched.kind.bit(),
            });
        }
        if !self.shutting_down {
            self.set_state(RtState::Fault);
        }
    }
}
