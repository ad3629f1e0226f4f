//! The emulated KRC2lr, sans-IO: builds a measurement each cycle, judges each answer, keeps
//! the statistics and quality, runs the KRL program, enforces the rules the real KRC is known
//! to enforce (docs/protocols.md, "Modes, mirroring, entry and fallback") and falls back to
//! monitor mode on a violation. Time is passed in (simulated seconds in lockstep, monotonic
//! seconds since start otherwise).
//!
//! One cycle, as the I/O layer drives it:
//!
//! ```text
//! let target = krc.begin_cycle(now);            // close the last MSR's books, KRL, fallbacks
//! let arm = world.step(sample_time, &target);
//! let len = krc.build_measurement(now, arm, &mut buf);   // send buf[..len]
//! ... krc.on_datagram(now, &bytes) for every datagram that arrives before the next cycle
//! ```

pub mod events;
pub mod krl;
pub mod stats;

use dq::{DualQuaternion, Vector7};
use fri::geometry::{
    frame_from_parts, frame_is_rigid, jacobian_xyz_to_wire, mass_matrix_to_wire, xyz_to_zyx,
};
use fri::session::mirroring_error;
use fri::{
    CmdFlags, Command, FriError, FriQuality, FriState, InterfaceState, KrcSequencer, KrlData,
    Measurement, RobotData, RobotState,
};
use kinematics::{JointLimits, Lwr4};
use serde::Serialize;

pub use events::{EventQueue, KrcEvent, Violation};
pub use krl::{KrlCall, KrlProgram};
pub use stats::{AnswerWindow, WINDOW, WindowStats};

use crate::config::{EmulatorConfig, QualityConfig};
use crate::world::ArmState;

/// All drives powered (one bit per drive).
pub const POWER_ALL_DRIVES: u16 = 0x7F;

/// Measurements still sent after friClose so the remote sees the "closed" word.
pub const CLOSE_LINGER_CYCLES: u32 = 10;

/// Flags the emulated joint strategies execute (joint position; the impedance extras are
/// accepted and ignored by the position-controlled arm model).
pub const EXECUTED_FLAGS: u32 = 0x0035;

/// Counters for the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct KrcCounters {
    /// Measurements built.
    pub measurements: u64,
    /// Answers to the latest measurement, in time.
    pub answers_on_time: u64,
    /// Measurements without an answer in time.
    pub misses: u64,
    /// Answers to an older measurement (discarded).
    pub late_answers: u64,
    /// Second answers to the same measurement (discarded).
    pub duplicate_answers: u64,
    /// Answers reflecting a counter never sent (discarded).
    pub unmatched_answers: u64,
    /// Datagrams that do not parse as a command.
    pub malformed: u64,
    /// Answers in command mode applied to the arm.
    pub commands_applied: u64,
    /// Monitor-mode answers that did not mirror.
    pub mirror_violations: u64,
    /// Entries into command mode.
    pub command_entries: u64,
    /// friStart calls refused.
    pub refused_starts: u64,
    /// Command mode ended by a violation.
    pub fallbacks: u64,
    /// Command mode ended by friStop.
    pub stops: u64,
}

/// How an incoming datagram was taken.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Receipt {
    /// Command mode: the joint command was accepted.
    Applied,
    /// Monitor mode: a valid answer (mirroring or not; see the counters).
    Monitor,
    /// Command mode: refused; the KRC fell back to monitor mode.
    Rejected(Violation),
    /// Answer to an older measurement.
    Late,
    /// Second answer to the latest measurement.
    Duplicate,
    /// Reflects a counter the KRC never sent.
    Unmatched,
    /// Not a command datagram.
    Malformed(FriError),
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Outstanding {
    seq: u16,
    sent_at: f64,
    answered: bool,
    latency: f64,
}

/// Limits and settings the KRC needs each cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Settings {
    sample_time_s: f64,
    quality: QualityConfig,
    max_misses: u32,
    mirror_tolerance: f64,
    cart_tolerance: f64,
    lower: Vector7,
    upper: Vector7,
    velocity: Vector7,
    temperature: f32,
}

/// The emulated controller.
#[derive(Debug, Clone)]
pub struct Krc {
    s: Settings,
    kin: Lwr4,
    krl: KrlProgram,
    seq: KrcSequencer,
    state: FriState,
    quality: FriQuality,
    stats: WindowStats,
    window: AnswerWindow,
    outstanding: Option<Outstanding>,
    msr: Measurement,
    /// `cmdJntPos`: the KRL program's own joint command.
    krl_command: Vector7,
    /// What the joints are driven to: `cmdJntPos + cmdJntPosFriOffset`.
    target: Vector7,
    active_flags: Option<CmdFlags>,
    last_answer: Option<Command>,
    mirror_ok: bool,
    mirror_streak: bool,
    consecutive_misses: u32,
    closed_cycles: Option<u32>,
    counters: KrcCounters,
    events: EventQueue,
    now: f64,
}

fn to_f32(v: &Vector7) -> [f32; 7] {
    core::array::from_fn(|i| v[i] as f32)
}

impl Krc {
    /// After friOpen: monitor mode, the joints at `q0` (rad). `kin` gives msrCartPos and
    /// cmdCartPos (its effector is the TCP).
    pub fn new(config: &EmulatorConfig, kin: Lwr4, q0: Vector7) -> Self {
        let k = &config.krc;
        let limits = JointLimits::lwr4();
        let margin = Vector7::repeat(k.position_limit_margin_rad);
        Self {
            s: Settings {
                sample_time_s: config.timing.sample_time_s,
                quality: k.quality,
                max_misses: k.max_consecutive_misses,
                mirror_tolerance: k.mirror_tolerance_rad,
                cart_tolerance: k.cart_frame_tolerance,
                lower: limits.position_lower + margin,
                upper: limits.position_upper - margin,
                velocity: limits.velocity * k.velocity_limit_scale,
                temperature: config.robot.temperature_c as f32,
            },
            kin,
            krl: KrlProgram::new(&config.krl),
            seq: KrcSequencer::default(),
            state: FriState::Monitor,
            quality: FriQuality::Unacceptable,
            stats: WindowStats::default(),
            window: AnswerWindow::default(),
            outstanding: None,
            msr: Measurement::default(),
            krl_command: q0,
            target: q0,
            active_flags: None,
            last_answer: None,
            mirror_ok: false,
            mirror_streak: false,
            consecutive_misses: 0,
            closed_cycles: None,
            counters: KrcCounters::default(),
            events: EventQueue::default(),
            now: 0.0,
        }
    }

    /// Starts a cycle at `now` s: books the previous measurement as answered or missed,
    /// updates statistics and quality, enforces the timing rules, runs KRL. Returns the joint
    /// target the servo follows during this cycle, rad.
    pub fn begin_cycle(&mut self, now: f64) -> Vector7 {
        self.now = now;
        if let Some(o) = self.outstanding.take() {
            self.window.push(o.answered, o.latency);
            if o.answered {
                self.consecutive_misses = 0;
            } else {
                self.counters.misses += 1;
                if self.state == FriState::Command {
                    // Bridged by holding the last command, up to the limit.
                    self.consecutive_misses += 1;
                    if self.consecutive_misses > self.s.max_misses {
                        self.fall_back(Violation::AnswersStopped {
                            misses: self.consecutive_misses,
                        });
                    }
                }
            }
        }
        self.stats = self.window.stats();
        self.quality = self.stats.quality(&self.s.quality, self.s.sample_time_s);
        if self.state == FriState::Command && self.quality == FriQuality::Unacceptable {
            self.fall_back(Violation::QualityUnacceptable);
        }
        if let Some(n) = self.closed_cycles.as_mut() {
            *n += 1;
            return self.target;
        }
        let request = self.last_answer.as_ref().map(|c| c.krl);
        match self.krl.step(self.state, self.quality, request.as_ref()) {
            KrlCall::None => {}
            KrlCall::Start(_) => {
                let started = self.try_start();
                self.krl.start_result(started);
            }
            KrlCall::Stop => self.stop(),
            KrlCall::Close => {
                self.stop();
                self.closed_cycles = Some(0);
                self.events.push(KrcEvent::Closed { time_s: now });
            }
        }
        self.target
    }

    fn set_state(&mut self, to: FriState) {
        if to != self.state {
            self.events.push(KrcEvent::StateChanged {
                time_s: self.now,
                from: self.state,
                to,
                quality: self.quality,
            });
            self.state = to;
        }
    }

    fn try_start(&mut self) -> bool {
        let refusal = if self.quality == FriQuality::Unacceptable {
            Some(Violation::StartAtUnacceptableQuality)
        } else if let Some(answer) = self.last_answer {
            let flags = answer.cmd.flags;
            let unsupported = flags.bits() & !EXECUTED_FLAGS;
            if unsupported != 0 {
                Some(Violation::UnsupportedFlags { bits: unsupported })
            } else if !flags.contains(CmdFlags::JNTPOS) {
                Some(Violation::MissingJointPosition)
            } else if !self.mirror_ok {
                Some(Violation::MirrorMismatch {
                    error_rad: mirroring_error(&self.msr, &answer),
                })
            } else {
                None
            }
        } else {
            Some(Violation::NoAnswerYet)
        };
        if let Some(violation) = refusal {
            self.counters.refused_starts += 1;
            self.events.push(KrcEvent::Violation {
                time_s: self.now,
                violation,
                fallback: false,
                refused_start: true,
            });
            return false;
        }
        self.active_flags = self.last_answer.map(|a| a.cmd.flags);
        self.consecutive_misses = 0;
        self.counters.command_entries += 1;
        self.set_state(FriState::Command);
        true
    }

    /// Back to monitor mode holding the current target (the KRL command takes it over).
    fn leave_command_mode(&mut self) {
        self.krl_command = self.target;
        self.active_flags = None;
        self.consecutive_misses = 0;
        self.mirror_ok = false;
        self.set_state(FriState::Monitor);
    }

    fn stop(&mut self) {
        if self.state == FriState::Command {
            self.counters.stops += 1;
            self.leave_command_mode();
        }
    }

    fn fall_back(&mut self, violation: Violation) {
        self.events.push(KrcEvent::Violation {
            time_s: self.now,
            violation,
            fallback: true,
            refused_start: false,
        });
        self.counters.fallbacks += 1;
        self.leave_command_mode();
        self.krl.on_fallback();
    }

    /// Builds the measurement for this cycle into `out` (916 bytes) from the arm's state and
    /// records it as the one awaiting an answer. Returns the length, or None once the
    /// interface is closed (friClose plus [`CLOSE_LINGER_CYCLES`]).
    pub fn build_measurement(&mut self, now: f64, arm: &ArmState, out: &mut [u8]) -> Option<usize> {
        if self.closed_cycles.is_some_and(|n| n > CLOSE_LINGER_CYCLES) {
            return None;
        }
        let head = self.seq.next_header();
        let mut krl = KrlData::default();
        self.krl.write(&mut krl);
        let t = self.s.sample_time_s as f32;
        let wrench = [
            arm.contact.force.x,
            arm.contact.force.y,
            arm.contact.force.z,
            arm.contact.torque.x,
            arm.contact.torque.y,
            arm.contact.torque.z,
        ];
        let frame = |x: &DualQuaternion| {
            frame_from_parts(&x.rotation().rotation_matrix(), &x.translation())
        };
        let tcp_frame = frame(&arm.tcp);
        let cmd_frame = frame(&self.kin.fk(&self.krl_command));
        let target_frame = frame(&self.kin.fk(&self.target));
        let offset: Vector7 = self.target - self.krl_command;
        let msr_trq = arm.gravity_torque - arm.ext_joint_torque;
        self.msr = Measurement {
            head,
            krl,
            intf: InterfaceState {
                timestamp: now as f32,
                state: self.state,
                quality: self.quality,
                desired_msr_sample_time: t,
                desired_cmd_sample_time: t,
                safety_limits: 1.0,
                stat: self.stats.to_wire(),
            },
            robot: RobotState {
                power: POWER_ALL_DRIVES,
                control: self.krl.strategy().reported_control(),
                error: 0,
                warning: 0,
                temperature: [self.s.temperature; 7],
            },
            data: RobotData {
                msr_jnt_pos: to_f32(&arm.q_measured),
                msr_cart_pos: tcp_frame,
                cmd_jnt_pos: to_f32(&self.krl_command),
                cmd_jnt_pos_fri_offset: to_f32(&offset),
                cmd_cart_pos: cmd_frame,
                cmd_cart_pos_fri_offset: core::array::from_fn(|i| target_frame[i] - cmd_frame[i]),
                msr_jnt_trq: to_f32(&msr_trq),
                est_ext_jnt_trq: to_f32(&arm.ext_joint_torque),
                est_ext_tcp_ft: xyz_to_zyx(&wrench),
                jacobian: jacobian_xyz_to_wire(&arm.jacobian),
                mass_matrix: mass_matrix_to_wire(&arm.mass_matrix),
                gravity: to_f32(&arm.gravity_torque),
            },
        };
        let len = self.msr.emit(out).ok()?;
        self.counters.measurements += 1;
        self.outstanding = Some(Outstanding {
            seq: head.send_seq_count,
            sent_at: now,
            answered: false,
            latency: 0.0,
        });
        Some(len)
    }

    /// Takes in a datagram that arrived at `now` s on the KRC's socket.
    pub fn on_datagram(&mut self, now: f64, bytes: &[u8]) -> Receipt {
        self.now = now;
        let cmd = match Command::parse(bytes) {
            Ok(cmd) => cmd,
            Err(e) => {
                self.counters.malformed += 1;
                return Receipt::Malformed(e);
            }
        };
        let Some(o) = self.outstanding.as_mut() else {
            self.counters.unmatched_answers += 1;
            return Receipt::Unmatched;
        };
        if cmd.head.refl_seq_count != o.seq {
            let age = o.seq.wrapping_sub(cmd.head.refl_seq_count);
            if age < 0x8000 && self.counters.measurements > u64::from(age) {
                self.seq.on_command(&cmd);
                self.counters.late_answers += 1;
                return Receipt::Late;
            }
            self.counters.unmatched_answers += 1;
            return Receipt::Unmatched;
        }
        if o.answered {
            self.counters.duplicate_answers += 1;
            return Receipt::Duplicate;
        }
        o.answered = true;
        o.latency = (now - o.sent_at).max(0.0);
        self.seq.on_command(&cmd);
        self.counters.answers_on_time += 1;
        self.last_answer = Some(cmd);
        match self.state {
            FriState::Command => match self.check_command(&cmd) {
                Ok(q) => {
                    self.target = q;
                    self.counters.commands_applied += 1;
                    Receipt::Applied
                }
                Err(v) => {
                    self.fall_back(v);
                    Receipt::Rejected(v)
                }
            },
            _ => {
                let error = mirroring_error(&self.msr, &cmd);
                self.mirror_ok = error <= self.s.mirror_tolerance;
                if self.mirror_ok {
                    self.mirror_streak = false;
                } else {
                    self.counters.mirror_violations += 1;
                    // One event per streak, not one per cycle.
                    if !self.mirror_streak {
                        self.events.push(KrcEvent::Violation {
                            time_s: now,
                            violation: Violation::MirrorMismatch { error_rad: error },
                            fallback: false,
                            refused_start: false,
                        });
                    }
                    self.mirror_streak = true;
                }
                Receipt::Monitor
            }
        }
    }

    fn check_command(&self, cmd: &Command) -> Result<Vector7, Violation> {
        let flags = cmd.cmd.flags;
        if let Some(active) = self.active_flags
            && active != flags
        {
            return Err(Violation::FlagsChanged {
                active: active.bits(),
                received: flags.bits(),
            });
        }
        if flags.contains(CmdFlags::CARTPOS)
            && !frame_is_rigid(&cmd.cmd.cart_pos, self.s.cart_tolerance)
        {
            return Err(Violation::CartPosInvalid);
        }
        let mut q = Vector7::zeros();
        for (joint, v) in cmd.cmd.jnt_pos.iter().enumerate() {
            let v = f64::from(*v);
            if !v.is_finite() {
                return Err(Violation::NonFinite { joint });
            }
            if v < self.s.lower[joint] || v > self.s.upper[joint] {
                return Err(Violation::PositionLimit { joint, value: v });
            }
            let velocity = (v - self.target[joint]) / self.s.sample_time_s;
            // f32 rounding of the command is far below any limit; a tiny slack avoids
            // flagging a command exactly at the limit.
            if velocity.abs() > self.s.velocity[joint] * (1.0 + 1e-6) {
                return Err(Violation::VelocityLimit {
                    joint,
                    velocity,
                    limit: self.s.velocity[joint],
                });
            }
            q[joint] = v;
        }
        Ok(q)
    }

    /// Next queued event.
    pub fn poll_event(&mut self) -> Option<KrcEvent> {
        self.events.pop()
    }

    /// `intf.state` of the last measurement.
    pub fn state(&self) -> FriState {
        self.state
    }

    /// Quality of the last measurement.
    pub fn quality(&self) -> FriQuality {
        self.quality
    }

    /// Window statistics of the last measurement.
    pub fn stats(&self) -> WindowStats {
        self.stats
    }

    /// Counters.
    pub fn counters(&self) -> KrcCounters {
        self.counters
    }

    /// The last measurement built.
    pub fn last_measurement(&self) -> &Measurement {
        &self.msr
    }

    /// Makes the own `sendSeqCount` jump by `n` (a scenario fault).
    pub fn skip_sequence(&mut self, n: u16) {
        self.seq.skip(n);
    }

    /// `sendSeqCount` of the last measurement.
    pub fn last_seq(&self) -> u16 {
        self.seq.send_seq_count()
    }

    /// True when the latest measurement has its answer.
    pub fn answered(&self) -> bool {
        self.outstanding.is_some_and(|o| o.answered)
    }

    /// Joint target, rad.
    pub fn target(&self) -> Vector7 {
        self.target
    }

    /// True once friClose was called and the linger cycles are over.
    pub fn interface_closed(&self) -> bool {
        self.closed_cycles.is_some_and(|n| n > CLOSE_LINGER_CYCLES)
    }

    /// Events lost to queue overflow.
    pub fn dropped_events(&self) -> u64 {
        self.events.dropped()
    }
}

#[cfg(test)]
mod tests;
