//! `realtime.answer = "ahead"` against the controller itself: the answer to measurement k is
//! the controller's step from measurement k-1; anything that makes the prepared command
//! unusable answers as `on_arrival` from the newest measurement; faults latch in the cycle
//! whose data shows them, in both modes alike.

use control::safety::FaultKind;
use control::{ControlInput, Controller, Wrench};
use fri::{FriQuality, FriState, Measurement};

use super::CycleCore;
use super::test_support::{Q, core_answering, input, measurement, sample};
use crate::config::{AnswerMode, Config};
use crate::rt::RtCommand;

/// Measured joints of cycle `k`: joints 1 and 4 move, so every cycle's input differs.
fn q_at(k: u16) -> [f32; 7] {
    let mut q = Q;
    q[0] += 1e-3 * f32::from(k);
    q[3] -= 5e-4 * f32::from(k);
    q
}

fn msr_at(k: u16) -> Measurement {
    let mut msr = measurement(k, FriState::Command);
    msr.data.msr_jnt_pos = q_at(k);
    msr
}

/// One command-mode cycle of `core` at `k` (with a sensor record); the joint command
/// answered and the record's `x_r`.
fn run(core: &mut CycleCore, msr: &Measurement, force_counts: i32) -> ([f64; 7], [f64; 8]) {
    let mut s = sample(msr.head.send_seq_count);
    s.counts[2] = force_counts;
    let mut tx = [0; 512];
    let outcome = core.step(&input(msr, Some(s)), &mut tx);
    assert!(outcome.answer.is_some(), "answered");
    let r = core.record();
    (r.output.joint_position_command, r.output.x_r)
}

/// The controller stepped from `q_at(inputs[i])` in turn (zero wrench); per step the command
/// (as the session sends it, f32) and `x_r`.
fn reference(config: &Config, inputs: &[u16]) -> Vec<([f64; 7], [f64; 8])> {
    let q = |k: u16| q_at(k).map(f64::from);
    let mut c = Controller::new(config.robot.model, q(inputs[0]), None).unwrap();
    inputs
        .iter()
        .map(|&k| {
            let out = c.step(
                &ControlInput {
                    q_measured: q(k),
                    wrench_base: Wrench::ZERO,
                    dt: config.robot.sample_time_s,
                },
                &config.gains,
            );
            (
                out.q_cmd.map(|v| f64::from(v as f32)),
                out.x_r.vec8().into(),
            )
        })
        .collect()
}

#[test]
fn the_answer_to_a_measurement_is_the_step_from_the_one_before() {
    let (mut ahead, config) = core_answering(AnswerMode::Ahead);
    let (mut on_arrival, _) = core_answering(AnswerMode::OnArrival);
    let sent_ahead: Vec<_> = (1..=40).map(|k| run(&mut ahead, &msr_at(k), 0)).collect();
    let sent_now: Vec<_> = (1..=40)
        .map(|k| run(&mut on_arrival, &msr_at(k), 0))
        .collect();
    // On arrival: the step from measurement k answers k.
    let now: Vec<u16> = (1..=40).collect();
    assert_eq!(sent_now, reference(&config, &now));
    // Ahead: the first command-mode cycle has nothing prepared and answers on arrival; from
    // then on the answer to k is the step from k-1.
    let delayed: Vec<u16> = std::iter::once(1).chain(1..40).collect();
    assert_eq!(sent_ahead, reference(&config, &delayed));
    assert_ne!(
        sent_ahead[20], sent_now[20],
        "the inputs move: the delay shows"
    );
    assert_eq!(ahead.counters().command_cycles, 40);
    assert_eq!(ahead.counters().answered_ahead, 39);
    assert_eq!(on_arrival.counters().answered_ahead, 0);
    assert_eq!(ahead.counters().fault.bits, 0);
}

#[test]
fn a_lost_measurement_or_a_command_between_cycles_answers_from_the_newest() {
    let (mut ahead, config) = core_answering(AnswerMode::Ahead);
    let mut sent = Vec::new();
    for k in (1..=20).chain(23..=30) {
        sent.push(run(&mut ahead, &msr_at(k), 0));
    }
    // A tare request between cycles 30 and 31: the prepared command is dropped.
    let _ = ahead.apply(RtCommand::Tare { samples: 2 });
    for k in 31..=35 {
        sent.push(run(&mut ahead, &msr_at(k), 0));
    }
    // 21 and 22 were lost: 23 is answered from itself, then 24 from 23 (prepared), and so
    // on; 31 (after the tare request) from itself again.
    let inputs: Vec<u16> = [1, 1]
        .into_iter()
        .chain(2..=19)
        .chain([23, 23])
        .chain(24..=29)
        .chain([31, 31])
        .chain(32..=34)
        .collect();
    assert_eq!(sent, reference(&config, &inputs));
    assert_eq!(ahead.counters().lost_measurements, 2);
}

#[test]
fn quality_dropping_on_arrival_latches_in_that_cycle_in_both_modes() {
    for answer in [AnswerMode::OnArrival, AnswerMode::Ahead] {
        let (mut core, _) = core_answering(answer);
        for k in 1..=10 {
            let _ = run(&mut core, &msr_at(k), 0);
        }
        let mut bad = msr_at(11);
        bad.intf.quality = FriQuality::Bad;
        let _ = run(&mut core, &bad, 0);
        let fault = core.counters().fault;
        assert_eq!(fault.bits, FaultKind::FriQuality.bit(), "{answer:?}");
        assert_eq!(fault.cycle, 11, "{answer:?}");
        // The answer of that cycle is the hold's first step, never the prepared command.
        assert_ne!(core.record().output.status_flags & 0b100, 0, "{answer:?}");
    }
}

#[test]
fn a_force_over_its_bound_latches_in_the_cycle_of_its_record_in_both_modes() {
    let mut faults = Vec::new();
    for answer in [AnswerMode::OnArrival, AnswerMode::Ahead] {
        let (mut core, config) = core_answering(answer);
        // Twice the force limit (1e6 counts per N), held for a few records (the low-pass filter).
        let counts = (config.limits.max_force_n * 2.0 * 1e6) as i32;
        for k in 1..=10 {
            let _ = run(&mut core, &msr_at(k), 0);
        }
        let mut k = 11;
        while core.counters().fault.bits == 0 && k < 20 {
            let _ = run(&mut core, &msr_at(k), counts);
            k += 1;
        }
        let fault = core.counters().fault;
        assert_ne!(fault.bits, 0, "{answer:?}: latched within 10 cycles");
        faults.push(fault);
        // The hold answers the next measurement.
        let before = core.counters().command_cycles;
        let _ = run(&mut core, &msr_at(k), counts);
        assert_eq!(core.counters().command_cycles, before + 1);
        assert_ne!(core.record().output.status_flags & 0b100, 0, "{answer:?}");
    }
    assert_eq!(faults[0], faults[1], "the same fault, in the same cycle");
}

#[test]
fn outside_command_mode_the_mirror_goes_before_the_sensor_is_read() {
    let (mut ahead, _) = core_answering(AnswerMode::Ahead);
    let mut tx = [0; 512];
    let msr = measurement(1, FriState::Monitor);
    let super::Arrival::Answered(answered) = ahead.arrive_ahead(&msr, 5_000_000, &mut tx) else {
        panic!("monitor mode is answered at once");
    };
    assert!(answered.answer.is_some());
    assert!(!answered.commanded);
    // The sensor record of the cycle is read after the send and lands in the record.
    let (_, prepared) = ahead.prepare_next(Some(sample(1)), 0);
    assert!(
        prepared.is_none(),
        "nothing is prepared outside command mode"
    );
    ahead.finish_cycle(&msr);
    assert_eq!(ahead.record().sensor.fresh, 1);
    assert_eq!(ahead.record().sensor.rdt_sequence, 1);
    assert_eq!(ahead.counters().answered_ahead, 0);
}
