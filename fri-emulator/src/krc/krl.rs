//! The emulated KRL program on the KRC: when friStart / friStop / friClose are called, and
//! what it writes into `$FRI_TO_*`.
//!
//! - `auto`: after `friOpen`, wait until `$FriQuality == #PERFECT` has held for
//!   `start_after_perfect_cycles` measurements, then `friStart(1.0)`. After a fallback it
//!   starts again only if `restart_after_fallback` (a real KRC waits for the operator).
//! - `stanford`: the Stanford FRI Library's `FRIControl.src` (docs/protocols.md, "KRL
//!   handshake"). The remote's request word
//!   `$FRI_FRM_INT[16]` (C index 15): 10 = friStart (strategy from `$FRI_FRM_INT[15]` first),
//!   20 = friStop, the close code = friClose. KRL reports `$FRI_TO_INT[16]`: 10 stopped,
//!   20 started, 30 closed, and the close code in `$FRI_TO_INT[15]`. A stop request is
//!   acknowledged with 10 also when the KRC is already in monitor mode (after a fallback).

use fri::session::{
    STANFORD_CLOSE_CODE_SLOT, STANFORD_KRL_CLOSED, STANFORD_KRL_STARTED, STANFORD_KRL_STATE_SLOT,
    STANFORD_KRL_STOPPED, STANFORD_REQUEST_SLOT, STANFORD_REQUEST_START, STANFORD_REQUEST_STOP,
    STANFORD_STRATEGY_SLOT,
};
use fri::{ControlStrategy, FriQuality, FriState, KrlData};

use crate::config::{KrlConfig, KrlProgramKind};

/// What KRL calls this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KrlCall {
    /// Nothing.
    None,
    /// `$stiffness.strategy = s; $stiffness.commit = TRUE; friStart(1.0)`.
    Start(ControlStrategy),
    /// `friStop()`.
    Stop,
    /// `friStop(); friClose()`: the program ends.
    Close,
}

/// The KRL program's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KrlProgram {
    kind: KrlProgramKind,
    strategy: ControlStrategy,
    perfect_needed: u32,
    perfect_cycles: u32,
    restart_after_fallback: bool,
    /// Auto: no more friStart (a fallback without restart).
    halted: bool,
    /// Stanford `$FRI_TO_INT[16]`.
    state_word: i32,
    close_code: i32,
}

impl KrlProgram {
    /// From `[krl]` (validated: strategy 10 or 30).
    pub fn new(config: &KrlConfig) -> Self {
        Self {
            kind: config.convention,
            strategy: ControlStrategy::from_krl_code(config.strategy).unwrap_or_default(),
            perfect_needed: config.start_after_perfect_cycles,
            perfect_cycles: 0,
            restart_after_fallback: config.restart_after_fallback,
            halted: false,
            state_word: STANFORD_KRL_STOPPED,
            close_code: config.stanford_close_code,
        }
    }

    /// The strategy KRL has committed (reported in `robot.control`).
    pub fn strategy(&self) -> ControlStrategy {
        self.strategy
    }

    /// One KRL pass, before the measurement is built. `request` is the `$FRI_FRM_*` block of
    /// the last command received in time (None if there is none yet).
    pub fn step(
        &mut self,
        state: FriState,
        quality: FriQuality,
        request: Option<&KrlData>,
    ) -> KrlCall {
        match self.kind {
            KrlProgramKind::Auto => {
                if state != FriState::Monitor || self.halted {
                    self.perfect_cycles = 0;
                    return KrlCall::None;
                }
                if quality == FriQuality::Perfect {
                    self.perfect_cycles = self.perfect_cycles.saturating_add(1);
                } else {
                    self.perfect_cycles = 0;
                }
                if self.perfect_cycles >= self.perfect_needed {
                    self.perfect_cycles = 0;
                    return KrlCall::Start(self.strategy);
                }
                KrlCall::None
            }
            KrlProgramKind::Stanford => {
                if self.state_word == STANFORD_KRL_CLOSED {
                    return KrlCall::None;
                }
                let Some(krl) = request else {
                    return KrlCall::None;
                };
                let word = krl.int[STANFORD_REQUEST_SLOT];
                if word == self.close_code {
                    self.state_word = STANFORD_KRL_CLOSED;
                    return KrlCall::Close;
                }
                match word {
                    STANFORD_REQUEST_START
                        if state == FriState::Monitor
                            && self.state_word != STANFORD_KRL_STARTED =>
                    {
                        if let Some(s) =
                            ControlStrategy::from_krl_code(krl.int[STANFORD_STRATEGY_SLOT])
                        {
                            self.strategy = s;
                        }
                        KrlCall::Start(self.strategy)
                    }
                    STANFORD_REQUEST_STOP
                        if self.state_word != STANFORD_KRL_STOPPED
                            || state == FriState::Command =>
                    {
                        self.state_word = STANFORD_KRL_STOPPED;
                        if state == FriState::Command {
                            KrlCall::Stop
                        } else {
                            KrlCall::None
                        }
                    }
                    _ => KrlCall::None,
                }
            }
        }
    }

    /// The KRC's answer to a [`KrlCall::Start`]: whether friStart entered command mode.
    pub fn start_result(&mut self, started: bool) {
        if started && self.kind == KrlProgramKind::Stanford {
            self.state_word = STANFORD_KRL_STARTED;
        }
    }

    /// Command mode ended without friStop (a fallback).
    pub fn on_fallback(&mut self) {
        if self.kind == KrlProgramKind::Auto && !self.restart_after_fallback {
            self.halted = true;
        }
        // Stanford: the word stays 20 until the remote asks for a stop (as the real program).
    }

    /// True once friClose was called.
    pub fn closed(&self) -> bool {
        self.kind == KrlProgramKind::Stanford && self.state_word == STANFORD_KRL_CLOSED
    }

    /// Writes `$FRI_TO_*` (Stanford: the state word and the close code; auto: nothing).
    pub fn write(&self, krl: &mut KrlData) {
        if self.kind == KrlProgramKind::Stanford {
            krl.int[STANFORD_KRL_STATE_SLOT] = self.state_word;
            krl.int[STANFORD_CLOSE_CODE_SLOT] = self.close_code;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_starts_after_n_perfect_cycles_and_halts_after_fallback() {
        let cfg = KrlConfig {
            start_after_perfect_cycles: 3,
            ..KrlConfig::default()
        };
        let mut p = KrlProgram::new(&cfg);
        let mon = FriState::Monitor;
        assert_eq!(p.step(mon, FriQuality::Perfect, None), KrlCall::None);
        assert_eq!(p.step(mon, FriQuality::Ok, None), KrlCall::None);
        assert_eq!(p.step(mon, FriQuality::Perfect, None), KrlCall::None);
        assert_eq!(p.step(mon, FriQuality::Perfect, None), KrlCall::None);
        assert_eq!(
            p.step(mon, FriQuality::Perfect, None),
            KrlCall::Start(ControlStrategy::JointPosition)
        );
        p.on_fallback();
        for _ in 0..10 {
            assert_eq!(p.step(mon, FriQuality::Perfect, None), KrlCall::None);
        }
    }

    #[test]
    fn stanford_handshake() {
        let cfg = KrlConfig {
            convention: KrlProgramKind::Stanford,
            ..KrlConfig::default()
        };
        let mut p = KrlProgram::new(&cfg);
        let mut out = KrlData::default();
        p.write(&mut out);
        assert_eq!(out.int[STANFORD_KRL_STATE_SLOT], STANFORD_KRL_STOPPED);
        assert_eq!(out.int[STANFORD_CLOSE_CODE_SLOT], 40);
        let mut req = KrlData::default();
        req.int[STANFORD_REQUEST_SLOT] = STANFORD_REQUEST_START;
        req.int[STANFORD_STRATEGY_SLOT] = 30;
        assert_eq!(
            p.step(FriState::Monitor, FriQuality::Perfect, Some(&req)),
            KrlCall::Start(ControlStrategy::JointImpedance)
        );
        p.start_result(true);
        assert_eq!(
            p.step(FriState::Command, FriQuality::Perfect, Some(&req)),
            KrlCall::None
        );
        req.int[STANFORD_REQUEST_SLOT] = STANFORD_REQUEST_STOP;
        assert_eq!(
            p.step(FriState::Command, FriQuality::Perfect, Some(&req)),
            KrlCall::Stop
        );
        p.write(&mut out);
        assert_eq!(out.int[STANFORD_KRL_STATE_SLOT], STANFORD_KRL_STOPPED);
        req.int[STANFORD_REQUEST_SLOT] = 40;
        assert_eq!(
            p.step(FriState::Monitor, FriQuality::Perfect, Some(&req)),
            KrlCall::Close
        );
        assert!(p.closed());
    }
}
