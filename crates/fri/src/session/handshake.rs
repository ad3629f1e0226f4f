//! KRL-side conventions for getting into and out of command mode (docs/protocols.md, "KRL
//! handshake").
//!
//! The remote cannot switch FRI modes itself: a KRL program calls `friStart`/`friStop`. Two
//! programs are supported, both committed in `config/krl/`:
//!
//! - [`KrlConvention::Auto`] (`dq_admittance_auto.src`): KRL calls `friStart(1.0)` once
//!   `$FriQuality == #PERFECT`; the remote only observes. No requests, no exchange slots used.
//! - [`KrlConvention::Stanford`] (`dq_admittance_stanford.src`, the convention of the Stanford
//!   FRI Library's `FRIControl.src`): level-triggered words in the KRL exchange block, C indices:
//!   - CMD `intData[15]` (`$FRI_FRM_INT[16]`): 10 = friStart, 20 = friStop, the close code
//!     (equal to MSR `intData[14]`, 30 or 40) = friStop if needed, friClose, end the program.
//!   - CMD `intData[14]` (`$FRI_FRM_INT[15]`): strategy 10/20/30, committed before friStart.
//!   - MSR `intData[15]` (`$FRI_TO_INT[16]`): 10 = open and stopped, 20 = friStart was called,
//!     30 = closed. MSR `intData[14]` (`$FRI_TO_INT[15]`): the close code.
//!
//! Because the words are levels, KRL only calls `friStart` on a 10 while its own state word
//! is not 20. After a fallback the KRL word is still 20, so the session sends 20 (friStop, a
//! no-op in monitor mode) to bring it back to 10; a later start request then works.

use crate::wire::Measurement;
use crate::{ControlStrategy, FriError, FriState, KrlData};

/// CMD `intData` index of the Stanford request word (`$FRI_FRM_INT[16]`).
pub const STANFORD_REQUEST_SLOT: usize = 15;
/// CMD `intData` index of the Stanford strategy (`$FRI_FRM_INT[15]`).
pub const STANFORD_STRATEGY_SLOT: usize = 14;
/// MSR `intData` index of the Stanford KRL state word (`$FRI_TO_INT[16]`).
pub const STANFORD_KRL_STATE_SLOT: usize = 15;
/// MSR `intData` index of the Stanford close code (`$FRI_TO_INT[15]`).
pub const STANFORD_CLOSE_CODE_SLOT: usize = 14;
/// Request word: call friStart.
pub const STANFORD_REQUEST_START: i32 = 10;
/// Request word: call friStop.
pub const STANFORD_REQUEST_STOP: i32 = 20;
/// KRL state word: opened / stopped (monitor mode).
pub const STANFORD_KRL_STOPPED: i32 = 10;
/// KRL state word: friStart was called.
pub const STANFORD_KRL_STARTED: i32 = 20;
/// KRL state word: friClose was called, program ended.
pub const STANFORD_KRL_CLOSED: i32 = 30;

/// Settings of the Stanford request/acknowledge convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanfordConfig {
    /// Strategy written to `$FRI_FRM_INT[15]` and committed by KRL before friStart.
    pub strategy: ControlStrategy,
    /// Give up a start request after this long, s (Stanford's StartRobot default: 120 s).
    pub start_timeout_s: f64,
    /// Give up a stop request after this long, s (Stanford's StopRobot: 10 s).
    pub stop_timeout_s: f64,
    /// Give up a close request after this long, s.
    pub close_timeout_s: f64,
}

impl Default for StanfordConfig {
    fn default() -> Self {
        Self {
            strategy: ControlStrategy::JointPosition,
            start_timeout_s: 120.0,
            stop_timeout_s: 10.0,
            close_timeout_s: 10.0,
        }
    }
}

/// Which KRL program runs on the KRC.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum KrlConvention {
    /// KRL starts command mode by itself at PERFECT quality; the remote makes no requests.
    #[default]
    Auto,
    /// Request/acknowledge through `$FRI_FRM_INT[15..16]` / `$FRI_TO_INT[15..16]`.
    Stanford(StanfordConfig),
}

/// A request to the KRL program.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandshakeRequest {
    /// Enter command mode.
    Start,
    /// Return to monitor mode.
    Stop,
    /// Leave the KRL loop and `friClose`.
    Close,
}

/// Where the handshake stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum HandshakePhase {
    /// No request outstanding.
    #[default]
    Idle,
    /// Waiting for the KRC to report command mode.
    StartPending,
    /// Waiting for monitor mode and the KRL word 10.
    StopPending,
    /// Waiting for the KRL word 30.
    ClosePending,
    /// KRL reported friClose; no more requests make sense.
    Closed,
}

/// What happened to a request this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HandshakeEvent {
    /// The request was fulfilled.
    Completed(HandshakeRequest),
    /// The request timed out; the session withdrew it (a start becomes a stop word, so KRL
    /// does not enter command mode later on its own).
    TimedOut(HandshakeRequest),
}

/// Handshake state, driven once per measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Handshake {
    convention: KrlConvention,
    phase: HandshakePhase,
    /// Current request word (Stanford), sent every cycle; 0 = nothing asked yet.
    word: i32,
    /// Time spent in the current pending phase, s, summed from the sample time.
    elapsed_s: f64,
}

impl Handshake {
    pub(crate) fn new(convention: KrlConvention) -> Self {
        Self {
            convention,
            phase: HandshakePhase::Idle,
            word: 0,
            elapsed_s: 0.0,
        }
    }

    pub(crate) fn phase(&self) -> HandshakePhase {
        self.phase
    }

    pub(crate) fn convention(&self) -> KrlConvention {
        self.convention
    }

    /// True while a stop or close request is outstanding (so leaving command mode is expected).
    pub(crate) fn exit_requested(&self) -> bool {
        matches!(
            self.phase,
            HandshakePhase::StopPending | HandshakePhase::ClosePending
        )
    }

    pub(crate) fn request(&mut self, request: HandshakeRequest) -> Result<(), FriError> {
        let name = match request {
            HandshakeRequest::Start => "start",
            HandshakeRequest::Stop => "stop",
            HandshakeRequest::Close => "close",
        };
        if matches!(self.convention, KrlConvention::Auto) {
            return Err(FriError::HandshakeUnsupported { request: name });
        }
        if self.phase == HandshakePhase::Closed {
            return Err(FriError::HandshakeUnsupported { request: name });
        }
        self.phase = match request {
            HandshakeRequest::Start => HandshakePhase::StartPending,
            HandshakeRequest::Stop => {
                self.word = STANFORD_REQUEST_STOP;
                HandshakePhase::StopPending
            }
            HandshakeRequest::Close => HandshakePhase::ClosePending,
        };
        self.elapsed_s = 0.0;
        Ok(())
    }

    /// Advances on a (fresh) measurement. `dt` is the sample time in s, `fell_back` is true
    /// when command mode ended this cycle without a stop request.
    pub(crate) fn on_measurement(
        &mut self,
        msr: &Measurement,
        dt: f64,
        fell_back: bool,
    ) -> Option<HandshakeEvent> {
        let KrlConvention::Stanford(cfg) = self.convention else {
            return None;
        };
        let krl_state = msr.krl.int[STANFORD_KRL_STATE_SLOT];
        let in_cmd = msr.intf.state == FriState::Command;
        let (request, timeout) = match self.phase {
            HandshakePhase::Idle => {
                if fell_back || (!in_cmd && krl_state == STANFORD_KRL_STARTED) {
                    // Re-arm KRL after a fallback: its word still says "started".
                    self.word = STANFORD_REQUEST_STOP;
                }
                return None;
            }
            HandshakePhase::Closed => return None,
            HandshakePhase::StartPending => {
                if in_cmd {
                    return Some(self.complete(HandshakeRequest::Start));
                }
                self.word = if krl_state == STANFORD_KRL_STARTED {
                    STANFORD_REQUEST_STOP
                } else {
                    STANFORD_REQUEST_START
                };
                (HandshakeRequest::Start, cfg.start_timeout_s)
            }
            HandshakePhase::StopPending => {
                self.word = STANFORD_REQUEST_STOP;
                if !in_cmd && krl_state == STANFORD_KRL_STOPPED {
                    return Some(self.complete(HandshakeRequest::Stop));
                }
                (HandshakeRequest::Stop, cfg.stop_timeout_s)
            }
            HandshakePhase::ClosePending => {
                if krl_state == STANFORD_KRL_CLOSED {
                    self.phase = HandshakePhase::Closed;
                    return Some(HandshakeEvent::Completed(HandshakeRequest::Close));
                }
                // Only a code KRL announced ends its loop; until then keep asking for a stop.
                let code = msr.krl.int[STANFORD_CLOSE_CODE_SLOT];
                self.word = if code == 30 || code == 40 {
                    code
                } else {
                    STANFORD_REQUEST_STOP
                };
                (HandshakeRequest::Close, cfg.close_timeout_s)
            }
        };
        self.elapsed_s += dt;
        if self.elapsed_s > timeout {
            self.phase = HandshakePhase::Idle;
            self.elapsed_s = 0.0;
            if request == HandshakeRequest::Start {
                self.word = STANFORD_REQUEST_STOP;
            }
            return Some(HandshakeEvent::TimedOut(request));
        }
        None
    }

    fn complete(&mut self, request: HandshakeRequest) -> HandshakeEvent {
        self.phase = HandshakePhase::Idle;
        self.elapsed_s = 0.0;
        HandshakeEvent::Completed(request)
    }

    /// Writes the reserved exchange slots (Stanford only; Auto leaves the block untouched).
    pub(crate) fn write_krl(&self, krl: &mut KrlData) {
        if let KrlConvention::Stanford(cfg) = self.convention {
            krl.int[STANFORD_REQUEST_SLOT] = self.word;
            krl.int[STANFORD_STRATEGY_SLOT] = cfg.strategy.krl_code();
        }
    }
}
