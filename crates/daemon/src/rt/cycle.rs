//! The loop itself. Built once by [`RtLoop::new`] (every buffer allocated and touched there);
//! [`RtLoop::run`] then runs until a shutdown completes, without heap allocation.

use std::io::ErrorKind;
use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;

use control::safety::{Fault, FaultKind, Hold, PreCheck, SensorHealth, Supervisor};
use control::{ControlInput, Controller, Gains, Wrench};
use crossbeam_channel::{Receiver, Sender, TrySendError};
use dq::{DualQuaternion, Vector3, Vector7};
use fri::{FriQuality, KrlConvention, Measurement, Mode, ModeExit, RemoteSession, SessionConfig};
use netft::nalgebra::Rotation3;
use netft::{ConditionFault, RdtClient, RdtRequest, WrenchConditioner};
use telemetry::{CycleRecord, Event, EventKind};

use super::latency::Histogram;
use super::monitor::{Monitor, RtState, store_f64};
use super::record::fill_record;
use super::{KrlChoice, RtCommand, RtSettings, RtSockets, RtStartError, safety_config, sys};
use crate::config::{DesiredPose, TarePolicy};

/// Channels of the loop.
#[derive(Debug)]
pub(crate) struct Channels {
    pub(crate) commands: Receiver<RtCommand>,
    pub(crate) gains_back: Sender<Gains>,
    pub(crate) records: Sender<CycleRecord>,
    pub(crate) events: Sender<Event>,
}

/// Cycles between publishing latency percentiles.
const PERCENTILE_EVERY: u64 = 200;
/// Receive timeouts in a row after a shutdown request before the loop gives up waiting.
const SHUTDOWN_TIMEOUTS: u32 = 50;
/// Implausible RDT datagrams in a row after which the stream is taken as restarted.
const IMPLAUSIBLE_RESYNC: u32 = 50;
/// Cycles the command stays still before the loop leaves (Auto KRL) or gives up asking.
const STOP_WAIT_CYCLES: u32 = 400;

/// A gain blend in progress.
#[derive(Debug, Clone, Copy)]
struct Ramp {
    from: control::GainSpec,
    to: Gains,
    cycles: u32,
    done: u32,
}

/// State of the RT loop.
#[derive(Debug)]
pub(crate) struct RtLoop {
    settings: RtSettings,
    sockets: RtSockets,
    channels: Channels,
    monitor: Arc<Monitor>,
    rx: Box<[u8; 2048]>,
    tx: Box<[u8; 512]>,
    netft_rx: Box<[u8; 2048]>,
    session: RemoteSession,
    rdt: RdtClient,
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
    histogram: Histogram,
    shutting_down: bool,
    stop_requested: bool,
    still_cycles: u32,
    timeouts_in_row: u32,
    start_requested: bool,
    tare_at_start_done: bool,
    last_rx_ns: u64,
    last_rdt_sequence: Option<u32>,
    implausible_in_row: u32,
    record: CycleRecord,
    log_drops: u64,
    deadline_misses: u64,
    state: RtState,
    last_fri_state: u16,
    last_quality: u16,
}

impl RtLoop {
    pub(crate) fn new(
        settings: RtSettings,
        sockets: RtSockets,
        channels: Channels,
        monitor: Arc<Monitor>,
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
        let gains = c.gains;
        let mut rt_loop = Self {
            sockets,
            channels,
            monitor,
            rx: Box::new([0; 2048]),
            tx: Box::new([0; 512]),
            netft_rx: Box::new([0; 2048]),
            session,
            rdt: RdtClient::new(),
            conditioner,
            supervisor,
            robot,
            controller: None,
            x_d,
            gains,
            ramp: None,
            hold: None,
            last_command: [0.0; 7],
            last_qdot: [0.0; 7],
            histogram: Histogram::new(),
            shutting_down: false,
            stop_requested: false,
            still_cycles: 0,
            timeouts_in_row: 0,
            start_requested: false,
            tare_at_start_done: false,
            last_rx_ns: 0,
            last_rdt_sequence: None,
            implausible_in_row: 0,
            record: CycleRecord::default(),
            log_drops: 0,
            deadline_misses: 0,
            state: RtState::Starting,
            last_fri_state: 0,
            last_quality: 0,
            settings,
        };
        rt_loop.prefault();
        rt_loop.start_sensor();
        Ok(rt_loop)
    }

    /// Touches every buffer and runs the per-cycle code paths once so that pages are mapped
    /// and lazily initialised state exists before the loop.
    fn prefault(&mut self) {
        self.rx.fill(1);
        self.tx.fill(1);
        self.netft_rx.fill(1);
        self.rx.fill(0);
        self.histogram.record(0);
        self.histogram = Histogram::new();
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
        let _ = sys::realtime_ns();
    }

    fn start_sensor(&mut self) {
        let request = self.rdt.start(RdtRequest::start_realtime(0));
        let _ = self
            .sockets
            .netft
            .send_to(&request, self.settings.config.network.sensor_address);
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

    fn event(&mut self, kind: EventKind) {
        let _ = self.channels.events.try_send(Event {
            stamp_ns: self.last_rx_ns,
            cycle: self.monitor.cycles.load(Relaxed),
            kind,
        });
    }

    /// Runs until a shutdown completes.
    pub(crate) fn run(&mut self) {
        loop {
            match sys::recv_timestamped(&self.sockets.fri, &mut self.rx[..]) {
                Ok((n, source, rx_ns)) => {
                    self.timeouts_in_row = 0;
                    if !self.settings.robot.accepts(&source) {
                        self.monitor.foreign_fri.fetch_add(1, Relaxed);
                    } else {
                        match Measurement::parse(&self.rx[..n]) {
                            Ok(msr) => self.cycle(&msr, source, rx_ns),
                            Err(_) => {
                                self.monitor.malformed_fri.fetch_add(1, Relaxed);
                            }
                        }
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    self.timeouts_in_row = self.timeouts_in_row.saturating_add(1);
                    self.monitor.receive_timeouts.fetch_add(1, Relaxed);
                    if self.shutting_down && self.timeouts_in_row >= SHUTDOWN_TIMEOUTS {
                        self.stop_requested = true;
                    }
                }
                Err(_) => {
                    self.monitor.malformed_fri.fetch_add(1, Relaxed);
                }
            }
            self.poll_commands();
            if self.stop_requested {
                break;
            }
        }
        let _ = self.sockets.netft.send_to(
            &self.rdt.stop(),
            self.settings.config.network.sensor_address,
        );
        self.set_state(RtState::Stopped);
    }

    fn drain_sensor(&mut self) {
        let sensor = self.settings.config.network.sensor_address;
        loop {
            match self.sockets.netft.recv_from(&mut self.netft_rx[..]) {
                Ok((n, source)) => {
                    if source != sensor {
                        self.monitor.foreign_netft.fetch_add(1, Relaxed);
                    } else if !self.plausible_rdt(n)
                        || self.rdt.handle_datagram(&self.netft_rx[..n]).is_err()
                    {
                        self.monitor.malformed_netft.fetch_add(1, Relaxed);
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                Err(_) => break,
            }
        }
    }

    /// Well-formed datagrams whose `rdt_sequence` jumps further than two seconds of records
    /// from the last one used are taken as garbage that happens to have the right length
    /// (random bytes from the box's address), unless they keep coming (a box restart).
    fn plausible_rdt(&mut self, n: usize) -> bool {
        let Ok(datagram) = netft::RdtDatagram::new_checked(&self.netft_rx[..n]) else {
            return true; // the client rejects and counts it
        };
        let Some(last) = self.last_rdt_sequence else {
            return true;
        };
        let window = 2 * self.settings.config.sensor.rdt_rate_hz.max(1);
        let plausible = datagram.records().all(|r| {
            r.rdt_sequence.wrapping_sub(last).wrapping_add(window / 4) <= window + window / 4
        });
        if plausible {
            self.implausible_in_row = 0;
            return true;
        }
        self.implausible_in_row += 1;
        self.implausible_in_row > IMPLAUSIBLE_RESYNC
    }

    fn cycle(&mut self, msr: &Measurement, source: std::net::SocketAddr, rx_ns: u64) {
        let status = self.session.on_measurement(msr);
        if status.stale {
            self.monitor.stale_measurements.fetch_add(1, Relaxed);
            return;
        }
        let period_ns = rx_ns.saturating_sub(self.last_rx_ns);
        self.last_rx_ns = rx_ns;
        let dt = self.dt();
        let cycle = status.cycle;
        self.monitor.cycles.store(cycle, Relaxed);
        let lost = u64::from(status.lost_measurements);
        if lost > 0 {
            self.monitor.lost_measurements.fetch_add(lost, Relaxed);
            self.deadline_misses += lost;
        }
        self.fri_events(msr);

        // Sensor: newest record, conditioned at the measured pose.
        self.drain_sensor();
        let newest = self.rdt.take_newest();
        if let Some(r) = &newest {
            self.last_rdt_sequence = Some(r.rdt_sequence);
        }
        let q = msr.measured_joint_positions();
        let x = self.robot.fk(&Vector7::from(q));
        let r_bt = Rotation3::from_matrix_unchecked(x.rotation().rotation_matrix());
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
            Ok(w) => (
                Wrench::new(r_bt * w.force, r_bt * w.torque),
                SensorHealth::Ok,
            ),
            Err(ConditionFault::NoSample) => (Wrench::ZERO, SensorHealth::Stale),
            Err(ConditionFault::Stale { .. }) => (Wrench::ZERO, SensorHealth::Stale),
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
        let rdt_stats = self.rdt.stats();
        self.monitor
            .sensor_losses
            .store(rdt_stats.sequence.lost, Relaxed);
        self.monitor
            .sensor_held_cycles
            .store(self.conditioner.stats().held_cycles, Relaxed);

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
            let t0 = sys::realtime_ns();
            let command = self.command_cycle(cycle, q, wrench_base, health, quality_ok);
            compute_ns = sys::realtime_ns().saturating_sub(t0);
            Some(command)
        } else {
            self.monitor_cycle(&status);
            None
        };
        let answer = match self.session.answer(command.as_ref(), &mut self.tx[..]) {
            Ok(n) => Ok(n),
            Err(_) => {
                self.latch(Fault {
                    kind: FaultKind::NonFinite,
                    cycle,
                    value: f64::NAN,
                    limit: f64::NAN,
                });
                self.session.answer(None, &mut self.tx[..])
            }
        };
        if let Ok(n) = answer {
            let _ = self.sockets.fri.send_to(&self.tx[..n], source);
        }
        let sent_ns = sys::realtime_ns();
        let response_ns = sent_ns.saturating_sub(rx_ns);
        self.histogram.record(response_ns);
        if response_ns as f64 > dt * 1e9 {
            self.deadline_misses += 1;
        }
        self.publish(cycle, &x, &wrench_base);

        fill_record(
            &mut self.record,
            msr,
            &newest,
            &rdt_stats,
            &wrench_base,
            self.controller.as_ref().map(Controller::last_output),
            &x,
        );
        let r = &mut self.record;
        r.stamp_ns = rx_ns;
        r.cycle = cycle;
        r.sample_time_s = dt;
        r.sensor.fresh = u8::from(newest.is_some());
        r.output.state = self.state as u8;
        r.output.status_flags = u32::from(status.mode == Mode::Command)
            | (u32::from(self.ramp.is_some()) << 1)
            | (u32::from(self.hold.is_some()) << 2);
        r.output.fault_flags = self.supervisor.fault().map_or(0, |f| f.kind.bit());
        r.output.joint_position_command = self.session.last_joint_command();
        r.timing.receive_to_send_ns = u32::try_from(response_ns).unwrap_or(u32::MAX);
        r.timing.compute_ns = u32::try_from(compute_ns).unwrap_or(u32::MAX);
        r.timing.period_ns = u32::try_from(period_ns).unwrap_or(u32::MAX);
        r.timing.deadline_misses = u32::try_from(self.deadline_misses).unwrap_or(u32::MAX);
        r.timing.log_drops = self.log_drops;
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) =
            self.channels.records.try_send(self.record)
        {
            self.log_drops += 1;
        }
        self.monitor.log_drops.store(self.log_drops, Relaxed);
        self.monitor
            .deadline_misses
            .store(self.deadline_misses, Relaxed);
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

    fn enter_command_mode(&mut self, q: [f64; 7]) {
        match Controller::new(self.robot, q, self.x_d) {
            Ok(c) => {
                if self.x_d.is_none() {
                    // `desired_pose.source = "start"`: the pose at the first entry stays x_d.
                    self.x_d = Some(c.x_d());
                }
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

    fn hold_deceleration(&self) -> f64 {
        self.supervisor.config().hold_deceleration
    }

    /// One command-mode cycle; returns the joint command (rad).
    fn command_cycle(
        &mut self,
        cycle: u64,
        q: [f64; 7],
        wrench_base: Wrench,
        sensor: SensorHealth,
        quality_ok: bool,
    ) -> [f64; 7] {
        let dt = self.dt();
        self.monitor.command_cycles.fetch_add(1, Relaxed);
        if self.hold.is_none() && !self.shutting_down {
            let pre = PreCheck {
                q_measured: q,
                wrench: wrench_base,
                sensor,
                quality_ok,
                fallback: false,
            };
            if let Some(f) = self.supervisor.check_inputs(cycle, &pre) {
                self.on_fault(f);
            } else if self.controller.is_some() {
                self.advance_ramp();
                let gains = self.gains;
                let input = ControlInput {
                    q_measured: q,
                    wrench_base,
                    dt,
                };
                let stepped = self.controller.as_mut().map(|c| c.step(&input, &gains));
                if let Some(out) = stepped {
                    match self
                        .supervisor
                        .check_command(cycle, &out, &self.last_qdot, dt)
                    {
                        Some(f) => self.on_fault(f),
                        None => {
                            self.set_state(RtState::Commanding);
                            self.track_step(&out.q_cmd);
                            self.last_command = out.q_cmd;
                            self.last_qdot = out.qdot_cmd;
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

    fn stop_when_still(&mut self) {
        if self.still_cycles == 1 && self.settings.krl == KrlChoice::Stanford {
            let _ = self.session.request_monitor_mode();
        }
        if self.still_cycles >= STOP_WAIT_CYCLES
            || (self.settings.krl == KrlChoice::Auto && self.still_cycles >= 2)
        {
            self.stop_requested = true;
        }
    }

    fn monitor_cycle(&mut self, status: &fri::CycleStatus) {
        if self.shutting_down {
            // Out of command mode (or never in it): done.
            self.stop_requested = true;
            return;
        }
        if self.supervisor.fault().is_none() {
            self.set_state(RtState::Monitor);
        }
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

    fn track_step(&mut self, next: &[f64; 7]) {
        let step = next
            .iter()
            .zip(&self.last_command)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let max = f64::from_bits(self.monitor.max_command_step_rad.load(Relaxed));
        if step > max || max.is_nan() {
            store_f64(&self.monitor.max_command_step_rad, step);
        }
    }

    fn on_fault(&mut self, fault: Fault) {
        self.latch(fault);
    }

    fn latch(&mut self, fault: Fault) {
        let latched = self.supervisor.latch(fault);
        if self.hold.is_none() {
            self.hold = Some(Hold::start(
                self.last_command,
                self.last_qdot,
                self.hold_deceleration(),
            ));
        }
        if self.monitor.fault_bits.load(Relaxed) == 0 {
            let m = &self.monitor;
            m.fault_bits.store(u64::from(latched.kind.bit()), Relaxed);
            m.fault_cycle.store(latched.cycle, Relaxed);
            store_f64(&m.fault_value, latched.value);
            store_f64(&m.fault_limit, latched.limit);
            let joint = match latched.kind {
                FaultKind::JointPosition(j)
                | FaultKind::JointVelocity(j)
                | FaultKind::JointAcceleration(j) => u64::from(j) + 1,
                _ => 0,
            };
            m.fault_joint.store(joint, Relaxed);
            m.faults_total.fetch_add(1, Relaxed);
            self.event(EventKind::Fault {
                flags: latched.kind.bit(),
            });
        }
        if !self.shutting_down {
            self.set_state(RtState::Fault);
        }
    }

    fn advance_ramp(&mut self) {
        let Some(mut ramp) = self.ramp else { return };
        ramp.done += 1;
        if ramp.done >= ramp.cycles {
            self.gains = ramp.to;
            self.ramp = None;
            self.monitor.ramping.store(0, Relaxed);
            return;
        }
        let s = f64::from(ramp.done) / f64::from(ramp.cycles);
        if let Ok(g) = Gains::new(blend(&ramp.from, ramp.to.spec(), s)) {
            self.gains = g;
        }
        self.ramp = Some(ramp);
    }

    fn poll_commands(&mut self) {
        while let Ok(command) = self.channels.commands.try_recv() {
            match command {
                RtCommand::Update {
                    gains,
                    safety,
                    ramp_s,
                } => {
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
                    self.monitor.gain_updates.fetch_add(1, Relaxed);
                    self.monitor
                        .ramping
                        .store(u64::from(self.ramp.is_some()), Relaxed);
                    let _ = self.channels.gains_back.try_send(old);
                }
                RtCommand::Tare { samples } => {
                    self.conditioner
                        .request_tare(samples, netft::TareTool::Attached);
                }
                RtCommand::ClearFault => self.clear_fault(),
                RtCommand::Shutdown => {
                    self.shutting_down = true;
                    self.set_state(RtState::Stopping);
                    if self.session.mode() == Mode::Monitor {
                        self.stop_requested = true;
                    }
                }
            }
        }
    }

    fn clear_fault(&mut self) {
        let Some(fault) = self.supervisor.clear() else {
            return;
        };
        self.conditioner.clear_fault();
        self.monitor.fault_bits.store(0, Relaxed);
        self.event(EventKind::FaultCleared {
            flags: fault.kind.bit(),
        });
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

    fn publish(&mut self, cycle: u64, x: &DualQuaternion, wrench: &Wrench) {
        let m = &self.monitor;
        if cycle.is_multiple_of(PERCENTILE_EVERY) {
            m.latency_p50_us
                .store(self.histogram.percentile_us(0.5), Relaxed);
            m.latency_p99_us
                .store(self.histogram.percentile_us(0.99), Relaxed);
            m.latency_p999_us
                .store(self.histogram.percentile_us(0.999), Relaxed);
        }
        m.latency_max_ns.store(self.histogram.max_ns(), Relaxed);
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

/// `(1 - s) a + s b` of every matrix and scalar (convex: SPD stays SPD); options from `b`.
fn blend(a: &control::GainSpec, b: &control::GainSpec, s: f64) -> control::GainSpec {
    let l = |x: f64, y: f64| (1.0 - s) * x + s * y;
    let mut out = *b;
    out.admittance.inertia = a.admittance.inertia * (1.0 - s) + b.admittance.inertia * s;
    out.admittance.mass = l(a.admittance.mass, b.admittance.mass);
    out.admittance.damping = a.admittance.damping * (1.0 - s) + b.admittance.damping * s;
    out.admittance.k_p = a.admittance.k_p * (1.0 - s) + b.admittance.k_p * s;
    out.admittance.k_phi = a.admittance.k_phi * (1.0 - s) + b.admittance.k_phi * s;
    out.inner.k_p = a.inner.k_p * (1.0 - s) + b.inner.k_p * s;
    out.inner.k_d = a.inner.k_d * (1.0 - s) + b.inner.k_d * s;
    out.inner.k_dis = l(a.inner.k_dis, b.inner.k_dis);
    out.limits.joint_velocity = a.limits.joint_velocity * (1.0 - s) + b.limits.joint_velocity * s;
    out.limits.joint_acceleration =
        a.limits.joint_acceleration * (1.0 - s) + b.limits.joint_acceleration * s;
    out.singularity.threshold = l(a.singularity.threshold, b.singularity.threshold);
    out.singularity.max_damping = l(a.singularity.max_damping, b.singularity.max_damping);
    out
}

/// The netft conditioner's settings from the configuration. The output frame is the
/// effector (tool centre point), so the torque is about the point the controller uses.
fn conditioner_config(settings: &RtSettings) -> netft::ConditionerConfig {
    let c = &settings.config;
    let s = &c.sensor;
    let mut cc = netft::ConditionerConfig::new(settings.calibration);
    cc.tool = netft::ToolLoad {
        mass: s.tool_mass_kg,
        centre_of_mass: s.tool_com_m,
    };
    // Sensor in the flange, then in the TCP: R_ES = R_FT^T R_FS, p_ES = R_FT^T (p_FS - p_FT).
    let tool = c.robot.tool;
    let r_ft = tool.rotation().rotation_matrix();
    let r_fs = s.mount_rotation.rotation_matrix();
    cc.mount = netft::SensorMount {
        rotation: Rotation3::from_matrix_unchecked(r_ft.transpose() * r_fs),
        translation: r_ft.transpose() * (s.mount_translation_m - tool.translation()),
    };
    let k = &s.conditioning;
    cc.low_pass_cutoff_hz = k.low_pass_cutoff_hz;
    let mode = match k.deadband_mode {
        crate::config::DeadbandMode::Shrink => netft::DeadbandMode::Shrink,
        crate::config::DeadbandMode::Zero => netft::DeadbandMode::Zero,
    };
    cc.deadband = (k.deadband_force_n > 0.0 || k.deadband_torque_nm > 0.0)
        .then(|| netft::Deadband::uniform(k.deadband_force_n, k.deadband_torque_nm, mode));
    cc.over_range_ratio = s.over_range_ratio;
    cc.stale_after_cycles = s.stale_after_cycles(c.robot.sample_time_s);
    cc
}
