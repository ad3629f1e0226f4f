//! A core built from the shipped configuration and measurements to drive it (unit tests).

use std::net::{IpAddr, Ipv4Addr};

use fri::{FriQuality, FriState, Measurement};
use netft::RdtRecord;

use super::{CycleCore, CycleInput, CycleOutcome};
use crate::config::Config;
use crate::rt::{KrlChoice, RobotFilter, RtSettings};

/// The joint positions every test measurement carries, rad.
pub(super) const Q: [f32; 7] = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];

/// A core built from the shipped configuration (5 ms, ramp 0.5 s, stale after 20 ms).
pub(super) fn core() -> (CycleCore, Config) {
    let config = Config::shipped().unwrap();
    let settings = RtSettings {
        config: config.clone(),
        robot: RobotFilter {
            ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: None,
        },
        krl: KrlChoice::Auto,
        calibration: netft::Calibration::mini45_si_145_5(),
    };
    (CycleCore::new(settings).unwrap(), config)
}

/// A measurement at 5 ms in `state`, quality PERFECT, drives on.
pub(super) fn measurement(seq: u16, state: FriState) -> Measurement {
    let mut msr = Measurement::default();
    msr.head.send_seq_count = seq;
    msr.intf.state = state;
    msr.intf.quality = FriQuality::Perfect;
    msr.intf.desired_msr_sample_time = 0.005;
    msr.intf.desired_cmd_sample_time = 0.005;
    msr.robot.power = 0x7f;
    msr.data.msr_jnt_pos = Q;
    msr.data.cmd_jnt_pos = Q;
    msr
}

/// A sensor record numbered `seq` with zero counts.
pub(super) fn sample(seq: u16) -> RdtRecord {
    RdtRecord {
        rdt_sequence: u32::from(seq),
        ft_sequence: u32::from(seq),
        counts: [0; 6],
        ..RdtRecord::default()
    }
}

/// The inputs of a cycle for `msr`, received at `seq` x 5 ms.
pub(super) fn input(msr: &Measurement, sample: Option<RdtRecord>) -> CycleInput<'_> {
    CycleInput {
        msr,
        sample,
        sensor_lost_total: 0,
        rx_ns: u64::from(msr.head.send_seq_count) * 5_000_000,
    }
}

/// Drives the core: one measurement per call, with or without a sensor record.
pub(super) struct Driver {
    pub(super) core: CycleCore,
    pub(super) seq: u16,
    pub(super) tx: [u8; 512],
}

impl Driver {
    pub(super) fn new(core: CycleCore) -> Self {
        Self {
            core,
            seq: 0,
            tx: [0; 512],
        }
    }

    /// One whole cycle in `state`.
    pub(super) fn cycle_in(&mut self, state: FriState, with_sample: bool) -> CycleOutcome {
        self.seq = self.seq.wrapping_add(1);
        let msr = measurement(self.seq, state);
        let sample = with_sample.then(|| sample(self.seq));
        self.core.step(&input(&msr, sample), &mut self.tx)
    }

    /// One whole command-mode cycle.
    pub(super) fn cycle(&mut self, with_sample: bool) -> CycleOutcome {
        self.cycle_in(FriState::Command, with_sample)
    }

    /// One command-mode cycle with a sensor record in which the arm is where the last
    /// command put it (an ideal position servo).
    pub(super) fn cycle_following(&mut self) -> CycleOutcome {
        self.seq = self.seq.wrapping_add(1);
        let mut msr = measurement(self.seq, FriState::Command);
        let commanded = self.core.record().output.joint_position_command;
        if commanded.iter().any(|q| *q != 0.0) {
            msr.data.msr_jnt_pos = commanded.map(|q| q as f32);
        }
        let sample = sample(self.seq);
        self.core.step(&input(&msr, Some(sample)), &mut self.tx)
    }
}

/// A core as [`core`], with `realtime.answer = answer`.
pub(super) fn core_answering(answer: crate::config::AnswerMode) -> (CycleCore, Config) {
    let (core, mut config) = core();
    config.realtime.answer = answer;
    let settings = RtSettings {
        config: config.clone(),
        ..core.settings().clone()
    };
    (CycleCore::new(settings).unwrap(), config)
}
