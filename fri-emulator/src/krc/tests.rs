//! The KRC against the fri crate's own remote session, in process (no sockets).

use fri::session::{STANFORD_KRL_STARTED, STANFORD_KRL_STATE_SLOT};
use fri::{
    CmdFlags, Command, FriQuality, FriState, KrlConvention, Measurement, RemoteSession,
    SessionConfig,
};

use super::*;
use crate::config::{EmulatorConfig, KrlProgramKind};
use crate::scenario::Scenario;
use crate::world::World;

struct Rig {
    krc: Krc,
    world: World,
    remote: RemoteSession,
    t: f64,
    dt: f64,
    events: Vec<KrcEvent>,
}

/// What the test remote does with a measurement.
enum Answer {
    /// Mirror / hold (session decides).
    Hold,
    /// Command these joints in command mode.
    Joints([f64; 7]),
    /// No answer.
    Silent,
    /// Answer, then let the closure mangle the datagram.
    Mangle(fn(&mut [u8])),
}

impl Rig {
    fn new(config: EmulatorConfig, convention: KrlConvention) -> Self {
        let world = World::new(&config, &Scenario::default());
        let q0 = world.state().q;
        let krc = Krc::new(&config, *world.kinematics(), q0);
        let remote = RemoteSession::new(SessionConfig {
            convention,
            cmd_flags: CmdFlags::JNTPOS,
        })
        .unwrap();
        Self {
            krc,
            world,
            remote,
            t: 0.0,
            dt: config.timing.sample_time_s,
            events: Vec::new(),
        }
    }

    fn cycle(&mut self, answer: Answer) -> Option<Receipt> {
        let target = self.krc.begin_cycle(self.t);
        let arm = *self.world.step(self.dt, &target);
        let mut buf = [0u8; 916];
        let len = self.krc.build_measurement(self.t, &arm, &mut buf)?;
        let msr = Measurement::parse(&buf[..len]).unwrap();
        let _status = self.remote.on_measurement(&msr);
        let mut out = [0u8; 376];
        let receipt = match answer {
            Answer::Silent => None,
            Answer::Hold => {
                let n = self.remote.answer(None, &mut out).unwrap();
                Some(self.krc.on_datagram(self.t + 0.0002, &out[..n]))
            }
            Answer::Joints(q) => {
                let n = self.remote.answer(Some(&q), &mut out).unwrap();
                Some(self.krc.on_datagram(self.t + 0.0002, &out[..n]))
            }
            Answer::Mangle(f) => {
                let n = self.remote.answer(None, &mut out).unwrap();
                f(&mut out[..n]);
                Some(self.krc.on_datagram(self.t + 0.0002, &out[..n]))
            }
        };
        while let Some(e) = self.krc.poll_event() {
            self.events.push(e);
        }
        self.t += self.dt;
        receipt
    }

    fn run_until_command(&mut self, max: usize) -> usize {
        for k in 0..max {
            self.cycle(Answer::Hold);
            if self.krc.state() == FriState::Command {
                return k;
            }
        }
        panic!(
            "no command mode after {max} cycles; quality {:?}",
            self.krc.quality()
        );
    }
}

fn config() -> EmulatorConfig {
    let mut c = EmulatorConfig::default();
    c.krl.start_after_perfect_cycles = 20;
    c
}

#[test]
fn auto_reaches_perfect_then_command_mode_and_the_arm_follows() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    for _ in 0..15 {
        rig.cycle(Answer::Hold);
    }
    assert_eq!(rig.krc.quality(), FriQuality::Perfect);
    assert_eq!(rig.krc.state(), FriState::Monitor);
    // PERFECT from cycle 10 on (min_packets), then 20 PERFECT cycles before friStart.
    let k = rig.run_until_command(100);
    assert!(
        15 + k >= 29,
        "KRL waits for 20 PERFECT cycles (entered at {})",
        15 + k
    );
    let mut q: [f64; 7] = rig.krc.target().into();
    for _ in 0..200 {
        q[0] += 0.001; // 0.2 rad/s at 5 ms
        assert_eq!(rig.cycle(Answer::Joints(q)), Some(Receipt::Applied));
    }
    rig.cycle(Answer::Hold);
    let measured = rig.world.state().q[0];
    assert!(
        (measured - q[0]).abs() < 1e-6,
        "arm follows: {measured} vs {}",
        q[0]
    );
    assert_eq!(rig.krc.counters().fallbacks, 0);
    let msr = rig.krc.last_measurement();
    assert!(
        (f64::from(msr.data.cmd_jnt_pos[0] + msr.data.cmd_jnt_pos_fri_offset[0]) - q[0]).abs()
            < 1e-5
    );
}

#[test]
fn a_jump_in_the_command_falls_back_with_an_error() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    rig.run_until_command(200);
    let mut q: [f64; 7] = rig.krc.target().into();
    q[3] += 0.05; // 10 rad/s at 5 ms
    let receipt = rig.cycle(Answer::Joints(q));
    assert!(
        matches!(
            receipt,
            Some(Receipt::Rejected(Violation::VelocityLimit { joint: 3, .. }))
        ),
        "{receipt:?}"
    );
    assert_eq!(rig.krc.state(), FriState::Monitor);
    assert!(
        rig.events
            .iter()
            .any(|e| matches!(e, KrcEvent::Violation { fallback: true, .. }))
    );
    // The auto program does not restart by default, and the arm holds where it was.
    let held = rig.krc.target();
    for _ in 0..200 {
        rig.cycle(Answer::Hold);
    }
    assert_eq!(rig.krc.state(), FriState::Monitor);
    assert_eq!(rig.krc.target(), held);
}

#[test]
fn position_limit_and_non_finite_are_refused() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    rig.run_until_command(200);
    // The session refuses NaN itself, so mangle the datagram: jntPos[0] at offset 144.
    let receipt = rig.cycle(Answer::Mangle(|b| {
        b[144..148].copy_from_slice(&f32::NAN.to_le_bytes())
    }));
    assert!(
        matches!(
            receipt,
            Some(Receipt::Rejected(Violation::NonFinite { joint: 0 }))
        ),
        "{receipt:?}"
    );

    let mut cfg = config();
    cfg.robot.initial_joints_deg[0] = 169.0; // 1 degree from the A1 limit
    let mut rig = Rig::new(cfg, KrlConvention::Auto);
    rig.run_until_command(200);
    let mut q: [f64; 7] = rig.krc.target().into();
    let mut receipt = None;
    for _ in 0..100 {
        q[0] += 0.005;
        receipt = rig.cycle(Answer::Joints(q));
        if rig.krc.state() != FriState::Command {
            break;
        }
    }
    assert!(
        matches!(
            receipt,
            Some(Receipt::Rejected(Violation::PositionLimit { joint: 0, .. }))
        ),
        "{receipt:?}"
    );
}

#[test]
fn changed_flags_fall_back() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    rig.run_until_command(200);
    // Flip JNTTRQ on in cmdFlags (offset 140).
    let receipt = rig.cycle(Answer::Mangle(|b| {
        b[140..144].copy_from_slice(&0x0005u32.to_le_bytes())
    }));
    assert!(matches!(
        receipt,
        Some(Receipt::Rejected(Violation::FlagsChanged {
            active: 1,
            received: 5
        }))
    ));
}

#[test]
fn answers_that_stop_coming_are_bridged_then_fall_back() {
    let cfg = config();
    let max = cfg.krc.max_consecutive_misses as usize;
    let mut rig = Rig::new(cfg, KrlConvention::Auto);
    rig.run_until_command(200);
    for _ in 0..=max {
        rig.cycle(Answer::Silent);
        assert_eq!(rig.krc.state(), FriState::Command);
    }
    rig.cycle(Answer::Silent);
    assert_eq!(rig.krc.state(), FriState::Monitor);
    assert!(rig.events.iter().any(|e| matches!(
        e,
        KrcEvent::Violation {
            violation: Violation::AnswersStopped { .. },
            fallback: true,
            ..
        }
    )));
    assert!(rig.krc.stats().miss_counter as usize > max);
}

#[test]
fn a_non_mirroring_answer_refuses_the_start() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    for _ in 0..60 {
        // jntPos[2] += 0.01 rad on every answer: no mirroring.
        rig.cycle(Answer::Mangle(|b| {
            let v = f32::from_le_bytes([b[152], b[153], b[154], b[155]]) + 0.01;
            b[152..156].copy_from_slice(&v.to_le_bytes());
        }));
    }
    assert_eq!(rig.krc.state(), FriState::Monitor);
    assert!(rig.krc.counters().refused_starts >= 1);
    assert!(rig.krc.counters().mirror_violations >= 50);
    assert!(rig.events.iter().any(|e| matches!(
        e,
        KrcEvent::Violation {
            violation: Violation::MirrorMismatch { .. },
            refused_start: true,
            ..
        }
    )));
}

#[test]
fn late_duplicate_and_malformed_answers_are_counted() {
    let mut rig = Rig::new(config(), KrlConvention::Auto);
    for _ in 0..5 {
        rig.cycle(Answer::Hold);
    }
    // A second copy of an answer: duplicate.
    let target = rig.krc.begin_cycle(rig.t);
    let arm = *rig.world.step(rig.dt, &target);
    let mut buf = [0u8; 916];
    let len = rig.krc.build_measurement(rig.t, &arm, &mut buf).unwrap();
    let msr = Measurement::parse(&buf[..len]).unwrap();
    let _ = rig.remote.on_measurement(&msr);
    let mut out = [0u8; 376];
    let n = rig.remote.answer(None, &mut out).unwrap();
    assert_eq!(rig.krc.on_datagram(rig.t, &out[..n]), Receipt::Monitor);
    assert_eq!(rig.krc.on_datagram(rig.t, &out[..n]), Receipt::Duplicate);
    assert!(matches!(
        rig.krc.on_datagram(rig.t, &out[..100]),
        Receipt::Malformed(_)
    ));
    rig.t += rig.dt;
    // The same answer after the next measurement went out: late.
    let target = rig.krc.begin_cycle(rig.t);
    let arm = *rig.world.step(rig.dt, &target);
    rig.krc.build_measurement(rig.t, &arm, &mut buf).unwrap();
    assert_eq!(rig.krc.on_datagram(rig.t, &out[..n]), Receipt::Late);
    let mut foreign = Command::parse(&out[..n]).unwrap();
    foreign.head.refl_seq_count = rig.krc.last_seq().wrapping_add(100);
    foreign.emit(&mut out).unwrap();
    assert_eq!(rig.krc.on_datagram(rig.t, &out[..n]), Receipt::Unmatched);
    let c = rig.krc.counters();
    assert_eq!(
        (
            c.duplicate_answers,
            c.malformed,
            c.late_answers,
            c.unmatched_answers
        ),
        (1, 1, 1, 1)
    );
}

#[test]
fn stanford_request_acknowledge_with_the_fri_session() {
    let mut cfg = config();
    cfg.krl.convention = KrlProgramKind::Stanford;
    let mut rig = Rig::new(cfg, KrlConvention::Stanford(fri::StanfordConfig::default()));
    for _ in 0..200 {
        rig.cycle(Answer::Hold);
    }
    assert_eq!(
        rig.krc.state(),
        FriState::Monitor,
        "Stanford KRL waits for a request"
    );
    rig.remote.request_command_mode().unwrap();
    rig.run_until_command(50);
    rig.cycle(Answer::Hold);
    assert_eq!(
        rig.krc.last_measurement().krl.int[STANFORD_KRL_STATE_SLOT],
        STANFORD_KRL_STARTED
    );
    rig.remote.request_monitor_mode().unwrap();
    for _ in 0..5 {
        rig.cycle(Answer::Hold);
    }
    assert_eq!(rig.krc.state(), FriState::Monitor);
    assert_eq!(rig.krc.counters().stops, 1);
    rig.remote.request_close().unwrap();
    let mut sent = 0;
    for _ in 0..100 {
        if rig.cycle(Answer::Hold).is_none() && rig.krc.interface_closed() {
            break;
        }
        sent += 1;
    }
    assert!(
        rig.krc.interface_closed(),
        "friClose ends the measurements after {sent}"
    );
    assert!(
        rig.events
            .iter()
            .any(|e| matches!(e, KrcEvent::Closed { .. }))
    );
}
