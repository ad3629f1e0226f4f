//! The remote-side session: a sans-IO state machine called twice per FRI cycle.
//!
//! ```text
//! let msr = Measurement::parse(&rx[..n])?;          // drop the packet on error
//! let status = session.on_measurement(&msr);         // mode, entry/fallback, losses
//! let q_cmd = controller.step(&msr, &status);        // only used in command mode
//! let len = session.answer(Some(&q_cmd), &mut tx)?;  // mirrors in monitor mode
//! socket.send_to(&tx[..len], msr_source);
//! ```
//!
//! RT contract: no allocation, no clock, no I/O, no panic on any input; everything is `Copy`.
//! Time inside the session (handshake timeouts) is the sum of `desiredCmdSampleTime` over the
//! measurements seen, so lockstep emulation and replay behave like real time.

mod handshake;
mod krc;
mod sequence;

pub use handshake::{
    HandshakeEvent, HandshakePhase, HandshakeRequest, KrlConvention, STANFORD_CLOSE_CODE_SLOT,
    STANFORD_KRL_CLOSED, STANFORD_KRL_STARTED, STANFORD_KRL_STATE_SLOT, STANFORD_KRL_STOPPED,
    STANFORD_REQUEST_SLOT, STANFORD_REQUEST_START, STANFORD_REQUEST_STOP, STANFORD_STRATEGY_SLOT,
    StanfordConfig,
};
pub use krc::{KrcSequencer, mirroring_error};
pub use sequence::{MAX_COUNTED_GAP, SequenceCounters};

use handshake::Handshake;
use sequence::{SeqTracker, SeqVerdict};

use crate::wire::{Command, Header, Measurement, RobotCommand};
use crate::{CmdFlags, FriControl, FriError, FriQuality, FriState, KrlData};

/// Measurements at most this many counts behind the newest one are treated as reordered or
/// duplicated and not answered; a larger jump either way is held back until the next
/// measurement shows whether it was a stray datagram or a resync of the KRC's counter
/// ([`SequenceCounters`]).
pub const REORDER_WINDOW: u16 = 16;

/// cmdFlags the session can fill: joint position plus the joint-impedance extras.
pub const SESSION_SUPPORTED_FLAGS: CmdFlags = CmdFlags::from_bits_retain(0x0035);

/// Whether the KRC follows our commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Monitor mode, or command mode with the drives off: the session mirrors.
    #[default]
    Monitor,
    /// Command mode with drives powered: the controller's joint command is sent.
    Command,
}

/// Why command mode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeExit {
    /// After our stop/close request.
    Requested,
    /// Without a request: the KRC fell back (quality, limits) or the drives lost power.
    Fallback,
}

/// Session settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionConfig {
    /// The KRL program running on the KRC.
    pub convention: KrlConvention,
    /// cmdFlags to send (subset of [`SESSION_SUPPORTED_FLAGS`]).
    pub cmd_flags: CmdFlags,
}

impl Default for SessionConfig {
    fn default() -> Self {
        Self {
            convention: KrlConvention::Auto,
            cmd_flags: CmdFlags::JNTPOS,
        }
    }
}

/// What the session learnt from one measurement: the controller-facing view of the cycle.
/// Measured data (joint positions, torques, wrench, frames) are read from the
/// [`Measurement`] itself.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CycleStatus {
    /// Mode for this cycle's answer.
    pub mode: Mode,
    /// `intf.state` as received.
    pub fri_state: FriState,
    /// `intf.quality`.
    pub quality: FriQuality,
    /// `robot.control`.
    pub control: FriControl,
    /// `robot.power != 0`.
    pub drives_powered: bool,
    /// First cycle of command mode: start the controller from the measured pose now
    /// (`Measurement::measured_joint_positions`; the KRC's current command is
    /// `Measurement::commanded_joint_positions`).
    pub entered_command_mode: bool,
    /// Command mode ended with this measurement.
    pub left_command_mode: Option<ModeExit>,
    /// Consecutive command-mode cycles including this one (1 on entry), 0 in monitor mode.
    pub command_cycles: u64,
    /// Measurements lost between the previous one and this one (a gap in `sendSeqCount` of
    /// at most [`MAX_COUNTED_GAP`]; a longer one is a resync, not a loss).
    pub lost_measurements: u16,
    /// This measurement is a duplicate, arrived out of order, or jumped far from the stream
    /// (held back until the next one shows whether it was a stray); it changed nothing and
    /// must not be answered (`answer` returns `NoPendingMeasurement`).
    pub stale: bool,
    /// This measurement continued from a far jump held back before it: the KRC's counter
    /// resynced (after a silence or a KRC restart).
    pub resynced: bool,
    /// The KRC had not received our previous answer when it sent this measurement
    /// (`reflSeqCount` differs from our last `sendSeqCount`).
    pub previous_answer_unseen: bool,
    /// Handshake phase after this measurement.
    pub handshake: HandshakePhase,
    /// Handshake progress this cycle.
    pub handshake_event: Option<HandshakeEvent>,
    /// `desiredCmdSampleTime`, s.
    pub sample_time_s: f64,
    /// Fresh measurements seen so far, this one included.
    pub cycle: u64,
}

/// What `answer` needs from the measurement it answers.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    refl_seq_count: u16,
    mode: Mode,
    mirror: [f32; 7],
    cart_pos: [f32; 12],
}

/// The remote-side FRI session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RemoteSession {
    handshake: Handshake,
    /// `sendSeqCount` of the last command sent (0 before the first, so the first is 1).
    send_seq_count: u16,
    answers_sent: u64,
    sequence: SeqTracker,
    mode: Mode,
    command_cycles: u64,
    cycle: u64,
    /// Flags in use; frozen while in command mode.
    active_flags: CmdFlags,
    /// Flags asked for; applied at the next monitor-mode answer.
    requested_flags: CmdFlags,
    /// Impedance and torque fields, sent every cycle.
    template: RobotCommand,
    krl_out: KrlData,
    pending: Option<Pending>,
    last_jnt_pos: [f32; 7],
    status: CycleStatus,
}

impl RemoteSession {
    /// A session in monitor mode that has seen nothing yet.
    pub fn new(config: SessionConfig) -> Result<Self, FriError> {
        check_flags(config.cmd_flags)?;
        Ok(Self {
            handshake: Handshake::new(config.convention),
            send_seq_count: 0,
            answers_sent: 0,
            sequence: SeqTracker::default(),
            mode: Mode::Monitor,
            command_cycles: 0,
            cycle: 0,
            active_flags: config.cmd_flags,
            requested_flags: config.cmd_flags,
            template: RobotCommand {
                flags: config.cmd_flags,
                ..RobotCommand::default()
            },
            krl_out: KrlData::default(),
            pending: None,
            last_jnt_pos: [0.0; 7],
            status: CycleStatus::default(),
        })
    }

    /// Takes in one parsed measurement and decides the mode of this cycle's answer.
    #[must_use]
    pub fn on_measurement(&mut self, msr: &Measurement) -> CycleStatus {
        let seq = msr.head.send_seq_count;
        let (lost, resynced) = match self.sequence.observe(seq) {
            SeqVerdict::First => (0, false),
            SeqVerdict::InOrder { lost } => (lost, false),
            SeqVerdict::Resynced { lost } => (lost, true),
            SeqVerdict::Stale | SeqVerdict::HeldBack => {
                // Report, change nothing, do not answer.
                self.pending = None;
                return CycleStatus {
                    stale: true,
                    resynced: false,
                    handshake_event: None,
                    entered_command_mode: false,
                    left_command_mode: None,
                    lost_measurements: 0,
                    ..self.status
                };
            }
        };
        self.cycle += 1;

        let new_mode = if msr.is_commanding() {
            Mode::Command
        } else {
            Mode::Monitor
        };
        let entered = new_mode == Mode::Command && self.mode == Mode::Monitor;
        let left = (new_mode == Mode::Monitor && self.mode == Mode::Command).then(|| {
            if self.handshake.exit_requested() {
                ModeExit::Requested
            } else {
                ModeExit::Fallback
            }
        });
        self.mode = new_mode;
        self.command_cycles = match new_mode {
            Mode::Command => self.command_cycles.saturating_add(1),
            Mode::Monitor => 0,
        };
        let sample_time_s = msr.sample_time_s();
        let dt = if sample_time_s.is_finite() {
            sample_time_s.clamp(1e-3, 0.1)
        } else {
            1e-3
        };
        let handshake_event =
            self.handshake
                .on_measurement(msr, dt, left == Some(ModeExit::Fallback));

        self.pending = Some(Pending {
            refl_seq_count: seq,
            mode: new_mode,
            mirror: msr.commanded_joint_positions_f32(),
            cart_pos: msr.data.msr_cart_pos,
        });
        self.status = CycleStatus {
            mode: new_mode,
            fri_state: msr.intf.state,
            quality: msr.intf.quality,
            control: msr.robot.control,
            drives_powered: msr.robot.power != 0,
            entered_command_mode: entered,
            left_command_mode: left,
            command_cycles: self.command_cycles,
            lost_measurements: lost,
            stale: false,
            resynced,
            previous_answer_unseen: self.answers_sent > 0
                && msr.head.refl_seq_count != self.send_seq_count,
            handshake: self.handshake.phase(),
            handshake_event,
            sample_time_s,
            cycle: self.cycle,
        };
        self.status
    }

    /// Builds the answer to the last measurement into `out` and returns its length (376).
    ///
    /// Monitor mode: `jntPos = cmdJntPos + cmdJntPosFriOffset` (the command is ignored).
    /// Command mode: `jntPos = joint_command` (rad), or with `None` the last position sent
    /// (hold). On error nothing is consumed, so the caller can retry, e.g. with `None`.
    ///
    /// # Errors
    /// `NoPendingMeasurement` (no fresh measurement since the last answer),
    /// `InvalidValue { field: "joint_command", .. }` (non-finite or beyond f32),
    /// `BufferTooSmall`.
    pub fn answer(
        &mut self,
        joint_command: Option<&[f64; 7]>,
        out: &mut [u8],
    ) -> Result<usize, FriError> {
        let pending = self.pending.ok_or(FriError::NoPendingMeasurement)?;
        let jnt_pos = match (pending.mode, joint_command) {
            (Mode::Monitor, _) => pending.mirror,
            (Mode::Command, None) => self.last_jnt_pos,
            (Mode::Command, Some(q)) => to_finite_f32(q, "joint_command")?,
        };
        let flags = match pending.mode {
            Mode::Monitor => self.requested_flags,
            Mode::Command => self.active_flags,
        };
        let mut krl = self.krl_out;
        self.handshake.write_krl(&mut krl);
        let send_seq_count = self.send_seq_count.wrapping_add(1);
        let command = Command {
            head: Header {
                send_seq_count,
                refl_seq_count: pending.refl_seq_count,
            },
            krl,
            cmd: RobotCommand {
                flags,
                jnt_pos,
                // Kept a valid frame (the measured one) so the KRC never sees garbage there.
                cart_pos: pending.cart_pos,
                ..self.template
            },
        };
        let len = command.emit(out)?;
        self.send_seq_count = send_seq_count;
        self.answers_sent += 1;
        self.active_flags = flags;
        self.last_jnt_pos = jnt_pos;
        self.pending = None;
        Ok(len)
    }

    /// Asks for other cmdFlags. Refused in command mode (the KRC faults "cmdFlags changed
    /// during cmd mode"); otherwise sent from the next monitor-mode answer on.
    pub fn set_cmd_flags(&mut self, flags: CmdFlags) -> Result<(), FriError> {
        if self.mode == Mode::Command {
            return Err(FriError::FlagsFrozen);
        }
        check_flags(flags)?;
        self.requested_flags = flags;
        Ok(())
    }

    /// Joint stiffness (Nm/rad, >= 0) and damping (normalised, >= 0), used with JNTSTIFF/JNTDAMP.
    pub fn set_joint_impedance(
        &mut self,
        stiffness: &[f64; 7],
        damping: &[f64; 7],
    ) -> Result<(), FriError> {
        let k = to_nonnegative_f32(stiffness, "joint_stiffness")?;
        let d = to_nonnegative_f32(damping, "joint_damping")?;
        self.template.jnt_stiffness = k;
        self.template.jnt_damping = d;
        Ok(())
    }

    /// Superposed joint torques, Nm, used with JNTTRQ.
    pub fn set_additional_joint_torque(&mut self, torque: &[f64; 7]) -> Result<(), FriError> {
        self.template.add_jnt_trq = to_finite_f32(torque, "additional_joint_torque")?;
        Ok(())
    }

    /// The application's `$FRI_FRM_*` values. With the Stanford convention `int[14]` and
    /// `int[15]` are overwritten by the handshake.
    pub fn krl_out_mut(&mut self) -> &mut KrlData {
        &mut self.krl_out
    }

    /// Asks KRL to enter command mode (Stanford convention only).
    pub fn request_command_mode(&mut self) -> Result<(), FriError> {
        self.handshake.request(HandshakeRequest::Start)
    }

    /// Asks KRL to return to monitor mode (Stanford convention only).
    pub fn request_monitor_mode(&mut self) -> Result<(), FriError> {
        self.handshake.request(HandshakeRequest::Stop)
    }

    /// Asks KRL to stop, `friClose` and end its program (Stanford convention only).
    pub fn request_close(&mut self) -> Result<(), FriError> {
        self.handshake.request(HandshakeRequest::Close)
    }

    /// Mode decided by the last fresh measurement.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Counters of the KRC's `sendSeqCount`: lost, stale, strays, resyncs.
    pub fn sequence_counters(&self) -> SequenceCounters {
        self.sequence.counters()
    }

    /// Status of the last fresh measurement.
    pub fn status(&self) -> CycleStatus {
        self.status
    }

    /// The configured KRL convention.
    pub fn convention(&self) -> KrlConvention {
        self.handshake.convention()
    }

    /// cmdFlags of the last answer.
    pub fn active_cmd_flags(&self) -> CmdFlags {
        self.active_flags
    }

    /// `sendSeqCount` of the last answer (0 before the first).
    pub fn send_seq_count(&self) -> u16 {
        self.send_seq_count
    }

    /// Joint positions of the last answer, rad.
    pub fn last_joint_command(&self) -> [f64; 7] {
        self.last_jnt_pos.map(f64::from)
    }
}

fn check_flags(flags: CmdFlags) -> Result<(), FriError> {
    let extra = flags.bits() & !SESSION_SUPPORTED_FLAGS.bits();
    if extra != 0 {
        return Err(FriError::UnsupportedFlags { bits: extra });
    }
    Ok(())
}

fn to_finite_f32(v: &[f64; 7], field: &'static str) -> Result<[f32; 7], FriError> {
    let out = v.map(|x| x as f32);
    match out.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(FriError::InvalidValue { field, index }),
        None => Ok(out),
    }
}

fn to_nonnegative_f32(v: &[f64; 7], field: &'static str) -> Result<[f32; 7], FriError> {
    let out = to_finite_f32(v, field)?;
    match out.iter().position(|x| *x < 0.0) {
        Some(index) => Err(FriError::InvalidValue { field, index }),
        None => Ok(out),
    }
}
