//! The decision core of one cycle, sans-IO: no socket, thread, channel, atomic or clock. A
//! measurement and the newest sensor record go in; the answer datagram, the events of the
//! cycle and the cycle's [`CycleRecord`] come out, and its counters ([`CoreCounters`]) are
//! plain numbers in its own state. The RT loop ([`super::cycle`]) wraps it with the I/O and
//! publishes what it reports; `replay` drives the same core from a log, which is why
//! `replay --verify` can be bit-exact.
//!
//! A cycle is four stages, each its own function ([`stages`]): [`CycleCore::sense`] (session,
//! sensor, pose), [`CycleCore::supervise`] (sample time, fallback, mode changes),
//! [`CycleCore::command`] (supervisor checks, controller or hold) and [`CycleCore::answer`];
//! [`CycleCore::run_cycle`] ([`driver`]) chains them, the one sequence the RT thread and
//! replay both run, the world behind [`CycleIo`]. The record follows in
//! [`CycleCore::finish_cycle`], after the send.
//!
//! Commands from the side thread ([`RtCommand`](super::RtCommand)) are applied between
//! cycles by [`CycleCore::apply`], which logs each one as an event carrying the number of
//! cycles processed before it, so a replay applies it at the same boundary.

use control::safety::{Fault, Hold, Supervisor};
use control::{ControlInput, Controller, Gains, Wrench};
use dq::{DualQuaternion, Vector7};
use fri::{KrlConvention, Measurement, RemoteSession, SessionConfig};
use netft::nalgebra::Rotation3;
use netft::{RdtRecord, WrenchConditioner};
use telemetry::{CycleRecord, Event, EventKind};

use super::derive::conditioner_config;

mod ahead;
mod commands;
mod driver;
mod effects;
mod modes;
mod motion;
mod rehearse;
mod stages;
pub use ahead::{Answered, Arrival};
pub use driver::{CycleIo, CycleTimes, LoggedIo};
pub use effects::{CoreCounters, EVENT_CAPACITY, EventList, PublishedFault};
pub use motion::{MotionCounters, MotionRefusalKind};
pub use stages::{Arrived, Sensed};

use super::monitor::RtState;
use super::{KrlChoice, RtSettings, RtStartError, safety_config};
use crate::config::{AnswerMode, DesiredPose};

/// A gain blend in progress (`control::GainSpec::blend` from `from` to `to`).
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
    /// False for a stale measurement: no record was filled.
    pub recorded: bool,
    /// The cycle ran in command mode (the controller or the hold made the command).
    pub commanded: bool,
    /// What happened during the cycle, for the log.
    pub events: EventList,
}

/// A conditioned wrench (effector axes, N and Nm) in the base frame, as the controller takes it.
fn in_base(r_bt: &Rotation3<f64>, w: &netft::Wrench) -> Wrench {
    Wrench::new(r_bt * w.force, r_bt * w.torque)
}

/// The state of the loop that decides what to answer.
#[derive(Debug)]
pub struct CycleCore {
    settings: RtSettings,
    session: RemoteSession,
    conditioner: WrenchConditioner,
    supervisor: Supervisor,
    robot: kinematics::Lwr4,
    controller: Option<Controller>,
    /// The desired pose now (moved by `generator`; fixed when no motion runs).
    x_d: Option<DualQuaternion>,
    /// Makes `x_d` move (from the first entry into command mode on).
    generator: Option<::motion::Generator>,
    /// The waypoints of a plan still arriving.
    plan: motion::PlanBuffer,
    gains: Gains,
    ramp: Option<Ramp>,
    hold: Option<Hold>,
    last_command: [f64; 7],
    last_qdot: [f64; 7],
    /// The last fresh measurement, rad (the plausibility checks compare the next with it).
    q_previous: Option<[f64; 7]>,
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
    pending: Option<Sensed>,
    /// `realtime.answer`.
    answer_mode: AnswerMode,
    /// `ahead`: the command prepared for the next measurement.
    prepared: Option<ahead::Prepared>,
    /// `ahead`: a measurement answered before its sensor part was read.
    awaiting_sense: Option<Arrived>,
    /// `ahead`: `prepared` was sent this cycle (its state becomes the core's after the send).
    prepared_sent: bool,
    /// The sensor sample of the last cycle (for [`Self::rehearse`]).
    last_sample: Option<RdtRecord>,
    last_fri_state: u16,
    last_quality: u16,
    /// Counters and latest values; the session's, the conditioner's and the ramp's are
    /// filled in by [`Self::counters`].
    counters: CoreCounters,
    /// Events since the last hand-over ([`Self::answer`], [`Self::apply`], [`Self::finish`]).
    events: EventList,
}

impl CycleCore {
    /// Builds the core from validated settings.
    ///
    /// # Errors
    /// [`RtStartError::Setup`] naming the part (session, sensor conditioning, limits).
    pub fn new(settings: RtSettings) -> Result<Self, RtStartError> {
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
            session,
            conditioner,
            supervisor,
            robot,
            controller: None,
            x_d,
            generator: None,
            plan: motion::PlanBuffer::default(),
            ramp: None,
            hold: None,
            last_command: [0.0; 7],
            last_qdot: [0.0; 7],
            q_previous: None,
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
            answer_mode: c.realtime.answer,
            prepared: None,
            awaiting_sense: None,
            prepared_sent: false,
            last_sample: None,
            last_fri_state: 0,
            last_quality: 0,
            counters: CoreCounters::default(),
            events: EventList::default(),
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

    /// `realtime.answer` of the settings.
    pub fn answer_mode(&self) -> AnswerMode {
        self.answer_mode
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

    /// True while the loop answers no measurement on purpose (a shutdown with the auto KRL
    /// convention lets the KRC leave command mode by its own timing supervision).
    pub fn deliberately_silent(&self) -> bool {
        self.silent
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

    /// Receive stamp of the last fresh measurement, ns (events are stamped with it).
    pub fn last_stamp_ns(&self) -> u64 {
        self.last_rx_ns
    }

    /// FRI cycle index of the last fresh measurement (0: none yet); events carry it.
    pub fn cycle(&self) -> u64 {
        self.counters.cycle
    }

    /// The counters and latest values to publish.
    pub fn counters(&self) -> CoreCounters {
        let sequence = self.session.sequence_counters();
        CoreCounters {
            stale_measurements: sequence.stale,
            stray_measurements: sequence.strays,
            fri_resyncs: sequence.resyncs,
            sensor_held_cycles: self.conditioner.stats().held_cycles,
            ramping: self.ramp.is_some(),
            ..self.counters
        }
    }

    /// The desired pose (`[P; D]`, base frame), the measured joints (rad) and the
    /// conditioned wrench (base frame, N and Nm) of the last cycle, once the desired pose is
    /// known (the side thread plans and dry-runs motions from them).
    pub fn pose_now(&self) -> Option<([f64; 8], [f64; 7], [f64; 6])> {
        let x_d = self.x_d?;
        let w = &self.record.sensor.wrench;
        Some((x_d.vec8().into(), self.record.measured_joints(), *w))
    }

    /// The caller has waited long enough for measurements during a shutdown.
    pub fn give_up_waiting(&mut self) {
        if self.shutting_down {
            self.stop_requested = true;
        }
    }

    /// The loop has ended; returns the last events.
    pub fn finish(&mut self) -> EventList {
        self.set_state(RtState::Stopped);
        self.take_events()
    }

    /// One whole cycle on logged inputs: [`Self::run_cycle`] with [`LoggedIo`] (the
    /// sequence the RT thread runs, its sensor record and clock from the log), then
    /// [`Self::finish_cycle`]. Replay and the tests.
    pub fn step(&mut self, input: &CycleInput<'_>, tx: &mut [u8]) -> CycleOutcome {
        let mut io = LoggedIo {
            sample: input.sample,
            sensor_lost_total: input.sensor_lost_total,
        };
        let (outcome, _) = self.run_cycle(input.msr, input.rx_ns, &mut io, tx);
        self.finish_cycle(input.msr);
        outcome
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
        if state != self.counters.state {
            self.event(EventKind::ControllerStateChanged {
                from: self.counters.state as u8,
                to: state as u8,
            });
            self.counters.state = state;
        }
    }

    /// Records an event at the current measurement's stamp and cycle.
    fn event(&mut self, kind: EventKind) {
        self.events.push(Event {
            stamp_ns: self.last_rx_ns,
            cycle: self.counters.cycle,
            kind,
        });
    }

    fn take_events(&mut self) -> EventList {
        std::mem::take(&mut self.events)
    }
}

#[cfg(test)]
mod ahead_tests;
#[cfg(test)]
mod motion_tests;
#[cfg(test)]
#[path = "ramp_tests.rs"]
mod ramp_tests;
#[cfg(test)]
mod stage_tests;
#[cfg(test)]
mod test_support;
