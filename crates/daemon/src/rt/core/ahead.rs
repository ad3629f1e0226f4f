//! `realtime.answer = "ahead"`: the command for the next measurement is computed right after
//! this cycle's send, from this cycle's measurement and wrench ([`CycleCore::prepare_next`]).
//! When the next measurement arrives, [`CycleCore::arrive_ahead`] runs only what must see it
//! before the send: the session (stale or duplicated, lost measurements, mode changes, a
//! fallback), the sample time, and the supervisor's input checks against the new joint state
//! and FRI quality. Outside command mode the answer, a mirror, goes at once. If all pass and nothing changed since the preparation, the prepared
//! command is the answer and its state becomes the core's; otherwise the cycle runs as
//! `on_arrival` would, from the state before the preparation.
//!
//! The preparation steps copies (controller, gains, ramp): a command that is never sent
//! leaves no trace, so a fallback cycle is exactly the `on_arrival` cycle of the same state.
//! A fault the preparation finds (the wrench over its bound, a command over a joint limit) is
//! latched at once, in the cycle whose data showed it, and the next answer is the hold.

use control::safety::{PreCheck, SensorHealth};
use control::{ControlInput, ControlOutput, Controller, Gains, Wrench};
use fri::{FriQuality, Measurement, Mode};
use netft::RdtRecord;

use super::stages::Arrived;
use super::{CycleCore, CycleOutcome, EventList, Ramp, Sensed};

/// A command computed one cycle ahead, and the state that computing it left.
#[derive(Debug, Clone, Copy)]
pub(super) struct Prepared {
    /// Cycle index of the measurement it was computed from; it answers the next one only.
    from_cycle: u64,
    /// The wrench and sensor state it was computed with (the checks on arrival see them).
    wrench_base: Wrench,
    /// The controller after the step.
    controller: Controller,
    /// The gains and ramp after the step's ramp advance.
    gains: Gains,
    ramp: Option<Ramp>,
    /// The step's output (command, velocity).
    out: ControlOutput,
}

/// What [`CycleCore::arrive_ahead`] made of a measurement.
// Returned by value on the RT path: boxing the large variant would allocate every cycle.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum Arrival {
    /// Stale or duplicated: no answer, no record ([`CycleCore::stale`] gives the outcome).
    Stale,
    /// Answered before the sensor was read (in the caller's buffer): with the prepared
    /// command, or outside command mode with the mirror. After the send,
    /// [`CycleCore::prepare_next`] reads the sensor, prepares the next command and gives the
    /// cycle's events.
    Answered(Answered),
    /// In command mode, no prepared command answers it: the cycle runs as on arrival from
    /// here, by [`CycleCore::sense_sensor`], [`CycleCore::command`] and
    /// [`CycleCore::answer`]; then [`CycleCore::prepare_next`] after the send.
    OnArrival(Arrived),
}

/// An answer made on arrival, before the sensor was read: what the send needs, and no more
/// (the events of the cycle follow after the send, so nothing large is copied before it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Answered {
    /// Length of the answer in the caller's buffer (`None`: send nothing).
    pub answer: Option<usize>,
    /// Measurements lost before this one.
    pub lost_measurements: u32,
    /// The cycle ran in command mode.
    pub commanded: bool,
}

impl Answered {
    /// The cycle's outcome, with the events [`CycleCore::prepare_next`] gave.
    pub fn outcome(self, events: EventList) -> CycleOutcome {
        CycleOutcome {
            answer: self.answer,
            lost_measurements: self.lost_measurements,
            recorded: true,
            commanded: self.commanded,
            events,
        }
    }
}

impl CycleCore {
    /// The first half of an `ahead` cycle: session and supervision of the new measurement,
    /// then the prepared command as the answer (into `tx`) when everything allows it. Only
    /// the command (56 bytes) is read from the preparation here; its controller, gains and
    /// ramp become the core's after the send, in [`Self::prepare_next`].
    pub fn arrive_ahead(&mut self, msr: &Measurement, rx_ns: u64, tx: &mut [u8]) -> Arrival {
        let Some(arrived) = self.receive(msr, rx_ns) else {
            // A stale measurement changes nothing: the preparation still answers the next.
            return Arrival::Stale;
        };
        let commands = self.supervise(&arrived);
        if !commands {
            // Outside command mode the answer mirrors the measurement: nothing to wait for.
            self.prepared = None;
            self.awaiting_sense = Some(arrived);
            return Arrival::Answered(self.answer_before_sensing(&arrived, None, tx));
        }
        let usable = self.prepared.as_ref().is_some_and(|p| {
            p.from_cycle + 1 == arrived.cycle()
                && arrived.status.lost_measurements == 0
                && !arrived.status.entered_command_mode
        }) && self.may_prepare();
        let Some((wrench, q_cmd, qdot_cmd)) = self
            .prepared
            .as_ref()
            .filter(|_| usable)
            .map(|p| (p.wrench_base, p.out.q_cmd, p.out.qdot_cmd))
        else {
            self.prepared = None;
            return Arrival::OnArrival(arrived);
        };
        let pre = PreCheck {
            q_measured: arrived.q,
            wrench,
            sensor: SensorHealth::Ok,
            quality_ok: arrived.status.quality >= FriQuality::Ok,
            fallback: false,
            motion: arrived.motion,
        };
        if let Some(fault) = self.supervisor.check_inputs(arrived.cycle(), &pre) {
            self.prepared = None;
            self.on_fault(fault);
            return Arrival::OnArrival(arrived);
        }
        self.counters.command_cycles += 1;
        self.counters.answered_ahead += 1;
        self.commit_joint_command(&q_cmd, &qdot_cmd);
        self.prepared_sent = true;
        self.awaiting_sense = Some(arrived);
        Arrival::Answered(self.answer_before_sensing(&arrived, Some(&q_cmd), tx))
    }

    /// The answer to `arrived` (into `tx`) and what the send needs of it; the cycle's events
    /// stay with the core ([`Self::answer`] hands them over, `ahead` with those of
    /// [`Self::prepare_next`], after the send).
    pub(super) fn answer_before_sensing(
        &mut self,
        arrived: &Arrived,
        command: Option<&[f64; 7]>,
        tx: &mut [u8],
    ) -> Answered {
        let answer = self.encode_answer(arrived, command, tx);
        Answered {
            answer,
            lost_measurements: u32::from(arrived.status.lost_measurements),
            commanded: arrived.status.mode == Mode::Command,
        }
    }

    /// The second half of an `ahead` cycle, after the send: the state of the command just
    /// sent becomes the core's, the sensor is read (when the cycle did not read it before
    /// answering) and the command for the next measurement computed on copies (a fault it
    /// finds is latched). Returns the events of the cycle not yet handed over, and the
    /// prepared command's controller output.
    pub fn prepare_next(
        &mut self,
        sample: Option<RdtRecord>,
        sensor_lost_total: u64,
    ) -> (EventList, Option<ControlOutput>) {
        if std::mem::take(&mut self.prepared_sent)
            && let Some(p) = self.prepared.take()
        {
            self.controller = Some(p.controller);
            self.gains = p.gains;
            self.ramp = p.ramp;
        }
        let sensed = match self.awaiting_sense.take() {
            Some(arrived) => {
                let sensed = self.sense_sensor(&arrived, sample, sensor_lost_total);
                self.pending = Some(sensed);
                Some(sensed)
            }
            None => self.pending,
        };
        let out = sensed.and_then(|s| self.prepare_from(&s));
        (self.take_events(), out)
    }

    /// Whether the state lets a command be prepared (and used): commanding, no fault, no
    /// hold, not shutting down, and the desired pose at rest (while it moves, the cycle is
    /// answered on arrival: the motion generator steps once per sent command, in place).
    fn may_prepare(&self) -> bool {
        self.generator
            .as_ref()
            .is_none_or(::motion::Generator::is_idle)
            && self.controller.is_some()
            && self.hold.is_none()
            && !self.shutting_down
            && self.supervisor.fault().is_none()
            && self.session.mode() == Mode::Command
    }

    /// The command for the measurement after `sensed`, on copies; `None` when the state does
    /// not allow one or a check failed (then latched).
    fn prepare_from(&mut self, sensed: &Sensed) -> Option<ControlOutput> {
        if sensed.status.mode != Mode::Command || !self.may_prepare() {
            return None;
        }
        let cycle = sensed.cycle();
        let pre = PreCheck {
            q_measured: sensed.q,
            wrench: sensed.wrench_base,
            sensor: sensed.health,
            quality_ok: sensed.status.quality >= FriQuality::Ok,
            fallback: false,
            motion: sensed.motion,
        };
        if let Some(fault) = self.supervisor.check_inputs(cycle, &pre) {
            self.on_fault(fault);
            return None;
        }
        let (gains_before, ramp_before) = (self.gains, self.ramp);
        self.advance_ramp();
        let (gains, ramp) = (self.gains, self.ramp);
        (self.gains, self.ramp) = (gains_before, ramp_before);
        let mut controller = self.controller?;
        let input = ControlInput {
            q_measured: sensed.q,
            wrench_base: sensed.wrench_base,
            dt: self.dt(),
        };
        let out = controller.step(&input, &gains);
        if let Some(fault) = self
            .supervisor
            .check_command(cycle, &out, &self.last_qdot, self.dt())
        {
            self.on_fault(fault);
            return None;
        }
        self.prepared = Some(Prepared {
            from_cycle: cycle,
            wrench_base: sensed.wrench_base,
            controller,
            gains,
            ramp,
            out,
        });
        Some(out)
    }
}
