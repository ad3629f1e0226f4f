//! Remote session state machine: mirroring, entry, frozen flags, fallback, sequence counters.

mod common;

use common::{Q_KRL, mirror, msr, sent};
use fri::{
    CmdFlags, FriError, FriQuality as Q, FriState as S, HandshakeEvent, HandshakeRequest,
    KrcSequencer, Mode, ModeExit, RemoteSession, SessionConfig,
};

const POWER: u16 = 0x7F;

fn session() -> RemoteSession {
    RemoteSession::new(SessionConfig::default()).expect("default config is valid")
}

#[test]
fn monitor_mode_mirrors_and_reflects() {
    let mut s = session();
    let mut buf = [0u8; 376];
    for seq in 100..110u16 {
        let st = s.on_measurement(&msr(seq, s.send_seq_count(), S::Monitor, Q::Perfect, POWER));
        assert_eq!(st.mode, Mode::Monitor);
        assert!(!st.entered_command_mode && st.left_command_mode.is_none());
        assert_eq!(st.sample_time_s, f64::from(0.002f32));
        // The controller's command is ignored in monitor mode.
        let len = s.answer(Some(&[9.0; 7]), &mut buf).expect("answer");
        let cmd = sent(&buf, len);
        assert_eq!(cmd.head.refl_seq_count, seq);
        assert_eq!(cmd.head.send_seq_count, seq - 99, "own counter starts at 1");
        assert_eq!(cmd.cmd.jnt_pos, mirror());
        assert_eq!(cmd.cmd.flags, CmdFlags::JNTPOS);
        assert!(fri::geometry::frame_is_rigid(&cmd.cmd.cart_pos, 1e-6));
    }
}

#[test]
fn command_mode_with_drives_off_still_mirrors() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let st = s.on_measurement(&msr(1, 0, S::Command, Q::Perfect, 0));
    assert_eq!(st.mode, Mode::Monitor);
    assert!(!st.drives_powered);
    let len = s.answer(Some(&[0.5; 7]), &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, mirror());
}

#[test]
fn entry_into_command_mode_is_reported_once_and_bumpless() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let _ = s.on_measurement(&msr(1, 0, S::Monitor, Q::Perfect, POWER));
    s.answer(None, &mut buf).expect("answer");

    let st = s.on_measurement(&msr(2, 1, S::Command, Q::Perfect, POWER));
    assert_eq!(st.mode, Mode::Command);
    assert!(st.entered_command_mode);
    assert_eq!(st.command_cycles, 1);
    // No controller output yet: hold the last (mirrored) position, no jump.
    let len = s.answer(None, &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, mirror());

    let st = s.on_measurement(&msr(3, 2, S::Command, Q::Perfect, POWER));
    assert!(!st.entered_command_mode);
    assert_eq!(st.command_cycles, 2);
    let q = [0.11, -0.19, 0.31, 1.21, -0.49, 0.61, -0.69];
    let len = s.answer(Some(&q), &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, q.map(|x| x as f32));
    assert_eq!(s.last_joint_command(), q.map(|x| f64::from(x as f32)));

    // None holds the controller's last command.
    let _ = s.on_measurement(&msr(4, 3, S::Command, Q::Perfect, POWER));
    let len = s.answer(None, &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, q.map(|x| x as f32));
}

#[test]
fn cmd_flags_frozen_in_command_mode() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let jnt_imp = CmdFlags::for_control(fri::FriControl::JointImpedance);
    let _ = s.on_measurement(&msr(1, 0, S::Monitor, Q::Perfect, POWER));
    s.set_cmd_flags(jnt_imp).expect("allowed in monitor mode");
    let len = s.answer(None, &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.flags, jnt_imp);

    // A change asked for between the last monitor answer and the first command-mode
    // measurement must not reach the KRC while it is in command mode.
    s.set_cmd_flags(CmdFlags::JNTPOS)
        .expect("still monitor as far as we know");
    for seq in 2..6u16 {
        let st = s.on_measurement(&msr(seq, seq - 1, S::Command, Q::Perfect, POWER));
        assert_eq!(st.mode, Mode::Command);
        assert_eq!(
            s.set_cmd_flags(CmdFlags::JNTPOS),
            Err(FriError::FlagsFrozen)
        );
        let len = s.answer(Some(&[0.0; 7]), &mut buf).expect("answer");
        assert_eq!(sent(&buf, len).cmd.flags, jnt_imp);
    }
    // Back in monitor mode the pending change is applied.
    let st = s.on_measurement(&msr(6, 5, S::Monitor, Q::Ok, POWER));
    assert_eq!(st.left_command_mode, Some(ModeExit::Fallback));
    let len = s.answer(None, &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.flags, CmdFlags::JNTPOS);
    assert_eq!(s.active_cmd_flags(), CmdFlags::JNTPOS);

    assert_eq!(
        s.set_cmd_flags(CmdFlags::CARTPOS),
        Err(FriError::UnsupportedFlags { bits: 0x0100 })
    );
}

#[test]
fn fallback_to_monitor_resumes_mirroring() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let _ = s.on_measurement(&msr(1, 0, S::Command, Q::Perfect, POWER));
    s.answer(Some(&[1.0; 7]), &mut buf).expect("answer");
    let st = s.on_measurement(&msr(2, 1, S::Monitor, Q::Bad, POWER));
    assert_eq!(st.mode, Mode::Monitor);
    assert_eq!(st.left_command_mode, Some(ModeExit::Fallback));
    assert_eq!(st.command_cycles, 0);
    assert_eq!(st.quality, Q::Bad);
    let len = s.answer(Some(&[1.0; 7]), &mut buf).expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, mirror());
    // Reported once only.
    let st = s.on_measurement(&msr(3, 2, S::Monitor, Q::Bad, POWER));
    assert_eq!(st.left_command_mode, None);
    // Losing drive power in command mode is a fallback as well.
    let _ = s.answer(None, &mut buf).expect("answer");
    let _ = s.on_measurement(&msr(4, 3, S::Command, Q::Perfect, POWER));
    let _ = s.answer(None, &mut buf).expect("answer");
    let st = s.on_measurement(&msr(5, 4, S::Command, Q::Perfect, 0));
    assert_eq!(st.left_command_mode, Some(ModeExit::Fallback));
}

#[test]
fn sequence_counters_wrap() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let mut krc = KrcSequencer::default();
    // 70 000 cycles: both counters wrap past 65535 -> 0.
    let mut wrapped = 0;
    for _ in 0..70_000u32 {
        let head = krc.next_header();
        let mut m = msr(
            head.send_seq_count,
            head.refl_seq_count,
            S::Monitor,
            Q::Perfect,
            POWER,
        );
        m.head = head;
        let st = s.on_measurement(&m);
        assert_eq!(st.lost_measurements, 0);
        assert!(!st.stale && !st.previous_answer_unseen);
        let len = s.answer(None, &mut buf).expect("answer");
        let cmd = sent(&buf, len);
        assert_eq!(cmd.head.refl_seq_count, head.send_seq_count);
        assert_eq!(krc.on_command(&cmd), 0, "answers the latest measurement");
        if cmd.head.send_seq_count == 0 {
            wrapped += 1;
        }
    }
    assert_eq!(wrapped, 1);
    assert_eq!(s.status().cycle, 70_000);
}

#[test]
fn gaps_duplicates_reordering_and_restart() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let _ = s.on_measurement(&msr(65534, 0, S::Monitor, Q::Perfect, POWER));
    s.answer(None, &mut buf).expect("answer");
    // 65535 and 0 lost, 1 arrives.
    let st = s.on_measurement(&msr(1, 1, S::Monitor, Q::Perfect, POWER));
    assert_eq!(st.lost_measurements, 2);
    s.answer(None, &mut buf).expect("answer");
    // Duplicate: stale, not answerable, mode untouched.
    let st = s.on_measurement(&msr(1, 2, S::Command, Q::Perfect, POWER));
    assert!(st.stale);
    assert_eq!(st.mode, Mode::Monitor);
    assert_eq!(
        s.answer(None, &mut buf),
        Err(FriError::NoPendingMeasurement)
    );
    // Late arrival of an older one (65535) is stale too.
    let st = s.on_measurement(&msr(65535, 0, S::Monitor, Q::Perfect, POWER));
    assert!(st.stale);
    // A jump far backwards is held back (a stray or a KRC restart?) ...
    let st = s.on_measurement(&msr(60000, 0, S::Monitor, Q::Perfect, POWER));
    assert!(st.stale && !st.resynced);
    // ... until the next continues from it: a restart, accepted.
    let st = s.on_measurement(&msr(60001, 0, S::Monitor, Q::Perfect, POWER));
    assert!(!st.stale && st.resynced);
    assert_eq!(st.lost_measurements, 0);
    // Our answer to 1 was never reflected (KRC restarted): reported.
    assert!(st.previous_answer_unseen);
    let c = s.sequence_counters();
    assert_eq!((c.lost, c.stale, c.strays, c.resyncs), (2, 2, 0, 1));
}

#[test]
fn a_late_copy_and_a_jump_of_1000_are_counted_once_each() {
    let mut s = session();
    let mut buf = [0u8; 376];
    let mut krc = KrcSequencer::default();
    let mut lost = 0u64;
    let mut cycle = |s: &mut RemoteSession, seq: u16, lost: &mut u64| {
        let st = s.on_measurement(&msr(seq, s.send_seq_count(), S::Command, Q::Perfect, POWER));
        *lost += u64::from(st.lost_measurements);
        if !st.stale {
            s.answer(None, &mut buf).expect("answer");
        }
        st
    };
    for _ in 0..300 {
        let seq = krc.next_header().send_seq_count;
        cycle(&mut s, seq, &mut lost);
    }
    // A copy of a measurement from 1 s ago (200 cycles at 5 ms), then the stream goes on.
    let late = krc.send_seq_count() - 200;
    assert!(cycle(&mut s, late, &mut lost).stale);
    for _ in 0..10 {
        let seq = krc.next_header().send_seq_count;
        assert!(!cycle(&mut s, seq, &mut lost).stale);
    }
    // The counter jumps by 1000 and goes on from there.
    krc.skip(999);
    let jumped = krc.next_header().send_seq_count;
    assert!(cycle(&mut s, jumped, &mut lost).stale, "held back");
    let seq = krc.next_header().send_seq_count;
    let st = cycle(&mut s, seq, &mut lost);
    assert!(st.resynced && !st.stale);
    assert_eq!(st.mode, Mode::Command);
    assert!(!st.entered_command_mode, "a resync is not a new entry");
    let c = s.sequence_counters();
    assert_eq!((c.lost, c.strays, c.resyncs, c.stale), (0, 1, 1, 0));
    assert_eq!(lost, 0);
}

#[test]
fn answer_needs_a_fresh_measurement_and_valid_command() {
    let mut s = session();
    let mut buf = [0u8; 376];
    assert_eq!(
        s.answer(None, &mut buf),
        Err(FriError::NoPendingMeasurement)
    );
    let _ = s.on_measurement(&msr(1, 0, S::Command, Q::Perfect, POWER));
    let mut bad = [0.0; 7];
    bad[4] = f64::NAN;
    assert_eq!(
        s.answer(Some(&bad), &mut buf),
        Err(FriError::InvalidValue {
            field: "joint_command",
            index: 4
        })
    );
    bad[4] = 1e300; // beyond f32
    assert!(matches!(
        s.answer(Some(&bad), &mut buf),
        Err(FriError::InvalidValue { index: 4, .. })
    ));
    let mut small = [0u8; 375];
    assert!(matches!(
        s.answer(None, &mut small),
        Err(FriError::BufferTooSmall { .. })
    ));
    // Nothing was consumed: the hold answer still goes out with counter 1.
    let len = s.answer(None, &mut buf).expect("retry with hold");
    assert_eq!(sent(&buf, len).head.send_seq_count, 1);
    assert_eq!(
        s.answer(None, &mut buf),
        Err(FriError::NoPendingMeasurement)
    );
}

#[test]
fn impedance_and_torque_fields_are_sent() {
    let mut s = session();
    let mut buf = [0u8; 376];
    s.set_joint_impedance(&[1000.0; 7], &[0.7; 7])
        .expect("valid");
    s.set_additional_joint_torque(&[0.5; 7]).expect("valid");
    assert_eq!(
        s.set_joint_impedance(&[-1.0; 7], &[0.7; 7]),
        Err(FriError::InvalidValue {
            field: "joint_stiffness",
            index: 0
        })
    );
    s.krl_out_mut().int[0] = 42;
    let _ = s.on_measurement(&msr(1, 0, S::Monitor, Q::Perfect, POWER));
    let len = s.answer(None, &mut buf).expect("answer");
    let cmd = sent(&buf, len);
    assert_eq!(cmd.cmd.jnt_stiffness, [1000.0; 7]);
    assert_eq!(cmd.cmd.jnt_damping, [0.7; 7]);
    assert_eq!(cmd.cmd.add_jnt_trq, [0.5; 7]);
    assert_eq!(cmd.krl.int[0], 42);
    // Auto convention: the application's slots 14/15 are not touched.
    assert_eq!(cmd.krl.int[15], 0);
    assert_eq!(cmd.krl.int[14], 0);
}

#[test]
fn auto_convention_detects_krl_start_without_requests() {
    let mut s = session();
    let mut buf = [0u8; 376];
    assert_eq!(
        s.request_command_mode(),
        Err(FriError::HandshakeUnsupported { request: "start" })
    );
    assert!(s.request_monitor_mode().is_err());
    assert!(s.request_close().is_err());
    // Quality climbs; the auto KRL program calls friStart at PERFECT.
    let mut seq = 0u16;
    for q in [Q::Unacceptable, Q::Bad, Q::Ok, Q::Perfect] {
        seq += 1;
        let st = s.on_measurement(&msr(seq, s.send_seq_count(), S::Monitor, q, POWER));
        assert_eq!(st.quality, q);
        assert_eq!(st.mode, Mode::Monitor);
        s.answer(None, &mut buf).expect("answer");
    }
    let st = s.on_measurement(&msr(
        seq + 1,
        s.send_seq_count(),
        S::Command,
        Q::Perfect,
        POWER,
    ));
    assert!(st.entered_command_mode);
    assert_eq!(st.handshake_event, None);
    let len = s
        .answer(Some(&Q_KRL.map(f64::from)), &mut buf)
        .expect("answer");
    assert_eq!(sent(&buf, len).cmd.jnt_pos, Q_KRL);
    let _ = HandshakeEvent::Completed(HandshakeRequest::Start); // type is public
}
