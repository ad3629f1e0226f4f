//! The decision core of one cycle, with no socket, thread or channel of its own: a
//! measurement and the newest sensor record in, the answer datagram out, the cycle's
//! [`CycleRecord`] filled. The RT loop ([`super::cycle`]) wraps it with the I/O; `replay`
//! drives the same core from a log, which is why `replay --verify` can be bit-exact.
//!
//! Commands from the side thread ([`RtCommand`]) are applied between cycles by
//! [`CycleCore::apply`], which logs each one as an event carrying the number of cycles
//! processed before it, so a replay applies it at the same boundary.

use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;

use control::safety::{Fault, FaultKind, Hold, SensorHealth, Supervisor};
use control::{ControlInput, Controller, Gains, Wrench};
use crossbeam_channel::Sender;
use dq::{DualQuaternion, Vector3, Vector7};
use fri::{FriQuality, KrlConvention, Measurement, Mode, ModeExit, RemoteSession, SessionConfig};
use netft::nalgebra::Rotation3;
use netft::{ConditionFault, RdtRecord, WrenchConditioner};
use telemetry::{CycleRecord, Event, EventKind};

use super::derive::conditioner_config;

mod commands;
mod modes;
mod rehearse;
use super::monitor::{Monitor, RtState, store_f64};
use super::record::fill_record;
use super::{KrlChoice, RtSettings, RtStartError, safety_config};
use crate::config::{DesiredPose, TarePolicy};

/// Relative difference between the KRC's sample time and ours that is refused (the KRC sends
/// it as `f32`, so equal settings agree to about 1e-7).
const SAMPLE_TIME_TOLERANCE: f64 = 1e-3;

/// A monotonic or wall clock in ns, used only for the compute-time figure (replay passes a
/// clock that returns 0: timings are not part of what is verified).
pub type ClockNs = fn() -> u64;

/// A gain blend in progress.
#[derive(Debug, Clone, Copy)]
struct Ramp {
    from: control::GainSpec,
    to: Gains,
    cycles: u32,
    done: u32,
}

/// The inputs of one cycle.
#[derive(Debug, Clone, Copy)]
pub struct CycleInput<'a> {
    /// The measurement, parsed.
    pub msr: &'a Measurement,
    /// The newest sensor record received since the last cycle (`None`: none arrived).
    pub sample: Option<RdtRecord>,
    /// Sensor records lost so far (for the record).
    pub sensor_lost_total: u64,
    /// Kernel receive time of the measurement, ns since the epoch.
    pub rx_ns: u64,
}

/// What one cycle produced.
#[derive(Debug, Clone, Copy, Default)]
pub struct CycleOutcome {
    /// Length of the answer in the caller's buffer; `None`: send nothing (a stale or
    /// duplicated measurement, or the loop has stopped answering to leave command mode).
    pub answer: Option<usize>,
    /// Measurements the KRC sent that never arrived (from the sequence counter).
    pub lost_measurements: u32,
    /// Controller time, ns (0 outside command mode).
    pub compute_ns: u64,
    /// False for a stale measurement: no record was filled.
    pub recorded: bool,
}

/// What the second half of a cycle needs from the first.
#[derive(Debug, Clone, Copy)]
struct PendingRecord {
    x: DualQuaternion,
    wrench_base: Wrench,
    sample: Option<RdtRecord>,
    sensor_lost_total: u64,
    rx_ns: u64,
    cycle: u64,
    period_ns: u64,
    command_mode: bool,
}

/// A conditioned wrench (effector axes, N and Nm) in the base frame, as the controller takes it.
fn in_base(r_bt: &Rotation3<f64>, w: &netft::Wrench) -> Wrench {
    Wrench::new(r_bt * w.force, r_bt * w.torque)
}

/// The state of the loop that decides what to answer.
#[derive(Debug)]
pub struct CycleCore {
    settings: RtSettings,
    monitor: Arc<Monitor>,
    events: Sender<Event>,
    clock: ClockNs,
    session: RemoteSession,
    conditioner: WrenchConditioner,
    supervisor: Supervisor,
    robot: kinematics::Lwr4,
    controller: Option<Controller>,
    x_d: Option<DualQuaternion>,
    gains: Gains,
    ramp: Option<Ramp>,
    hold: Option<Hold>,
    last_command: [f64; 7],
    last_qdot: [f64; 7],
    shutting_down: bool,
    stop_requested: bool,
    silent: bool,
    still_cycles: u32,
    start_requested: bool,
    tare_at_start_done: bool,
    /// The sensor came back with another calibration: latched again after every clear-fault
    /// (only a restart takes the new calibration).
    calibration_fault: Option<Fault>,
    last_rx_ns: u64,
    cycles_processed: u64,
    record: CycleRecord,
    pending: Option<PendingRecord>,
    /// The sensor sample of the last cycle (for [`Self::rehearse`]).
    last_sample: Option<RdtRecord>,
    state: RtState,
    last_fri_state: u16,
    last_quality: u16,
}

impl CycleCore {
    /// Builds the core from validated settings.
    ///
    /// # Errors
    /// [`RtStartError::Setup`] naming the part (session, sensor conditioning, limits).
    pub fn new(
        settings: RtSettings,
        monitor: Arc<Monitor>,
        events: Sender<Event>,
        clock: ClockNs,
    ) -> Result<Self, RtStartError> {
        let c = &settings.config;
        let convention = match settings.krl {
            KrlChoice::Auto => KrlConvention::Auto,
            KrlChoice::Stanford => KrlConvention::Stanford(fri::StanfordConfig::default()),
        };
        let session = RemoteSession::new(SessionConfig {
            convention,
            ..SessionConfig::default()
        })
        .map_err(|e| RtStartError::Setup(format!("FRI session: {e}")))?;
        let conditioner = WrenchConditioner::new(conditioner_config(&settings))
            .map_err(|e| RtStartError::Setup(format!("sensor conditioning: {e}")))?;
        let robot = c.robot.model;
        let supervisor = Supervisor::new(safety_config(&c.limits, &robot))
            .map_err(|e| RtStartError::Setup(format!("[limits]: {e}")))?;
        let x_d = match c.desired_pose {
            DesiredPose::AtStart => None,
            DesiredPose::Joints { pose, .. } | DesiredPose::Pose(pose) => Some(pose),
        };
        Ok(Self {
            gains: c.gains,
            monitor,
            events,
            clock,
            session,
            conditioner,
            supervisor,
            robot,
            controller: None,
            x_d,
            ramp: None,
            hold: None,
            last_command: [0.0; 7],
            last_qdot: [0.0; 7],
            shutting_down: false,
            stop_requested: false,
            silent: false,
            still_cycles: 0,
            start_requested: false,
            tare_at_start_done: false,
            calibration_fault: None,
            last_rx_ns: 0,
            cycles_processed: 0,
            record: CycleRecord::default(),
            pending: None,
            last_sample: None,
            state: RtState::Starting,
            last_fri_state: 0,
            last_quality: 0,
            settings,
        })
    }

    /// Runs the controller once on a throw-away copy, so that lazily initialised state and
    /// the code paths are touched before the loop.
    pub fn warm_up(&self) {
        let q = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];
        if let Ok(mut c) = Controller::new(self.robot, q, None) {
            let _ = c.step(
                &ControlInput {
                    q_measured: q,
                    wrench_base: Wrench::ZERO,
                    dt: self.dt(),
                },
                &self.gains,
            );
        }
    }

    /// The settings the core was built from.
    pub fn settings(&self) -> &RtSettings {
        &self.settings
    }

    /// The record of the last cycle (the caller adds timings, then logs it).
    pub fn record_mut(&mut self) -> &mut CycleRecord {
        &mut self.record
    }

    /// The record of the last cycle.
    pub fn record(&self) -> &CycleRecord {
        &self.record
    }

    /// True once a shutdown has completed (the loop should end).
    pub fn stop_requested(&self) -> bool {
        self.stop_requested
    }

    /// True while shutting down.
    pub fn shutting_down(&self) -> bool {
        self.shutting_down
    }

    /// Gains in use this cycle (blended during a ramp).
    pub fn gains(&self) -> &Gains {
        &self.gains
    }

    /// Non-stale cycles processed so far.
    pub fn cycles_processed(&self) -> u64 {
        self.cycles_processed
    }

    /// The caller has waited long enough for measurements during a shutdown.
    pub fn give_up_waiting(&mut self) {
        if self.shutting_down {
            self.stop_requested = true;
        }
    }

    /// The effector pose for the measured joints and its rotation `R_BT` (the conditioner
    /// takes it for gravity and for the output frame).
    fn effector_pose(&self, q: &[f64; 7]) -> (DualQuaternion, Rotation3<f64>) {
        let x = self.robot.fk(&Vector7::from(*q));
        let r_bt = Rotation3::from_matrix_unchecked(x.rotation().rotation_matrix());
        (x, r_bt)
    }

    fn dt(&self) -> f64 {
        self.settings.config.robot.sample_time_s
    }

    fn set_state(&mut self, state: RtState) {
        if state != self.state {
            self.event(EventKind::ControllerStateChanged {
                from: self.state as u8,
                to: state as u8,
            });
            self.state = state;
            self.monitor.state.store(state as u64, Relaxed);
        }
    }

    /// The loop has ended.
    pub fn finish(&mut self) {
        self.set_state(RtState::Stopped);
    }

    /// Logs an event the I/O shell observed (sensor link, robot liveness) at `stamp_ns`.
    pub fn raise(&mut self, stamp_ns: u64, kind: EventKind) {
        let _ = self.events.try_send(Event {
            stamp_ns,
            cycle: self.monitor.cycles.load(Relaxed),
            kind,
        });
    }

    fn event(&mut self, kind: EventKind) {
        let _ = self.events.try_send(Event {
            stamp_ns: self.last_rx_ns,
            cycle: self.monitor.cycles.load(Relaxed),
            kind,
        });
    }

    /// First half of a cycle, everything the answer depends on: the session, the sensor, the
    /// supervisor and the controller; the answer is written into `tx`. The record follows in
    /// [`Self::finish_cycle`], after the send.
    pub fn step_answer(&mut self, input: &CycleInput<'_>, tx: &mut [u8]) -> CycleOutcome {
        let msr = input.msr;
        let status = self.session.on_measurement(msr);
        let counters = self.session.sequence_counters();
        self.monitor
            .stale_measurements
            .store(counters.stale, Relaxed);
        self.monitor
            .stray_measurements
            .store(counters.strays, Relaxed);
        self.monitor.fri_resyncs.store(counters.resyncs, Relaxed);
        if status.stale {
            return CycleOutcome::default();
        }
        self.cycles_processed += 1;
        let period_ns = input.rx_ns.saturating_sub(self.last_rx_ns);
        self.last_rx_ns = input.rx_ns;
        let dt = self.dt();
        let cycle = status.cycle;
        self.monitor.cycles.store(cycle, Relaxed);
        let lost = u64::from(status.lost_measurements);
        if lost > 0 {
            self.monitor.lost_measurements.fetch_add(lost, Relaxed);
        }
        self.fri_events(msr);

        // Sensor: newest record, conditioned at the measured pose.
        let newest = input.sample;
        if newest.is_some() {
            self.last_sample = newest;
        }
        let q = msr.measured_joint_positions();
        let (x, r_bt) = self.effector_pose(&q);
        if self.settings.config.sensor.conditioning.tare == TarePolicy::AtStart
            && !self.tare_at_start_done
            && newest.is_some()
        {
            self.tare_at_start_done = true;
            let samples = self.settings.config.sensor.conditioning.tare_samples;
            self.conditioner
                .request_tare(samples, netft::TareTool::Attached);
        }
        let tares_before = self.conditioner.stats().tares;
        let (wrench_base, health) = match self.conditioner.step(newest.as_ref(), &r_bt, dt) {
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
            self.monitor.tares.fetch_add(1, Relaxed);
            self.event(EventKind::Tare {
                bias: self.conditioner.bias().to_array(),
            });
        }
        self.monitor
            .sensor_held_cycles
            .store(self.conditioner.stats().held_cycles, Relaxed);

        // The KRC must run at the sample time the gains were tuned for (and dt is taken from).
        let krc_dt = f64::from(msr.intf.desired_msr_sample_time);
        if (krc_dt - dt).abs() > SAMPLE_TIME_TOLERANCE * dt && self.supervisor.fault().is_none() {
            self.latch(Fault {
                kind: FaultKind::SampleTime,
                cycle,
                value: krc_dt,
                limit: dt,
            });
        }

        // Mode and the command.
        let quality_ok = status.quality >= FriQuality::Ok;
        if status.left_command_mode == Some(ModeExit::Fallback) && !self.shutting_down {
            self.latch(Fault {
                kind: FaultKind::Fallback,
                cycle,
                value: f64::NAN,
                limit: f64::NAN,
            });
        }
        let mut compute_ns = 0;
        let command = if status.mode == Mode::Command {
            if status.entered_command_mode {
                self.enter_command_mode(q);
            }
            let t0 = (self.clock)();
            let command = self.command_cycle(cycle, q, wrench_base, health, quality_ok);
            compute_ns = (self.clock)().saturating_sub(t0);
            Some(command)
        } else {
            self.monitor_cycle(&status);
            None
        };
        let answer = match self.session.answer(command.as_ref(), tx) {
            Ok(n) => Ok(n),
            Err(_) => {
                self.latch(Fault {
                    kind: FaultKind::NonFinite,
                    cycle,
                    value: f64::NAN,
                    limit: f64::NAN,
                });
                self.session.answer(None, tx)
            }
        };
        self.pending = Some(PendingRecord {
            x,
            wrench_base,
            sample: newest,
            sensor_lost_total: input.sensor_lost_total,
            rx_ns: input.rx_ns,
            cycle,
            period_ns,
            command_mode: status.mode == Mode::Command,
        });
        CycleOutcome {
            answer: answer.ok().filter(|_| !self.silent),
            lost_measurements: u32::from(status.lost_measurements),
            compute_ns,
            recorded: true,
        }
    }

    /// Second half of a cycle, after the answer is on its way: the published values and the
    /// cycle's [`CycleRecord`]. Does nothing after a stale measurement.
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
        r.cycle = p.cycle;
        r.sample_time_s = self.settings.config.robot.sample_time_s;
        r.sensor.fresh = u8::from(p.sample.is_some());
        r.output.state = self.state as u8;
        r.output.status_flags = u32::from(p.command_mode)
            | (u32::from(self.ramp.is_some()) << 1)
            | (u32::from(self.hold.is_some()) << 2)
            | (u32::from(self.silent) << 3);
        r.output.fault_flags = self.supervisor.fault().map_or(0, |f| f.kind.bit());
        r.output.joint_position_command = self.session.last_joint_command();
        r.timing.period_ns = u32::try_from(p.period_ns).unwrap_or(u32::MAX);
    }

    /// One whole cycle: [`Self::step_answer`] then [`Self::finish_cycle`] (replay and tests;
    /// the RT loop sends the answer in between).
    pub fn step(&mut self, input: &CycleInput<'_>, tx: &mut [u8]) -> CycleOutcome {
        let outcome = self.step_answer(input, tx);
        self.finish_cycle(input.msr);
        outcome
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
        self.monitor.fri_state.store(u64::from(state), Relaxed);
        store_f64(&self.monitor.krc_time_s, f64::from(msr.intf.timestamp));
        self.monitor.fri_quality.store(u64::from(quality), Relaxed);
    }

    fn publish(&mut self, x: &DualQuaternion, wrench: &Wrench) {
        let m = &self.monitor;
        store_f64(&m.force_x, wrench.force.x);
        store_f64(&m.force_y, wrench.force.y);
        store_f64(&m.force_z, wrench.force.z);
        let Some(x_d) = self.x_d else { return };
        let d: Vector3 = x.translation() - x_d.translation();
        store_f64(&m.displacement_x, d.x);
        store_f64(&m.displacement_y, d.y);
        store_f64(&m.displacement_z, d.z);
        let (_, rotation) = control::safety::displacement(x, &x_d);
        store_f64(&m.rotation_rad, rotation);
        let norm = d.norm();
        if self.session.mode() == Mode::Command
            && norm > f64::from_bits(m.max_displacement_m.load(Relaxed))
        {
            store_f64(&m.max_displacement_m, norm);
            store_f64(&m.force_at_max_n, wrench.force.norm());
        }
    }
}
