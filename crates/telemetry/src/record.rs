//! The per-cycle record the RT thread fills and pushes, and the events it raises.
//!
//! Everything here is `Copy`, fixed-size and made of plain arrays, so the RT thread can build
//! it on the stack and `try_send` it through a bounded channel without touching the heap, and
//! so this crate depends on no controller or protocol crate. Inputs are kept exactly as the
//! controller saw them (FRI `f32` as received, raw sensor counts as `i32`, computed values as
//! `f64`), because `replay --verify` feeds them back to the controller and compares bit for bit.

/// Joint count of the LWR4+.
pub const JOINTS: usize = 7;

/// The FRI measurement fields the daemon reads, exactly as received (`f32` is the wire type).
///
/// Joint order is the FRI order A1, A2, E1, A3, A4, A5, A6.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FriInputs {
    /// Header `sendSeqCount` of the measurement.
    pub send_seq: u16,
    /// Header `reflSeqCount` of the measurement.
    pub refl_seq: u16,
    /// `intf.timestamp`, s, KRC clock.
    pub timestamp: f32,
    /// `intf.state` (1 = monitor, 2 = command).
    pub state: u16,
    /// `intf.quality` (0 = unacceptable .. 3 = perfect).
    pub quality: u16,
    /// `intf.desiredMsrSampleTime`, s.
    pub desired_msr_sample_time: f32,
    /// `intf.desiredCmdSampleTime`, s.
    pub desired_cmd_sample_time: f32,
    /// `intf.stat.answerRate`, 0..1.
    pub answer_rate: f32,
    /// `intf.stat.latency`, s.
    pub latency: f32,
    /// `intf.stat.jitter`, s.
    pub jitter: f32,
    /// `intf.stat.missRate`, 0..1.
    pub miss_rate: f32,
    /// `intf.stat.missCounter`.
    pub miss_counter: u32,
    /// `robot.power`, one bit per drive.
    pub power: u16,
    /// `robot.control` (`FRI_CTRL`).
    pub control: u16,
    /// `robot.error`, one bit per drive.
    pub error: u16,
    /// `robot.warning`, one bit per drive.
    pub warning: u16,
    /// `data.msrJntPos`, rad.
    pub msr_jnt_pos: [f32; JOINTS],
    /// `data.cmdJntPos` (commanded before FRI), rad.
    pub cmd_jnt_pos: [f32; JOINTS],
    /// `data.cmdJntPosFriOffset` (offset due to FRI), rad.
    pub cmd_jnt_pos_fri_offset: [f32; JOINTS],
    /// `data.msrJntTrq`, Nm.
    pub msr_jnt_trq: [f32; JOINTS],
    /// `data.estExtJntTrq`, Nm.
    pub est_ext_jnt_trq: [f32; JOINTS],
    /// `data.estExtTcpFT` as on the wire: [Fx, Fy, Fz, Tz, Ty, Tx], N and Nm, task frame.
    pub est_ext_tcp_ft: [f32; 6],
    /// KRL exchange `krl.realData` (`$FRI_TO_REA`).
    pub krl_real: [f32; 16],
    /// KRL exchange `krl.intData` (`$FRI_TO_INT`).
    pub krl_int: [i32; 16],
    /// KRL exchange `krl.boolData` (`$FRI_TO_BOOL`), one bit per flag.
    pub krl_bool: u16,
}

/// The Net F/T sample the cycle used, raw, plus the conditioned wrench the controller got.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SensorInputs {
    /// RDT sequence number of the newest record drained this cycle.
    pub rdt_sequence: u32,
    /// Sensor-internal F/T sequence number of that record.
    pub ft_sequence: u32,
    /// RDT status word.
    pub status: u32,
    /// Raw counts [Fx, Fy, Fz, Tx, Ty, Tz] in the sensor frame.
    pub counts: [i32; 6],
    /// 1 when a new record arrived this cycle, 0 when the previous one was reused.
    pub fresh: u8,
    /// Records lost since the session started (sequence gaps), cumulative.
    pub lost_total: u32,
    /// Conditioned external wrench the controller used: [fx, fy, fz, τx, τy, τz], N and Nm,
    /// in the reference frame r (tared, tool gravity removed, filtered).
    pub wrench: [f64; 6],
}

/// What the controller produced this cycle. Poses are unit dual quaternions as `vec8`
/// (`[P.w, P.x, P.y, P.z, D.w, D.x, D.y, D.z]`, DQ Robotics layout) in the robot base frame;
/// twists and logarithms are `vec6` (`[P.x, P.y, P.z, D.x, D.y, D.z]`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerOutputs {
    /// Supervisor/controller state code (the daemon's enumeration).
    pub state: u8,
    /// Status bits (command mode, saturation, ...; the daemon's assignment).
    pub status_flags: u32,
    /// Latched fault bits (0 = no fault; the daemon's assignment).
    pub fault_flags: u32,
    /// Joint position command sent (before narrowing to `f32`), rad.
    pub joint_position_command: [f64; JOINTS],
    /// Measured pose x, from forward kinematics of the measured joints.
    pub x: [f64; 8],
    /// Reference pose x_r (state of the admittance loop).
    pub x_r: [f64; 8],
    /// Desired pose x_d.
    pub x_d: [f64; 8],
    /// y_d^r = log(x_r* x_d) (switched), `vec6`.
    pub y_d_r: [f64; 6],
    /// y_tilde = log(x* x_r) (switched), `vec6`.
    pub y_tilde: [f64; 6],
    /// Reference twist zeta_rd^r, `vec6`.
    pub zeta: [f64; 6],
    /// Second derivative of x_r, `vec8`.
    pub x_r_ddot: [f64; 8],
    /// Inner-loop joint input u, rad/s².
    pub u: [f64; JOINTS],
    /// Stored energy E = K + U of the admittance (Theorem 2), J.
    pub energy: f64,
}

/// Timings and counters measured by the RT loop (wall clock; not controller inputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleTiming {
    /// From the measurement's receive to the command's send, ns.
    pub receive_to_send_ns: u32,
    /// Controller step alone, ns.
    pub compute_ns: u32,
    /// Since the previous measurement's receive, ns.
    pub period_ns: u32,
    /// Deadline misses since the session started, cumulative.
    pub deadline_misses: u32,
    /// Records the RT thread could not push to the logger (channel full), cumulative. The next
    /// record that gets through carries the count, so the writer can log the loss.
    pub log_drops: u64,
}

/// One control cycle: every input the controller used and everything it produced.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CycleRecord {
    /// Receive time of the measurement, epoch ns (a monotonic clock plus an offset taken once
    /// per session, so it never steps back). Used as MCAP log and publish time.
    pub stamp_ns: u64,
    /// Cycle index since the session started.
    pub cycle: u64,
    /// Sample time the controller integrated with, s.
    pub sample_time_s: f64,
    /// The FRI measurement.
    pub fri: FriInputs,
    /// The force/torque sensor.
    pub sensor: SensorInputs,
    /// The controller's outputs.
    pub output: ControllerOutputs,
    /// Timings and loss counters.
    pub timing: CycleTiming,
}

impl CycleRecord {
    /// Measured joint angles widened to `f64` (exact: every `f32` is an `f64`), rad.
    pub fn measured_joints(&self) -> [f64; JOINTS] {
        self.fri.msr_jnt_pos.map(f64::from)
    }
}

/// Something that happened, as the RT thread or the side thread reports it. `Copy` and
/// fixed-size so the RT thread can raise it without allocating.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// When, epoch ns (same clock as [`CycleRecord::stamp_ns`]).
    pub stamp_ns: u64,
    /// Cycle during which it happened.
    pub cycle: u64,
    /// What happened.
    pub kind: EventKind,
}

/// What a [`MotionInput`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MotionInputKind {
    /// One waypoint of a move or trajectory (`index` of `count`; the plan starts at the last).
    Waypoint = 1,
    /// `dq-admittance stop`.
    Stop = 2,
    /// A streamed sample taken by the RT thread.
    StreamSample = 3,
}

/// An input that moves the desired pose, as the RT thread applied it between two cycles:
/// replay applies it at the same boundary. Logged on `/lwr/motion_input`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionInput {
    /// Cycles processed before it was applied.
    pub after_cycles: u64,
    /// What it is.
    pub kind: MotionInputKind,
    /// Source code of the motion (1 move, 2 trajectory, 3 stream).
    pub source: u8,
    /// The plan replaces a running motion.
    pub replace: bool,
    /// Plan id (waypoints), or the stream's sequence number (samples).
    pub id: u32,
    /// Waypoint index, from 0.
    pub index: u16,
    /// Waypoints in the plan.
    pub count: u16,
    /// Waypoint: time from the plan's start, s (NaN: the shortest the limits allow).
    /// Sample: the sender's time, s.
    pub time_s: f64,
    /// Pose, unit dual quaternion `[P.w, P.x, P.y, P.z, D.w, D.x, D.y, D.z]`, base frame.
    pub pose: [f64; 8],
    /// Sample: its twist `[ωx, ωy, ωz, vx, vy, vz]` (rad/s, m/s, base frame), if it had one.
    pub twist: Option<[f64; 6]>,
}

/// The kinds of [`Event`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// `intf.state` changed (1 = monitor, 2 = command).
    FriStateChanged {
        /// Previous value.
        from: u16,
        /// New value.
        to: u16,
    },
    /// `intf.quality` changed.
    FriQualityChanged {
        /// Previous value.
        from: u16,
        /// New value.
        to: u16,
    },
    /// The controller/supervisor state changed.
    ControllerStateChanged {
        /// Previous state code.
        from: u8,
        /// New state code.
        to: u8,
    },
    /// A fault latched. The writer adds a flight-recorder dump of the cycles before it.
    Fault {
        /// Fault bits now latched.
        flags: u32,
    },
    /// The operator cleared the faults.
    FaultCleared {
        /// Fault bits that were latched.
        flags: u32,
    },
    /// A config reload was accepted (`accepted = true`, the new text follows through
    /// `config_changed`) or refused.
    Reload {
        /// Whether the new config was taken.
        accepted: bool,
    },
    /// The wrench sensor was tared.
    Tare {
        /// New bias, [Fx, Fy, Fz, Tx, Ty, Tz], N and Nm, sensor frame.
        bias: [f64; 6],
    },
    /// Cycle records were lost before reaching the writer (written by the writer itself when
    /// it sees [`CycleTiming::log_drops`] grow or a gap in the cycle indices).
    RecordsLost {
        /// Records lost in this gap.
        lost: u64,
        /// Records lost since the session started.
        total: u64,
    },
    /// New gains taken over (ramped) between two cycles; their config is the next new
    /// `/lwr/config` snapshot.
    GainsApplied {
        /// Cycles processed before (replay applies it at the same boundary).
        after_cycles: u64,
        /// Length of the ramp, cycles.
        ramp_cycles: u32,
    },
    /// A tare was requested (`dq-admittance tare`).
    TareRequested {
        /// Cycles processed before.
        after_cycles: u64,
        /// Records to average.
        samples: u32,
    },
    /// `dq-admittance clear-fault` was received.
    ClearFaultRequested {
        /// Cycles processed before.
        after_cycles: u64,
    },
    /// SIGTERM or SIGINT was received.
    ShutdownRequested {
        /// Cycles processed before.
        after_cycles: u64,
    },
    /// No measurement from the robot for `after_ms` (the KRC went quiet, or the link did).
    RobotSilent {
        /// Time since the last measurement when the silence was noticed, ms.
        after_ms: u32,
    },
    /// Measurements from the robot again.
    RobotBack {
        /// How long none came, ms.
        silent_ms: u64,
    },
    /// No valid RDT record (at startup, or the stream stopped): the start request is being
    /// re-sent.
    SensorWaiting {
        /// Time since the last record when this was noticed, ms (0 at startup).
        after_ms: u32,
    },
    /// The sensor came back with another calibration than the one in use (a fault latches).
    CalibrationMismatch {
        /// Cycles processed before (replay applies it at the same boundary).
        after_cycles: u64,
        /// Counts per force and per torque in use.
        running: [f64; 2],
        /// Counts per force and per torque the box reported.
        found: [f64; 2],
    },
    /// Valid RDT records again.
    SensorStreaming {
        /// How long none came, ms.
        waited_ms: u64,
        /// Start requests sent since the daemon started.
        start_requests: u64,
    },
    /// Measurements arrived at another rate than the sample time they announce: the
    /// `arrival_rate` fault latches (replay applies it at the same boundary).
    ArrivalRate {
        /// Cycles processed before.
        after_cycles: u64,
        /// Mean time between measurements over the window checked, s.
        mean_period_s: f64,
        /// The sample time the measurements announce, s.
        announced_s: f64,
    },
    /// The RT thread was not running for longer than its schedule allows (the process was
    /// stopped, the machine stalled): the KRC saw no answer for that long.
    Stall {
        /// Time between two wake-ups of the RT thread, ms.
        gap_ms: u64,
        /// Sample times that passed without an answer.
        missed_cycles: u32,
    },
    /// The wall clock was stepped (NTP, chrony, an operator): log stamps are unaffected (they
    /// count on from the session's start), wall-clock times after it differ by the step.
    ClockStepped {
        /// The step, s (positive: the wall clock jumped forward).
        step_s: f64,
    },
    /// FRI datagrams from an address that is not the session's KRC.
    ForeignSender {
        /// The sender's IPv4 address (0.0.0.0 for an IPv6 sender).
        ip: [u8; 4],
        /// Its port.
        port: u16,
        /// Datagrams from it so far.
        datagrams: u64,
    },
    /// An input to the motion of the desired pose (written on `/lwr/motion_input`, not on
    /// `/lwr/events`).
    MotionInput(MotionInput),
    /// Events the RT thread could not hand to the logger (its channel was full), written
    /// as soon as there was room again: a command among them (a reload, a tare, a motion
    /// input) is missing from the log, so a replay cannot verify past this point.
    EventsLost {
        /// Events lost since the last such report.
        lost: u64,
        /// Events lost since the session started.
        total: u64,
    },
    /// The motion of the desired pose changed.
    Motion {
        /// What happened: 1 started, 2 finished, 3 refused by the RT thread, 4 stream
        /// silent (braking), 5 at rest after a stop, 6 ended by a fault.
        change: u8,
        /// Source code (1 move, 2 trajectory, 3 stream; 0 none).
        source: u8,
        /// Plan id (0 for a stream).
        id: u32,
    },
}

/// [`EventKind::Motion`] `change` codes.
pub mod motion_change {
    /// A plan started.
    pub const STARTED: u8 = 1;
    /// A plan reached its last waypoint.
    pub const FINISHED: u8 = 2;
    /// The RT thread refused a plan: not commanding, another motion running, or (a
    /// replacing plan) over the limits from where the brake ended.
    pub const REFUSED: u8 = 3;
    /// The stream went silent for its timeout: braking to rest.
    pub const STREAM_SILENT: u8 = 4;
    /// Braking ended at rest.
    pub const AT_REST: u8 = 5;
    /// A fault ended the motion.
    pub const FAULTED: u8 = 6;
}

impl EventKind {
    /// Wire code of the kind in `dq_admittance_msgs/msg/Event`.
    pub fn code(&self) -> u8 {
        match self {
            Self::FriStateChanged { .. } => 1,
            Self::FriQualityChanged { .. } => 2,
            Self::ControllerStateChanged { .. } => 3,
            Self::Fault { .. } => 4,
            Self::FaultCleared { .. } => 5,
            Self::Reload { .. } => 6,
            Self::Tare { .. } => 7,
            Self::RecordsLost { .. } => 8,
            Self::GainsApplied { .. } => 9,
            Self::TareRequested { .. } => 10,
            Self::ClearFaultRequested { .. } => 11,
            Self::ShutdownRequested { .. } => 12,
            Self::RobotSilent { .. } => 13,
            Self::RobotBack { .. } => 14,
            Self::SensorWaiting { .. } => 15,
            Self::SensorStreaming { .. } => 16,
            Self::CalibrationMismatch { .. } => 17,
            Self::ArrivalRate { .. } => 18,
            Self::Stall { .. } => 19,
            Self::ClockStepped { .. } => 20,
            Self::ForeignSender { .. } => 21,
            Self::MotionInput(_) => 22,
            Self::Motion { .. } => 23,
            Self::EventsLost { .. } => 24,
        }
    }

    /// `rcl_interfaces/msg/Log` level for `/rosout`.
    pub fn log_level(&self) -> u8 {
        match self {
            Self::Fault { .. } => crate::schemas::LOG_ERROR,
            Self::RecordsLost { .. } | Self::EventsLost { .. } => crate::schemas::LOG_WARN,
            Self::Reload { accepted: false } => crate::schemas::LOG_WARN,
            Self::RobotSilent { .. } | Self::SensorWaiting { .. } => crate::schemas::LOG_WARN,
            Self::CalibrationMismatch { .. } | Self::ArrivalRate { .. } => {
                crate::schemas::LOG_ERROR
            }
            Self::Stall { .. } | Self::ClockStepped { .. } | Self::ForeignSender { .. } => {
                crate::schemas::LOG_WARN
            }
            Self::FriQualityChanged { from, to } if to < from => crate::schemas::LOG_WARN,
            Self::Motion {
                change: motion_change::REFUSED | motion_change::FAULTED,
                ..
            } => crate::schemas::LOG_WARN,
            _ => crate::schemas::LOG_INFO,
        }
    }
}

impl core::fmt::Display for EventKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::FriStateChanged { from, to } => write!(f, "FRI state {from} -> {to}"),
            Self::FriQualityChanged { from, to } => write!(f, "FRI quality {from} -> {to}"),
            Self::ControllerStateChanged { from, to } => {
                write!(f, "controller state {from} -> {to}")
            }
            Self::Fault { flags } => write!(f, "fault latched: flags {flags:#010x}"),
            Self::FaultCleared { flags } => write!(f, "fault cleared: flags {flags:#010x}"),
            Self::Reload { accepted: true } => write!(f, "config reloaded"),
            Self::Reload { accepted: false } => write!(f, "config reload refused"),
            Self::Tare { bias } => write!(f, "sensor tared, bias {bias:?}"),
            Self::RecordsLost { lost, total } => {
                write!(
                    f,
                    "{lost} cycle records lost before the logger ({total} in total)"
                )
            }
            Self::GainsApplied {
                after_cycles,
                ramp_cycles,
            } => write!(
                f,
                "new gains applied after cycle {after_cycles}, ramped over {ramp_cycles} cycles"
            ),
            Self::TareRequested {
                after_cycles,
                samples,
            } => write!(
                f,
                "tare of {samples} samples requested after cycle {after_cycles}"
            ),
            Self::ClearFaultRequested { after_cycles } => {
                write!(f, "clear-fault requested after cycle {after_cycles}")
            }
            Self::ShutdownRequested { after_cycles } => {
                write!(f, "shutdown requested after cycle {after_cycles}")
            }
            Self::RobotSilent { after_ms } => {
                write!(f, "robot silent: no measurement for {after_ms} ms")
            }
            Self::RobotBack { silent_ms } => {
                write!(f, "robot back after {silent_ms} ms of silence")
            }
            Self::SensorWaiting { after_ms } => write!(
                f,
                "sensor waiting: no RDT record for {after_ms} ms, re-sending the start request"
            ),
            Self::CalibrationMismatch {
                after_cycles,
                running,
                found,
            } => write!(
                f,
                "sensor calibration changed after cycle {after_cycles}: counts per force {} -> {}, per torque {} -> {} (in use -> reported)",
                running[0], found[0], running[1], found[1]
            ),
            Self::SensorStreaming {
                waited_ms,
                start_requests,
            } => write!(
                f,
                "sensor streaming after {waited_ms} ms ({start_requests} start requests so far)"
            ),
            Self::ArrivalRate {
                after_cycles,
                mean_period_s,
                announced_s,
            } => write!(
                f,
                "measurements arrive every {:.3} ms on average, announcing a sample time of {:.3} ms (after cycle {after_cycles})",
                mean_period_s * 1e3,
                announced_s * 1e3
            ),
            Self::Stall {
                gap_ms,
                missed_cycles,
            } => write!(
                f,
                "RT thread stalled for {gap_ms} ms: {missed_cycles} cycles without an answer"
            ),
            Self::ClockStepped { step_s } => {
                write!(f, "wall clock stepped by {step_s:+.3} s")
            }
            Self::ForeignSender {
                ip: [a, b, c, d],
                port,
                datagrams,
            } => write!(
                f,
                "FRI datagrams from {a}.{b}.{c}.{d}:{port}, not the session's KRC ({datagrams} so far)"
            ),
            Self::MotionInput(m) => match m.kind {
                MotionInputKind::Waypoint => write!(
                    f,
                    "motion {} waypoint {} of {} after cycle {}",
                    m.id,
                    m.index + 1,
                    m.count,
                    m.after_cycles
                ),
                MotionInputKind::Stop => write!(f, "stop requested after cycle {}", m.after_cycles),
                MotionInputKind::StreamSample => {
                    write!(f, "stream sample {} after cycle {}", m.id, m.after_cycles)
                }
            },
            Self::EventsLost { lost, total } => write!(
                f,
                "{lost} events lost before the logger ({total} in total): a command among them cannot be replayed"
            ),
            Self::Motion { change, source, id } => {
                let what = match source {
                    1 => "move",
                    2 => "trajectory",
                    3 => "stream",
                    _ => "motion",
                };
                match *change {
                    motion_change::STARTED => write!(f, "{what} {id} started"),
                    motion_change::FINISHED => write!(f, "{what} {id} reached its target"),
                    motion_change::REFUSED => write!(
                        f,
                        "{what} {id} refused by the RT thread (not commanding, another motion running, or, replacing one, over the limits from where the brake ended: status motion.last_refusal says which)"
                    ),
                    motion_change::STREAM_SILENT => {
                        write!(f, "stream silent: the desired pose brakes to rest")
                    }
                    motion_change::AT_REST => write!(f, "the desired pose is at rest"),
                    motion_change::FAULTED => write!(f, "{what} {id} ended by a fault"),
                    other => write!(f, "{what} {id}: motion change {other}"),
                }
            }
        }
    }
}
