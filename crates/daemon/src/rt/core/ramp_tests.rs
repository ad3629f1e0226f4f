//! The gain ramp against the fault state: a reload accepted while a fault is latched must
//! reach its target gains in `ramp_s`, not one cycle per `clear-fault`.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;

use fri::{FriQuality, FriState, Measurement};
use netft::RdtRecord;

use crate::config::Config;
use crate::rt::core::{CycleCore, CycleInput};
use crate::rt::{Monitor, RobotFilter, RtCommand, RtSettings, safety_config, sensor_filtering};

const Q: [f32; 7] = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];

/// A core built from the shipped configuration (5 ms, ramp 0.5 s, stale after 20 ms).
fn core() -> (
    CycleCore,
    Config,
    crossbeam_channel::Receiver<telemetry::Event>,
) {
    let config = Config::shipped().unwrap();
    let settings = RtSettings {
        config: config.clone(),
        robot: RobotFilter {
            ip: IpAddr::V4(Ipv4Addr::LOCALHOST),
            port: None,
        },
        krl: crate::rt::KrlChoice::Auto,
        calibration: netft::Calibration::mini45_si_145_5(),
    };
    let (tx, rx) = crossbeam_channel::bounded(1 << 16);
    let core = CycleCore::new(settings, Arc::new(Monitor::default()), tx, || 0).unwrap();
    (core, config, rx)
}

/// Drives the core: one measurement per call (command mode), with or without a sensor record.
struct Driver {
    core: CycleCore,
    seq: u16,
    tx: [u8; 512],
}

impl Driver {
    fn cycle(&mut self, with_sample: bool) {
        self.seq = self.seq.wrapping_add(1);
        let mut msr = Measurement::default();
        msr.head.send_seq_count = self.seq;
        msr.intf.state = FriState::Command;
        msr.intf.quality = FriQuality::Perfect;
        msr.intf.desired_msr_sample_time = 0.005;
        msr.intf.desired_cmd_sample_time = 0.005;
        msr.robot.power = 0x7f;
        msr.data.msr_jnt_pos = Q;
        msr.data.cmd_jnt_pos = Q;
        let sample = with_sample.then_some(RdtRecord {
            rdt_sequence: u32::from(self.seq),
            ft_sequence: u32::from(self.seq),
            counts: [0; 6],
            ..RdtRecord::default()
        });
        let input = CycleInput {
            msr: &msr,
            sample,
            sensor_lost_total: 0,
            rx_ns: u64::from(self.seq) * 5_000_000,
        };
        let _ = self.core.step(&input, &mut self.tx);
    }
}

#[test]
fn a_reload_while_a_fault_is_latched_ramps_to_its_gains_without_clear_faults() {
    let (core, config, _events) = core();
    let mut d = Driver {
        core,
        seq: 0,
        tx: [0; 512],
    };
    for _ in 0..20 {
        d.cycle(true);
    }
    assert!(
        d.core.supervisor.fault().is_none(),
        "no fault while streaming"
    );
    // The sensor goes quiet: a stale-sensor fault latches and the core holds.
    for _ in 0..20 {
        d.cycle(false);
    }
    assert!(d.core.supervisor.fault().is_some(), "stale sensor latched");

    let mut spec = *config.gains.spec();
    spec.admittance.k_p *= 2.0;
    let target = control::Gains::new(spec).unwrap();
    let before = d.core.gains;
    d.core.apply(RtCommand::Update {
        gains: target,
        safety: safety_config(&config.limits, &config.robot.model),
        filtering: sensor_filtering(&config.sensor.conditioning),
        ramp_s: config.reload.ramp_s,
    });
    assert!(
        d.core.ramp.is_some(),
        "commanding: the new gains are ramped"
    );
    let cycles = (config.reload.ramp_s / config.robot.sample_time_s).ceil() as usize;
    // Half-way, still held: blended, neither the old nor the new gains.
    for _ in 0..cycles / 2 {
        d.cycle(false);
    }
    assert!(d.core.supervisor.fault().is_some(), "still latched");
    assert_ne!(d.core.gains, before, "the ramp advances in the hold");
    assert_ne!(d.core.gains, target);
    for _ in cycles / 2..cycles {
        d.cycle(false);
    }
    assert!(
        d.core.supervisor.fault().is_some(),
        "no clear-fault was sent"
    );
    assert!(d.core.ramp.is_none(), "the ramp ended after ramp_s");
    assert_eq!(d.core.gains, target);
    assert_eq!(d.core.record.output.status_flags & 0b10, 0, "ramp flag off");

    // Recovery needs one clear-fault, with the stream back.
    d.cycle(true);
    d.core.apply(RtCommand::ClearFault);
    d.cycle(true);
    assert!(d.core.supervisor.fault().is_none());
    assert_eq!(d.core.gains, target);
}

#[test]
fn leaving_command_mode_ends_a_ramp_with_its_target() {
    let (core, config, _events) = core();
    let mut d = Driver {
        core,
        seq: 0,
        tx: [0; 512],
    };
    for _ in 0..5 {
        d.cycle(true);
    }
    let mut spec = *config.gains.spec();
    spec.admittance.k_p *= 2.0;
    let target = control::Gains::new(spec).unwrap();
    d.core.apply(RtCommand::Update {
        gains: target,
        safety: safety_config(&config.limits, &config.robot.model),
        filtering: sensor_filtering(&config.sensor.conditioning),
        ramp_s: config.reload.ramp_s,
    });
    assert!(d.core.ramp.is_some());
    // The KRC drops to monitor mode (here: drives off).
    d.seq = d.seq.wrapping_add(1);
    let mut msr = Measurement::default();
    msr.head.send_seq_count = d.seq;
    msr.intf.state = FriState::Monitor;
    msr.intf.quality = FriQuality::Perfect;
    msr.intf.desired_msr_sample_time = 0.005;
    msr.intf.desired_cmd_sample_time = 0.005;
    msr.data.msr_jnt_pos = Q;
    let input = CycleInput {
        msr: &msr,
        sample: None,
        sensor_lost_total: 0,
        rx_ns: u64::from(d.seq) * 5_000_000,
    };
    let _ = d.core.step(&input, &mut d.tx);
    assert!(d.core.ramp.is_none());
    assert_eq!(d.core.gains, target);
}
