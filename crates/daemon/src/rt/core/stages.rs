//! The stages of one cycle, each doing one thing: [`CycleCore::sense`] (session, sensor,
//! pose), [`CycleCore::supervise`] (sample time, fallback, mode changes),
//! [`CycleCore::command`] (the command-mode cycle) and [`CycleCore::answer`]; then
//! [`CycleCore::finish_cycle`] after the send (published values and the record).

use control::safety::{Fault, FaultKind, MeasuredMotion, PreCheck, SensorHealth};
use control::{Controller, Wrench};
use dq::{DualQuaternion, Vector3};
use fri::{CycleStatus, FriQuality, Measurement, Mode, ModeExit};
use netft::{ConditionFault, RdtRecord};
use telemetry::EventKind;

use super::{CycleCore, CycleInput, CycleOutcome, in_base};
use crate::config::TarePolicy;
use crate::rt::record::fill_record;

/// Relative difference between the KRC's sample time and ours that is refused (the KRC sends
/// it as `f32`, so equal settings agree to about 1e-7).
const SAMPLE_TIME_TOLERANCE: f64 = 1e-3;

/// What [`CycleCore::receive`] made of a fresh measurement: everything the checks on
/// arrival need, before the sensor is read.
#[derive(Debug, Clone, Copy)]
pub struct Arrived {
    /// The session's view of the cycle.
    pub status: CycleStatus,
    /// Measured joint positions, rad.
    pub q: [f64; 7],
    /// Kernel receive time of the measurement, ns since the epoch.
    pub rx_ns: u64,
    /// Time since the previous fresh measurement, ns.
    pub period_ns: u64,
    /// The KRC's measurement sample time (`intf.desiredMsrSampleTime`), s.
    pub krc_sample_time_s: f32,
    /// The previous fresh measurement, the command sent before this one and the time
    /// between them, for the supervisor's plausibility checks (`None` for the first).
    pub motion: Option<MeasuredMotion>,
}

impl Arrived {
    /// The cycle index (the session's count of fresh measurements).
    pub fn cycle(&self) -> u64 {
        self.status.cycle
    }
}

/// What [`CycleCore::sense`] made of a fresh measurement: the input of the later stages and
/// of the record.
#[derive(Debug, Clone, Copy)]
pub struct Sensed {
    /// The session's view of the cycle.
    pub status: CycleStatus,
    /// Measured joint positions, rad.
    pub q: [f64; 7],
    /// Effector pose for `q` (base frame).
    pub x: DualQuaternion,
    /// Conditioned wrench in the base frame (zero when the sensor is not healthy).
    pub wrench_base: Wrench,
    /// The sensor's state this cycle, for the supervisor.
    pub health: SensorHealth,
    /// The newest sensor record of the cycle (`None`: none arrived).
    pub sample: Option<RdtRecord>,
    /// Sensor records lost so far.
    pub sensor_lost_total: u64,
    /// Kernel receive time of the measurement, ns since the epoch.
    pub rx_ns: u64,
    /// Time since the previous fresh measurement, ns.
    pub period_ns: u64,
    /// The KRC's measurement sample time (`intf.desiredMsrSampleTime`), s.
    pub krc_sample_time_s: f32,
    /// As [`Arrived::motion`].
    pub motion: Option<MeasuredMotion>,
}

impl Sensed {
    /// The cycle index (the session's count of fresh measurements).
    pub fn cycle(&self) -> u64 {
        self.status.cycle
    }

    /// The part the checks on arrival see.
    pub fn arrived(&self) -> Arrived {
        Arrived {
            status: self.status,
            q: self.q,
            rx_ns: self.rx_ns,
            period_ns: self.period_ns,
            krc_sample_time_s: self.krc_sample_time_s,
            motion: self.motion,
        }
    }
}

impl CycleCore {
    /// The outcome of a stale measurement (no record, no answer).
    pub fn stale(&mut self) -> CycleOutcome {
        CycleOutcome {
            events: self.take_events(),
            ..CycleOutcome::default()
        }
    }

    /// Sense: [`Self::receive`] then [`Self::sense_sensor`]. `None` for a stale
    /// measurement, which changes nothing else.
    pub fn sense(&mut self, input: &CycleInput<'_>) -> Option<Sensed> {
        let arrived = self.receive(input.msr, input.rx_ns)?;
        Some(self.sense_sensor(&arrived, input.sample, input.sensor_lost_total))
    }

    /// The measurement (received at `rx_ns`) through the session: stale or fresh, the cycle
    /// index, lost measurements, FRI state and quality events. `None` for a stale
    /// measurement, which changes nothing else.
    pub fn receive(&mut self, msr: &Measurement, rx_ns: u64) -> Option<Arrived> {
        let status = self.session.on_measurement(msr);
        if status.stale {
            return None;
        }
        self.cycles_processed += 1;
        let period_ns = rx_ns.saturating_sub(self.last_rx_ns);
        self.last_rx_ns = rx_ns;
        self.counters.cycle = status.cycle;
        self.counters.lost_measurements += u64::from(status.lost_measurements);
        self.fri_events(msr);
        let q = msr.measured_joint_positions();
        // The arm moved for at least the sample times the KRC counts (a measurement received
        // early, or late after a wait, does not shorten that) and at least the time between
        // the two receives (a stall).
        let counted_s = self.dt() * (1.0 + f64::from(status.lost_measurements));
        // A command answered the previous measurement only when command mode went on.
        let commanded = status.mode == Mode::Command && !status.entered_command_mode;
        let motion = self.q_previous.map(|q_previous| MeasuredMotion {
            q_previous,
            q_commanded: commanded.then_some(self.last_command),
            elapsed_s: (period_ns as f64 * 1e-9).max(counted_s),
        });
        self.q_previous = Some(q);
        Some(Arrived {
            status,
            q,
            rx_ns,
            period_ns,
            krc_sample_time_s: msr.intf.desired_msr_sample_time,
            motion,
        })
    }

    /// The newest sensor record (`sample`; `None`: none arrived) through the conditioner at
    /// the measured pose of `arrived` (a tare at start once records arrive).
    pub fn sense_sensor(
        &mut self,
        arrived: &Arrived,
        sample: Option<RdtRecord>,
        sensor_lost_total: u64,
    ) -> Sensed {
        if sample.is_some() {
            self.last_sample = sample;
        }
        let q = arrived.q;
        let (x, r_bt) = self.effector_pose(&q);
        if self.settings.config.sensor.conditioning.tare == TarePolicy::AtStart
            && !self.tare_at_start_done
            && sample.is_some()
        {
            self.tare_at_start_done = true;
            let samples = self.settings.config.sensor.conditioning.tare_samples;
            self.conditioner
                .request_tare(samples, netft::TareTool::Attached);
        }
        let tares_before = self.conditioner.stats().tares;
        let (wrench_base, health) = match self.conditioner.step(sample.as_ref(), &r_bt, self.dt()) {
            Ok(w) => (in_base(&r_bt, &w), SensorHealth::Ok),
            Err(ConditionFault::NoSample | ConditionFault::Stale { .. }) => {
                (Wrench::ZERO, SensorHealth::Stale)
            }
            Err(ConditionFault::Saturated { .. } | ConditionFault::OverRange { .. }) => {
                (Wrench::ZERO, SensorHealth::Saturated)
            }
            Err(_) => (Wrench::ZERO, SensorHealth::Error),
        };
        if self.conditioner.stats().tares > tares_before {
            self.counters.tares += 1;
            self.event(EventKind::Tare {
                bias: self.conditioner.bias().to_array(),
            });
        }
        Sensed {
            status: arrived.status,
            q,
            x,
            wrench_base,
            health,
            sample,
            sensor_lost_total,
            rx_ns: arrived.rx_ns,
            period_ns: arrived.period_ns,
            krc_sample_time_s: arrived.krc_sample_time_s,
            motion: arrived.motion,
        }
    }

    /// Supervise the session: the KRC's sample time must be ours (the gains were tuned for
    /// it, and `dt` is taken from it), a fallback out of command mode latches, and the mode
    /// decides the rest: entering command mode seeds the controller, monitor mode runs the
    /// monitor cycle. True: this cycle commands ([`Self::command`]).
    pub fn supervise(&mut self, arrived: &Arrived) -> bool {
        let status = &arrived.status;
        let cycle = arrived.cycle();
        let dt = self.dt();
        let krc_dt = f64::from(arrived.krc_sample_time_s);
        if (krc_dt - dt).abs() > SAMPLE_TIME_TOLERANCE * dt && self.supervisor.fault().is_none() {
            self.latch(Fault {
                kind: FaultKind::SampleTime,
                cycle,
                value: krc_dt,
                limit: dt,
            });
        }
        if status.left_command_mode == Some(ModeExit::Fallback) && !self.shutting_down {
            self.latch(Fault {
                kind: FaultKind::Fallback,
                cycle,
                value: f64::NAN,
                limit: f64::NAN,
            });
        }
        if status.mode == Mode::Command {
            if status.entered_command_mode {
                self.enter_command_mode(arrived.q);
            }
            true
        } else {
            self.monitor_cycle(status);
            false
        }
    }

    /// Command: one command-mode cycle (the ramp, the supervisor's checks, then the
    /// controller or the hold); the joint command, rad.
    pub fn command(&mut self, sensed: &Sensed) -> [f64; 7] {
        let quality_ok = sensed.status.quality >= FriQuality::Ok;
        self.command_cycle(
            &PreCheck {
                q_measured: sensed.q,
                wrench: sensed.wrench_base,
                sensor: sensed.health,
                quality_ok,
                fallback: false,
                motion: sensed.motion,
            },
            sensed.cycle(),
        )
    }

    /// The answer to the measurement, written into `tx` (a command that cannot be encoded
    /// latches a fault and the answer mirrors instead); the events of the cycle go with it.
    pub fn answer(
        &mut self,
        sensed: &Sensed,
        command: Option<&[f64; 7]>,
        tx: &mut [u8],
    ) -> CycleOutcome {
        let answered = self.answer_before_sensing(&sensed.arrived(), command, tx);
        self.pending = Some(*sensed);
        answered.outcome(self.take_events())
    }

    /// The session's answer to `arrived` with `command` into `tx`; its length, `None` when
    /// the loop is silent. A command that cannot be encoded latches a fault and mirrors.
    pub(super) fn encode_answer(
        &mut self,
        arrived: &Arrived,
        command: Option<&[f64; 7]>,
        tx: &mut [u8],
    ) -> Option<usize> {
        let answer = match self.session.answer(command, tx) {
            Ok(n) => Ok(n),
            Err(_) => {
                self.latch(Fault {
                    kind: FaultKind::NonFinite,
                    cycle: arrived.cycle(),
                    value: f64::NAN,
                    limit: f64::NAN,
                });
                self.session.answer(None, tx)
            }
        };
        answer.ok().filter(|_| !self.silent)
    }

    /// Second half of a cycle, after the answer is on its way: the published values and the
    /// cycle's [`CycleRecord`](telemetry::CycleRecord). Does nothing after a stale
    /// measurement.
    pub fn finish_cycle(&mut self, msr: &Measurement) {
        let Some(p) = self.pending.take() else {
            return;
        };
        self.publish(&p.x, &p.wrench_base);
        fill_record(
            &mut self.record,
            msr,
            &p.sample,
            p.sensor_lost_total,
            &p.wrench_base,
            self.controller.as_ref().map(Controller::last_output),
            &p.x,
        );
        let r = &mut self.record;
        r.stamp_ns = p.rx_ns;
        r.cycle = p.cycle();
        r.sample_time_s = self.settings.config.robot.sample_time_s;
        r.sensor.fresh = u8::from(p.sample.is_some());
        r.output.state = self.counters.state as u8;
        r.output.status_flags = u32::from(p.status.mode == Mode::Command)
            | (u32::from(self.ramp.is_some()) << 1)
            | (u32::from(self.hold.is_some()) << 2)
            | (u32::from(self.silent) << 3);
        r.output.fault_flags = self.supervisor.fault().map_or(0, |f| f.kind.bit());
        r.output.joint_position_command = self.session.last_joint_command();
        r.timing.period_ns = u32::try_from(p.period_ns).unwrap_or(u32::MAX);
    }

    fn fri_events(&mut self, msr: &Measurement) {
        let state = msr.intf.state.to_wire();
        let quality = msr.intf.quality.to_wire();
        if state != self.last_fri_state {
            let from = self.last_fri_state;
            self.last_fri_state = state;
            self.event(EventKind::FriStateChanged { from, to: state });
        }
        if quality != self.last_quality {
            let from = self.last_quality;
            self.last_quality = quality;
            self.event(EventKind::FriQualityChanged { from, to: quality });
        }
        self.counters.fri_state = state;
        self.counters.krc_time_s = f64::from(msr.intf.timestamp);
        self.counters.fri_quality = quality;
    }

    /// The displacement from x_d and the force, for status (the largest displacement in
    /// command mode kept with the force at it).
    fn publish(&mut self, x: &DualQuaternion, wrench: &Wrench) {
        let c = &mut self.counters;
        c.force_n = [wrench.force.x, wrench.force.y, wrench.force.z];
        let Some(x_d) = self.x_d else { return };
        let d: Vector3 = x.translation() - x_d.translation();
        c.displacement_m = [d.x, d.y, d.z];
        let (_, rotation) = control::safety::displacement(x, &x_d);
        c.rotation_rad = rotation;
        let norm = d.norm();
        if self.session.mode() == Mode::Command && norm > c.max_displacement_m {
            c.max_displacement_m = norm;
            c.force_at_max_n = wrench.force.norm();
        }
    }
}
