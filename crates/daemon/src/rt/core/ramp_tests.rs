//! The gain ramp against the fault state: a reload accepted while a fault is latched must
//! reach its target gains in `ramp_s`, not one cycle per `clear-fault`.

use fri::FriState;

use super::test_support::{Driver, core, input, measurement};
use crate::rt::{RtCommand, safety_config, sensor_filtering};

#[test]
fn a_reload_while_a_fault_is_latched_ramps_to_its_gains_without_clear_faults() {
    let (core, config) = core();
    let mut d = Driver::new(core);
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
    let (core, config) = core();
    let mut d = Driver::new(core);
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
    let mut msr = measurement(d.seq, FriState::Monitor);
    msr.robot.power = 0;
    let _ = d.core.step(&input(&msr, None), &mut d.tx);
    assert!(d.core.ramp.is_none());
    assert_eq!(d.core.gains, target);
}
