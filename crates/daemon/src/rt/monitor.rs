//! What the RT thread publishes for the side thread (status, watchdog, demo): plain atomics,
//! stored with `Relaxed` every cycle (no locks, no heap). Floats are stored as their bits.

use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

use super::core::CoreCounters;

/// Supervisor state codes (the log's `ControllerOutputs::state`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RtState {
    /// Before the first measurement.
    Starting = 0,
    /// Measurements arrive; the KRC is in monitor mode (the session mirrors).
    Monitor = 1,
    /// Command mode: the admittance controller drives the arm.
    Commanding = 2,
    /// A fault is latched: the command decelerates to a hold.
    Fault = 3,
    /// Shutting down: decelerating to a hold, then leaving command mode.
    Stopping = 4,
    /// The loop has ended.
    Stopped = 5,
}

impl RtState {
    /// From the stored code.
    pub fn from_code(code: u64) -> Self {
        match code {
            1 => Self::Monitor,
            2 => Self::Commanding,
            3 => Self::Fault,
            4 => Self::Stopping,
            5 => Self::Stopped,
            _ => Self::Starting,
        }
    }

    /// The state's name as status and the journal show it (`commanding`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Starting => "starting",
            Self::Monitor => "monitor",
            Self::Commanding => "commanding",
            Self::Fault => "fault",
            Self::Stopping => "stopping",
            Self::Stopped => "stopped",
        }
    }
}

macro_rules! monitor {
    ($($(#[$doc:meta])* $name:ident),* $(,)?) => {
        /// Counters and latest values of the RT loop.
        #[derive(Debug, Default)]
        pub struct Monitor {
            $($(#[$doc])* pub $name: AtomicU64,)*
            /// The desired pose and measured joints of the last cycle.
            pub pose: PoseCell,
        }

        /// A consistent-enough copy of [`Monitor`] (each field read once).
        #[derive(Debug, Clone, Copy, Default, serde::Serialize)]
        pub struct MonitorSnapshot {
            $($(#[$doc])* pub $name: u64,)*
        }

        impl Monitor {
            /// Reads every field.
            pub fn snapshot(&self) -> MonitorSnapshot {
                MonitorSnapshot { $($name: self.$name.load(Relaxed),)* }
            }
        }
    };
}

monitor! {
    /// Fresh measurements processed (the heartbeat).
    cycles,
    /// `intf.timestamp` of the last measurement (f64 bits), s, KRC clock.
    krc_time_s,
    /// [`RtState`] code.
    state,
    /// `intf.state` of the last measurement.
    fri_state,
    /// `intf.quality` of the last measurement.
    fri_quality,
    /// Cycles in command mode.
    command_cycles,
    /// Latched fault bits (0: none).
    fault_bits,
    /// Cycle of the latched fault.
    fault_cycle,
    /// Value of the latched fault (f64 bits).
    fault_value,
    /// Limit of the latched fault (f64 bits).
    fault_limit,
    /// Joint of a joint fault + 1 (0: not a joint fault).
    fault_joint,
    /// Faults latched since start.
    faults_total,
    /// Response time (kernel receive to send) p50, µs.
    latency_p50_us,
    /// p99, µs.
    latency_p99_us,
    /// p99.9, µs.
    latency_p999_us,
    /// Maximum, ns.
    latency_max_ns,
    /// Responses later than the sample time, plus measurements lost in transit.
    deadline_misses,
    /// Receive timeouts (no measurement within 4 sample times).
    receive_timeouts,
    /// Measurements lost (gaps in sendSeqCount).
    lost_measurements,
    /// Duplicated or reordered measurements (not answered).
    stale_measurements,
    /// Measurements skipped unanswered because a newer one was already queued behind them
    /// (after a stall or at start: answering an old measurement is useless to the KRC).
    backlog_skipped,
    /// Cycles rehearsed on copies before their measurement arrived (cache warming).
    rehearsals,
    /// FRI datagrams from a foreign source (not the session's KRC).
    foreign_fri,
    /// Of those, from senders beyond the 8 tracked by address.
    foreign_fri_unlisted,
    /// The source port the session is locked to (0: none yet, or released at a silence).
    robot_source_port,
    /// Gaps in the RT thread's own schedule longer than any of its waits.
    stalls,
    /// Length of the last stall, ms.
    last_stall_ms,
    /// Cycle index at the last stall.
    last_stall_cycle,
    /// Measurements that arrived less than half a sample time after the one before.
    early_arrivals,
    /// Measurements that arrived more than 1.5 sample times (per measurement the KRC
    /// counts) after the one before.
    late_arrivals,
    /// FRI datagrams that failed to parse.
    malformed_fri,
    /// RDT datagrams from a foreign source.
    foreign_netft,
    /// RDT datagrams that failed to parse.
    malformed_netft,
    /// RDT records lost (sequence gaps).
    sensor_losses,
    /// Cycles without a new RDT record.
    sensor_held_cycles,
    /// Cycle records dropped because the log channel was full.
    log_drops,
    /// Events the RT thread could not hand to the side thread (its channel full): not in
    /// the log, so a replay cannot apply a lost command event.
    events_dropped,
    /// Gain sets applied (reloads whose ramp started).
    gain_updates,
    /// A gain ramp is in progress (1/0).
    ramping,
    /// Tares completed.
    tares,
    /// `realtime.answer = "ahead"`: cycles answered with the command prepared in the cycle
    /// before (the others in command mode were answered on arrival).
    answered_ahead,
    /// Translation of x from x_d, base x/y/z (f64 bits), m.
    displacement_x,
    /// y.
    displacement_y,
    /// z.
    displacement_z,
    /// Rotation angle of x from x_d (f64 bits), rad.
    rotation_rad,
    /// Conditioned force in the base frame, x/y/z (f64 bits), N.
    force_x,
    /// y.
    force_y,
    /// z.
    force_z,
    /// Largest |p - p_d| seen in command mode (f64 bits), m.
    max_displacement_m,
    /// |F| (N) when the largest displacement was seen (f64 bits).
    force_at_max_n,
    /// Largest joint command step between two cycles (f64 bits), rad.
    max_command_step_rad,
    /// Sensor link: 1 while valid RDT records arrive, 0 while waiting for them.
    sensor_streaming,
    /// While waiting: since when (the last record, or the first start request), ns since the
    /// epoch, session clock ([`super::sys::session_ns`]).
    sensor_waiting_since_ns,
    /// RDT start requests sent (the first at startup, then while no record arrives).
    sensor_start_requests,
    /// When the last valid RDT record arrived, ns since the epoch (0: none yet).
    sensor_last_record_ns,
    /// Times the RDT stream came back after it had stopped.
    sensor_stream_restarts,
    /// 1 while no measurement has come from the robot for more than
    /// `ROBOT_SILENT_PERIODS` sample times.
    robot_silent,
    /// Kernel receive time of the last measurement from the robot, ns since the epoch (0:
    /// none yet).
    last_measurement_ns,
    /// Robot silences since start.
    robot_silences,
    /// Far `sendSeqCount` jumps the KRC's stream continued from (after a silence, a KRC
    /// restart), each counted once.
    fri_resyncs,
    /// Single measurements far off the KRC's stream (a copy re-sent late, a lone jump), each
    /// counted once and not answered.
    stray_measurements,
    /// Motion of the desired pose: 0 idle, 1 moving, 2 stopping, 3 streaming.
    motion_activity,
    /// Its source: 0 none, 1 move, 2 trajectory, 3 stream.
    motion_source,
    /// Plan id (streams: samples taken).
    motion_id,
    /// Time since the plan started (f64 bits), s.
    motion_elapsed_s,
    /// The plan's duration (f64 bits), s.
    motion_duration_s,
    /// Target translation, base x/y/z (f64 bits), m.
    motion_target_x,
    /// y.
    motion_target_y,
    /// z.
    motion_target_z,
    /// Plans started.
    motion_plans_started,
    /// Plans that reached their last waypoint.
    motion_plans_finished,
    /// Id of the last plan that reached its last waypoint (0: none).
    motion_last_finished,
    /// Plans the RT thread refused (it had left command mode, another motion started first).
    motion_plans_refused,
    /// Motions ended by a fault.
    motion_faulted,
    /// The RT thread's last refusal: kind code (1 not commanding, 2 busy, 3 stream stopped,
    /// 4 invalid) << 32 | the input's id; 0: none.
    motion_last_refusal,
    /// Streamed samples taken.
    stream_taken,
    /// Samples the RT thread refused: not commanding.
    stream_not_commanding,
    /// Samples refused: a move or trajectory runs.
    stream_busy,
    /// Samples refused: the stream was stopped and has not paused.
    stream_stopped,
    /// Samples refused: not unit (the RT thread's own check).
    stream_invalid,
}

/// The desired pose, the measured joints and the wrench of the last cycle, published together (a
/// sequence lock: the side thread reads both from the same cycle or retries).
#[derive(Debug, Default)]
pub struct PoseCell {
    sequence: AtomicU64,
    x_d: [AtomicU64; 8],
    q: [AtomicU64; 7],
    wrench: [AtomicU64; 6],
}

/// What [`PoseCell`] holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PublishedPose {
    /// Desired pose, `[P; D]` coefficients, base frame.
    pub x_d: [f64; 8],
    /// Measured joints, rad.
    pub q: [f64; 7],
    /// Conditioned wrench, base frame: force N, torque Nm.
    pub wrench: [f64; 6],
}

impl PoseCell {
    /// Stores both (RT thread only: one writer).
    pub fn store(&self, x_d: &[f64; 8], q: &[f64; 7], wrench: &[f64; 6]) {
        use std::sync::atomic::{Ordering::Release, fence};
        let s = self.sequence.load(Relaxed);
        self.sequence.store(s.wrapping_add(1), Relaxed);
        fence(Release);
        for (a, v) in self.x_d.iter().zip(x_d) {
            store_f64(a, *v);
        }
        for (a, v) in self.q.iter().zip(q) {
            store_f64(a, *v);
        }
        for (a, v) in self.wrench.iter().zip(wrench) {
            store_f64(a, *v);
        }
        self.sequence.store(s.wrapping_add(2), Release);
    }

    /// Both from the same store; `None` before the first, or when 16 tries all overlapped a
    /// store (never seen: a store takes nanoseconds).
    pub fn load(&self) -> Option<PublishedPose> {
        use std::sync::atomic::{Ordering::Acquire, fence};
        for _ in 0..16 {
            let before = self.sequence.load(Acquire);
            if before == 0 {
                return None;
            }
            let x_d = self.x_d.each_ref().map(|a| f64_of(a.load(Relaxed)));
            let q = self.q.each_ref().map(|a| f64_of(a.load(Relaxed)));
            let wrench = self.wrench.each_ref().map(|a| f64_of(a.load(Relaxed)));
            fence(Acquire);
            if before.is_multiple_of(2) && self.sequence.load(Relaxed) == before {
                return Some(PublishedPose { x_d, q, wrench });
            }
            std::hint::spin_loop();
        }
        None
    }
}

impl Monitor {
    /// Publishes the counters and latest values the cycle core owns (the RT shell calls it
    /// after every measurement and command; the other fields are the shell's own).
    pub fn publish_core(&self, c: &CoreCounters) {
        self.cycles.store(c.cycle, Relaxed);
        self.state.store(c.state as u64, Relaxed);
        store_f64(&self.krc_time_s, c.krc_time_s);
        self.fri_state.store(u64::from(c.fri_state), Relaxed);
        self.fri_quality.store(u64::from(c.fri_quality), Relaxed);
        self.command_cycles.store(c.command_cycles, Relaxed);
        self.fault_bits.store(u64::from(c.fault.bits), Relaxed);
        self.fault_cycle.store(c.fault.cycle, Relaxed);
        store_f64(&self.fault_value, c.fault.value);
        store_f64(&self.fault_limit, c.fault.limit);
        self.fault_joint.store(c.fault.joint, Relaxed);
        self.faults_total.store(c.faults_total, Relaxed);
        self.lost_measurements.store(c.lost_measurements, Relaxed);
        self.stale_measurements.store(c.stale_measurements, Relaxed);
        self.stray_measurements.store(c.stray_measurements, Relaxed);
        self.fri_resyncs.store(c.fri_resyncs, Relaxed);
        self.sensor_held_cycles.store(c.sensor_held_cycles, Relaxed);
        self.gain_updates.store(c.gain_updates, Relaxed);
        self.ramping.store(u64::from(c.ramping), Relaxed);
        self.tares.store(c.tares, Relaxed);
        self.answered_ahead.store(c.answered_ahead, Relaxed);
        let [x, y, z] = c.displacement_m;
        store_f64(&self.displacement_x, x);
        store_f64(&self.displacement_y, y);
        store_f64(&self.displacement_z, z);
        store_f64(&self.rotation_rad, c.rotation_rad);
        let [x, y, z] = c.force_n;
        store_f64(&self.force_x, x);
        store_f64(&self.force_y, y);
        store_f64(&self.force_z, z);
        store_f64(&self.max_displacement_m, c.max_displacement_m);
        store_f64(&self.force_at_max_n, c.force_at_max_n);
        store_f64(&self.max_command_step_rad, c.max_command_step_rad);
        let m = &c.motion;
        self.motion_activity.store(u64::from(m.activity), Relaxed);
        self.motion_source.store(u64::from(m.source), Relaxed);
        self.motion_id.store(u64::from(m.id), Relaxed);
        store_f64(&self.motion_elapsed_s, m.elapsed_s);
        store_f64(&self.motion_duration_s, m.duration_s);
        let [x, y, z] = m.target_m;
        store_f64(&self.motion_target_x, x);
        store_f64(&self.motion_target_y, y);
        store_f64(&self.motion_target_z, z);
        self.motion_plans_started.store(m.plans_started, Relaxed);
        self.motion_plans_finished.store(m.plans_finished, Relaxed);
        self.motion_last_finished
            .store(u64::from(m.last_finished), Relaxed);
        self.motion_plans_refused.store(m.plans_refused, Relaxed);
        self.motion_faulted.store(m.motions_faulted, Relaxed);
        let refusal = m.last_refusal.map_or(0, |(kind, id)| {
            let code: u64 = match kind {
                super::core::MotionRefusalKind::NotCommanding => 1,
                super::core::MotionRefusalKind::Busy => 2,
                super::core::MotionRefusalKind::StreamStopped => 3,
                super::core::MotionRefusalKind::Invalid => 4,
            };
            code << 32 | u64::from(id)
        });
        self.motion_last_refusal.store(refusal, Relaxed);
        self.stream_taken.store(m.samples_taken, Relaxed);
        self.stream_not_commanding
            .store(m.samples_not_commanding, Relaxed);
        self.stream_busy.store(m.samples_busy, Relaxed);
        self.stream_stopped.store(m.samples_stopped, Relaxed);
        self.stream_invalid.store(m.samples_invalid, Relaxed);
    }
}

/// Stores an f64.
pub fn store_f64(a: &AtomicU64, v: f64) {
    a.store(v.to_bits(), Relaxed);
}

/// Reads an f64 stored with [`store_f64`].
pub fn f64_of(bits: u64) -> f64 {
    f64::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rt::core::PublishedFault;

    #[test]
    fn the_core_counters_land_in_their_own_fields() {
        let c = CoreCounters {
            cycle: 11,
            state: RtState::Fault,
            krc_time_s: 1.5,
            fri_state: 2,
            fri_quality: 3,
            command_cycles: 12,
            fault: PublishedFault {
                bits: 2,
                cycle: 13,
                value: 0.25,
                limit: 0.125,
                joint: 4,
            },
            faults_total: 14,
            lost_measurements: 15,
            stale_measurements: 16,
            stray_measurements: 17,
            fri_resyncs: 18,
            sensor_held_cycles: 19,
            gain_updates: 20,
            ramping: true,
            tares: 21,
            answered_ahead: 22,
            displacement_m: [0.1, 0.2, 0.3],
            rotation_rad: 0.4,
            force_n: [1.0, 2.0, 3.0],
            max_displacement_m: 0.5,
            force_at_max_n: 4.0,
            max_command_step_rad: 0.01,
            motion: crate::rt::core::MotionCounters::default(),
        };
        let m = Monitor::default();
        m.publish_core(&c);
        let s = m.snapshot();
        assert_eq!(s.cycles, 11);
        assert_eq!(RtState::from_code(s.state), RtState::Fault);
        assert_eq!(f64_of(s.krc_time_s), 1.5);
        assert_eq!((s.fri_state, s.fri_quality, s.command_cycles), (2, 3, 12));
        assert_eq!((s.fault_bits, s.fault_cycle, s.fault_joint), (2, 13, 4));
        assert_eq!(
            (f64_of(s.fault_value), f64_of(s.fault_limit)),
            (0.25, 0.125)
        );
        assert_eq!((s.faults_total, s.lost_measurements), (14, 15));
        assert_eq!((s.stale_measurements, s.stray_measurements), (16, 17));
        assert_eq!((s.fri_resyncs, s.sensor_held_cycles), (18, 19));
        assert_eq!((s.gain_updates, s.ramping, s.tares), (20, 1, 21));
        assert_eq!(s.answered_ahead, 22);
        let d = [s.displacement_x, s.displacement_y, s.displacement_z].map(f64_of);
        assert_eq!(d, [0.1, 0.2, 0.3]);
        assert_eq!(f64_of(s.rotation_rad), 0.4);
        assert_eq!(
            [s.force_x, s.force_y, s.force_z].map(f64_of),
            [1.0, 2.0, 3.0]
        );
        assert_eq!(f64_of(s.max_displacement_m), 0.5);
        assert_eq!(f64_of(s.force_at_max_n), 4.0);
        assert_eq!(f64_of(s.max_command_step_rad), 0.01);
        assert_eq!(s.rehearsals, 0, "the shell's own fields are left alone");
    }
}
