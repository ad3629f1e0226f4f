//! The stages of a cycle one by one ([`CycleCore::sense`], [`CycleCore::supervise`],
//! [`CycleCore::command`], [`CycleCore::answer`]) and what the core reports: events with
//! its own cycle number, counters in its own state.

use control::safety::{FaultKind, SensorHealth};
use fri::FriState;
use telemetry::EventKind;

use super::test_support::{Driver, Q, core, input, measurement, sample};
use crate::rt::RtCommand;
use crate::rt::monitor::RtState;

fn q64() -> [f64; 7] {
    Q.map(f64::from)
}

#[test]
fn sense_takes_a_fresh_measurement_and_its_sensor_record() {
    let (mut core, _) = core();
    let msr = measurement(7, FriState::Monitor);
    let sensed = core.sense(&input(&msr, None)).expect("fresh");
    assert_eq!(sensed.cycle(), 1);
    assert_eq!(sensed.q, q64());
    assert_eq!(sensed.health, SensorHealth::Stale, "no record yet");
    assert_eq!(sensed.rx_ns, 7 * 5_000_000);
    assert_eq!(core.cycle(), 1, "the cycle number is the core's own");
    assert_eq!(core.counters().fri_state, FriState::Monitor.to_wire());

    let msr = measurement(8, FriState::Monitor);
    let sensed = core.sense(&input(&msr, Some(sample(8)))).expect("fresh");
    assert_eq!(sensed.cycle(), 2);
    assert_eq!(sensed.health, SensorHealth::Ok);
    assert_eq!(sensed.period_ns, 5_000_000);
    assert_eq!(sensed.sample, Some(sample(8)));
}

#[test]
fn sense_refuses_a_duplicate_and_counts_it() {
    let (mut core, _) = core();
    let msr = measurement(1, FriState::Monitor);
    assert!(core.sense(&input(&msr, None)).is_some());
    assert!(
        core.sense(&input(&msr, None)).is_none(),
        "same sendSeqCount"
    );
    assert_eq!(core.cycles_processed(), 1);
    assert_eq!(core.cycle(), 1);
    assert_eq!(core.counters().stale_measurements, 1);
}

#[test]
fn sense_counts_lost_measurements() {
    let (mut core, _) = core();
    let first = measurement(1, FriState::Monitor);
    let _ = core.sense(&input(&first, None));
    let after_gap = measurement(4, FriState::Monitor);
    let sensed = core.sense(&input(&after_gap, None)).expect("fresh");
    assert_eq!(sensed.status.lost_measurements, 2);
    assert_eq!(core.counters().lost_measurements, 2);
}

#[test]
fn supervise_latches_a_foreign_sample_time_and_reports_it() {
    let (mut core, _) = core();
    let mut msr = measurement(1, FriState::Command);
    msr.intf.desired_msr_sample_time = 0.002;
    let sensed = core.sense(&input(&msr, Some(sample(1)))).expect("fresh");
    assert!(
        core.supervise(&sensed.arrived()),
        "command mode commands, held or not"
    );
    let c = core.counters();
    assert_eq!(c.fault.bits, FaultKind::SampleTime.bit());
    assert_eq!((c.fault.cycle, c.faults_total), (1, 1));
    assert_eq!(c.fault.value, f64::from(0.002f32));
    assert_eq!(c.fault.limit, 0.005);
    assert_eq!(c.state, RtState::Fault);
    let mut tx = [0; 512];
    let outcome = core.answer(&sensed, None, &mut tx);
    let kinds: Vec<EventKind> = outcome.events.iter().map(|e| e.kind).collect();
    assert!(kinds.contains(&EventKind::Fault {
        flags: FaultKind::SampleTime.bit()
    }));
    assert!(
        outcome
            .events
            .iter()
            .all(|e| e.cycle == 1 && e.stamp_ns == 5_000_000)
    );
}

#[test]
fn supervise_in_monitor_mode_does_not_command() {
    let (mut core, _) = core();
    let msr = measurement(1, FriState::Monitor);
    let sensed = core.sense(&input(&msr, Some(sample(1)))).expect("fresh");
    assert!(!core.supervise(&sensed.arrived()));
    assert_eq!(core.counters().state, RtState::Monitor);
    assert_eq!(core.counters().fault.bits, 0);
}

#[test]
fn command_runs_the_controller_from_the_measured_pose() {
    let (mut core, _) = core();
    let msr = measurement(1, FriState::Command);
    let sensed = core.sense(&input(&msr, Some(sample(1)))).expect("fresh");
    assert!(core.supervise(&sensed.arrived()));
    let q_cmd = core.command(&sensed);
    // At rest at the start pose with no force the command stays at the pose.
    for (c, q) in q_cmd.iter().zip(q64()) {
        assert!((c - q).abs() < 1e-6, "{c} vs {q}");
    }
    let c = core.counters();
    assert_eq!(c.state, RtState::Commanding);
    assert_eq!(c.command_cycles, 1);
    assert_eq!(c.fault.bits, 0);
}

#[test]
fn command_holds_once_the_sensor_is_stale() {
    let (core, _) = core();
    let mut d = Driver::new(core);
    let _ = d.cycle(true);
    // stale_after_s = 0.02: the fifth cycle without a record is stale.
    let mut held = None;
    for _ in 0..10 {
        let outcome = d.cycle(false);
        if outcome.events.iter().any(|e| {
            e.kind
                == EventKind::Fault {
                    flags: FaultKind::SensorStale.bit(),
                }
        }) {
            held = Some(d.core.cycle());
        }
    }
    assert!(held.is_some(), "a stale-sensor fault was raised");
    let c = d.core.counters();
    assert_eq!(c.fault.bits, FaultKind::SensorStale.bit());
    assert_eq!(c.state, RtState::Fault);
    assert!(d.core.hold.is_some());
    assert_eq!(
        d.core.record().output.status_flags & 0b100,
        0b100,
        "hold flag"
    );
}

#[test]
fn answer_hands_over_the_events_of_the_cycle_once() {
    let (mut core, _) = core();
    let msr = measurement(1, FriState::Monitor);
    let sensed = core.sense(&input(&msr, None)).expect("fresh");
    let _ = core.supervise(&sensed.arrived());
    let mut tx = [0; 512];
    let outcome = core.answer(&sensed, None, &mut tx);
    assert!(outcome.answer.is_some() && outcome.recorded && !outcome.commanded);
    let kinds: Vec<EventKind> = outcome.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            EventKind::FriStateChanged { from: 0, to: 1 },
            EventKind::FriQualityChanged { from: 0, to: 3 },
            EventKind::ControllerStateChanged {
                from: RtState::Starting as u8,
                to: RtState::Monitor as u8
            },
        ]
    );
    core.finish_cycle(&msr);
    let msr = measurement(2, FriState::Monitor);
    let outcome = core.step(&input(&msr, None), &mut tx);
    assert!(outcome.events.is_empty(), "nothing new happened");
}

#[test]
fn a_command_reports_its_events_with_the_cycles_before_it() {
    let (core, _) = core();
    let mut d = Driver::new(core);
    for _ in 0..3 {
        let _ = d.cycle_in(FriState::Monitor, true);
    }
    let events = d.core.apply(RtCommand::Tare { samples: 10 });
    let kinds: Vec<EventKind> = events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [EventKind::TareRequested {
            after_cycles: 3,
            samples: 10
        }]
    );
    assert!(events.iter().all(|e| e.cycle == 3));
    let events = d.core.apply(RtCommand::Shutdown);
    assert!(
        events
            .iter()
            .any(|e| e.kind == EventKind::ShutdownRequested { after_cycles: 3 })
    );
    assert!(
        d.core.stop_requested(),
        "in monitor mode a shutdown is immediate"
    );
    let events = d.core.finish();
    assert_eq!(d.core.counters().state, RtState::Stopped);
    assert!(events.iter().any(|e| e.kind
        == EventKind::ControllerStateChanged {
            from: RtState::Stopping as u8,
            to: RtState::Stopped as u8
        }));
}
