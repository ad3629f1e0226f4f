//! The Stanford request/acknowledge convention against a scripted KRL program that follows
//! `config/krl/dq_admittance_stanford.src` (level-triggered words in the exchange block).

mod common;

use common::{mirror, msr, sent};
use fri::session::{
    STANFORD_CLOSE_CODE_SLOT, STANFORD_KRL_CLOSED, STANFORD_KRL_STARTED, STANFORD_KRL_STATE_SLOT,
    STANFORD_KRL_STOPPED, STANFORD_REQUEST_SLOT, STANFORD_REQUEST_START, STANFORD_REQUEST_STOP,
    STANFORD_STRATEGY_SLOT,
};
use fri::{
    ControlStrategy, FriError, FriQuality, FriState, HandshakeEvent, HandshakePhase,
    HandshakeRequest, KrlConvention, Mode, ModeExit, RemoteSession, SessionConfig, StanfordConfig,
};

/// The KRL loop of `dq_admittance_stanford.src`, one poll per measurement.
struct ScriptedKrl {
    state: FriState,
    word: i32,
    close_code: i32,
    /// When false, friStart "fails" (quality too low) and returns #MON.
    start_succeeds: bool,
    seq: u16,
    closed: bool,
}

impl ScriptedKrl {
    fn new() -> Self {
        Self {
            state: FriState::Monitor,
            word: STANFORD_KRL_STOPPED,
            close_code: 30,
            start_succeeds: true,
            seq: 0,
            closed: false,
        }
    }

    fn poll(&mut self, request: i32) {
        if self.closed {
            return;
        }
        if request == STANFORD_REQUEST_START && self.word != STANFORD_KRL_STARTED {
            if self.start_succeeds {
                self.state = FriState::Command;
            }
            self.word = STANFORD_KRL_STARTED;
        } else if request == STANFORD_REQUEST_STOP && self.word != STANFORD_KRL_STOPPED {
            self.state = FriState::Monitor;
            self.word = STANFORD_KRL_STOPPED;
        } else if request == self.close_code {
            self.state = FriState::Off;
            self.word = STANFORD_KRL_CLOSED;
            self.closed = true;
        }
    }

    fn measurement(&mut self, refl: u16) -> fri::Measurement {
        self.seq = self.seq.wrapping_add(1);
        let mut m = msr(self.seq, refl, self.state, FriQuality::Perfect, 0x7F);
        m.krl.int[STANFORD_KRL_STATE_SLOT] = self.word;
        m.krl.int[STANFORD_CLOSE_CODE_SLOT] = self.close_code;
        m
    }
}

fn stanford_session(strategy: ControlStrategy) -> RemoteSession {
    RemoteSession::new(SessionConfig {
        convention: KrlConvention::Stanford(StanfordConfig {
            strategy,
            ..StanfordConfig::default()
        }),
        ..SessionConfig::default()
    })
    .expect("valid config")
}

/// One cycle: KRC sends, remote answers, KRL polls the answer. Returns status and command.
fn cycle(
    s: &mut RemoteSession,
    krl: &mut ScriptedKrl,
    q: Option<&[f64; 7]>,
) -> (fri::CycleStatus, fri::Command) {
    let m = krl.measurement(s.send_seq_count());
    let st = s.on_measurement(&m);
    let mut buf = [0u8; 376];
    let len = s.answer(q, &mut buf).expect("answer");
    let cmd = sent(&buf, len);
    krl.poll(cmd.krl.int[STANFORD_REQUEST_SLOT]);
    (st, cmd)
}

#[test]
fn start_and_stop_by_request() {
    let mut s = stanford_session(ControlStrategy::JointImpedance);
    let mut krl = ScriptedKrl::new();
    let (_, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], 0, "nothing asked yet");
    assert_eq!(cmd.krl.int[STANFORD_STRATEGY_SLOT], 30);
    assert_eq!(krl.state, FriState::Monitor);

    s.request_command_mode().expect("stanford takes requests");
    let (st, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(st.handshake, HandshakePhase::StartPending);
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_START);
    assert_eq!(cmd.cmd.jnt_pos, mirror());

    let q = [0.2; 7];
    let (st, cmd) = cycle(&mut s, &mut krl, Some(&q));
    assert!(st.entered_command_mode);
    assert_eq!(st.mode, Mode::Command);
    assert_eq!(
        st.handshake_event,
        Some(HandshakeEvent::Completed(HandshakeRequest::Start))
    );
    assert_eq!(st.handshake, HandshakePhase::Idle);
    assert_eq!(cmd.cmd.jnt_pos, [0.2f32; 7]);
    // The start word stays (it is a level); KRL does not start twice.
    for _ in 0..5 {
        let (st, cmd) = cycle(&mut s, &mut krl, Some(&q));
        assert_eq!(st.mode, Mode::Command);
        assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_START);
    }

    s.request_monitor_mode().expect("stop");
    let (st, cmd) = cycle(&mut s, &mut krl, Some(&q));
    assert_eq!(st.handshake, HandshakePhase::StopPending);
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_STOP);
    let (st, _) = cycle(&mut s, &mut krl, Some(&q));
    assert_eq!(st.left_command_mode, Some(ModeExit::Requested));
    assert_eq!(
        st.handshake_event,
        Some(HandshakeEvent::Completed(HandshakeRequest::Stop))
    );
}

#[test]
fn fallback_rearms_krl_so_a_later_start_works() {
    let mut s = stanford_session(ControlStrategy::JointPosition);
    let mut krl = ScriptedKrl::new();
    s.request_command_mode().expect("start");
    let _ = cycle(&mut s, &mut krl, None);
    let (st, _) = cycle(&mut s, &mut krl, None);
    assert_eq!(st.mode, Mode::Command);

    // The KRC falls back on its own; KRL's word still says "started".
    krl.state = FriState::Monitor;
    let (st, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(st.left_command_mode, Some(ModeExit::Fallback));
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_STOP);
    assert_eq!(krl.word, STANFORD_KRL_STOPPED, "KRL re-armed by friStop");
    // Stays in monitor mode until asked again.
    for _ in 0..10 {
        let (st, _) = cycle(&mut s, &mut krl, None);
        assert_eq!(st.mode, Mode::Monitor);
    }
    s.request_command_mode().expect("start again");
    let mut entered = false;
    for _ in 0..4 {
        let (st, _) = cycle(&mut s, &mut krl, None);
        entered |= st.entered_command_mode;
    }
    assert!(entered);
}

#[test]
fn failed_fri_start_is_retried_then_times_out() {
    let mut s = stanford_session(ControlStrategy::JointPosition);
    let mut krl = ScriptedKrl::new();
    krl.start_succeeds = false;
    s.request_command_mode().expect("start");
    let mut words = [0i32; 4];
    for w in words.iter_mut() {
        let (_, cmd) = cycle(&mut s, &mut krl, None);
        *w = cmd.krl.int[STANFORD_REQUEST_SLOT];
    }
    // start -> (KRL says started but MON) stop -> start -> stop ...
    assert_eq!(words, [10, 20, 10, 20]);
    // 120 s at 2 ms = 60 000 cycles; bounded loop.
    let mut timed_out = None;
    for i in 0..61_000u32 {
        let (st, _) = cycle(&mut s, &mut krl, None);
        if st.handshake_event == Some(HandshakeEvent::TimedOut(HandshakeRequest::Start)) {
            timed_out = Some(i);
            break;
        }
    }
    let i = timed_out.expect("start times out");
    assert!((59_990..60_000).contains(&i), "timed out after {i} cycles");
    // Withdrawn: the word is a stop, so KRL will not start later by itself.
    krl.start_succeeds = true;
    for _ in 0..10 {
        let (st, cmd) = cycle(&mut s, &mut krl, None);
        assert_eq!(st.mode, Mode::Monitor);
        assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_STOP);
    }
}

#[test]
fn close_ends_the_krl_program() {
    let mut s = stanford_session(ControlStrategy::JointPosition);
    let mut krl = ScriptedKrl::new();
    krl.close_code = 40;
    s.request_command_mode().expect("start");
    let _ = cycle(&mut s, &mut krl, None);
    let (st, _) = cycle(&mut s, &mut krl, None);
    assert_eq!(st.mode, Mode::Command);
    s.request_close().expect("close");
    let (_, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(
        cmd.krl.int[STANFORD_REQUEST_SLOT], 40,
        "the close code KRL announced"
    );
    let (st, _) = cycle(&mut s, &mut krl, None);
    assert_eq!(st.left_command_mode, Some(ModeExit::Requested));
    assert_eq!(
        st.handshake_event,
        Some(HandshakeEvent::Completed(HandshakeRequest::Close))
    );
    assert_eq!(st.handshake, HandshakePhase::Closed);
    assert!(matches!(
        s.request_command_mode(),
        Err(FriError::HandshakeUnsupported { .. })
    ));
}

#[test]
fn stale_krl_word_from_a_previous_session_is_reset_first() {
    // The daemon restarted while KRL still believed it was started (state MON).
    let mut s = stanford_session(ControlStrategy::JointPosition);
    let mut krl = ScriptedKrl::new();
    krl.word = STANFORD_KRL_STARTED;
    s.request_command_mode().expect("start");
    let (_, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_STOP);
    let (_, cmd) = cycle(&mut s, &mut krl, None);
    assert_eq!(cmd.krl.int[STANFORD_REQUEST_SLOT], STANFORD_REQUEST_START);
    let (st, _) = cycle(&mut s, &mut krl, None);
    assert!(st.entered_command_mode);
}
