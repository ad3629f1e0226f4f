//! KRC-side helpers for the emulator: the controller's own sequence counters and the checks
//! a KRC applies to answers. Symmetric to [`super::RemoteSession`]; building the rest of a
//! measurement is `Measurement { .. }.emit(..)`, reading a command is `Command::parse`.

use crate::wire::{Command, Header, Measurement};

/// The KRC's sequence counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KrcSequencer {
    /// `sendSeqCount` of the last measurement sent (0 before the first, so the first is 1).
    send_seq_count: u16,
    /// `sendSeqCount` of the last command received (reflected in the next measurement).
    last_cmd_seq_count: u16,
}

impl KrcSequencer {
    /// Header for the next measurement: own counter +1 (wrapping), reflecting the last command.
    pub fn next_header(&mut self) -> Header {
        self.send_seq_count = self.send_seq_count.wrapping_add(1);
        Header {
            send_seq_count: self.send_seq_count,
            refl_seq_count: self.last_cmd_seq_count,
        }
    }

    /// Records a received command and returns its age in measurements: 0 when it answers the
    /// latest measurement sent, 1 when it answers the one before (a late answer), and so on.
    pub fn on_command(&mut self, cmd: &Command) -> u16 {
        self.last_cmd_seq_count = cmd.head.send_seq_count;
        self.send_seq_count.wrapping_sub(cmd.head.refl_seq_count)
    }

    /// Advances the own counter by `n` without sending (an emulated KRC whose counter jumps).
    pub fn skip(&mut self, n: u16) {
        self.send_seq_count = self.send_seq_count.wrapping_add(n);
    }

    /// `sendSeqCount` of the last measurement sent.
    pub fn send_seq_count(&self) -> u16 {
        self.send_seq_count
    }
}

/// Largest `|cmd.jntPos[i] - (msr.cmdJntPos[i] + msr.cmdJntPosFriOffset[i])|`, rad: how far an
/// answer is from mirroring the measurement it answers. The KRC requires this to be ~0 outside
/// command mode ("FRI interpolation error"). NaN in either input gives infinity.
pub fn mirroring_error(msr: &Measurement, cmd: &Command) -> f64 {
    let mirror = msr.commanded_joint_positions_f32();
    let mut worst = 0.0f64;
    for (m, c) in mirror.iter().zip(cmd.cmd.jnt_pos.iter()) {
        let e = (f64::from(*c) - f64::from(*m)).abs();
        if !e.is_finite() {
            return f64::INFINITY;
        }
        worst = worst.max(e);
    }
    worst
}
