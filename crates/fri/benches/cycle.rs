//! Per-cycle cost of the FRI path: parse a measurement, run the session, emit the command.
//! Target (issue 4): parse + emit together at most 200 ns.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fri::{
    Command, FriControl, FriQuality, FriState, Measurement, RemoteSession, SessionConfig,
    geometry::IDENTITY_FRAME,
};

fn sample_measurement() -> [u8; 916] {
    let mut msr = Measurement::default();
    msr.head.send_seq_count = 41;
    msr.intf.state = FriState::Command;
    msr.intf.quality = FriQuality::Perfect;
    msr.intf.desired_cmd_sample_time = 0.002;
    msr.robot.power = 0x7f;
    msr.robot.control = FriControl::Position;
    msr.data.msr_cart_pos = IDENTITY_FRAME;
    msr.data.msr_jnt_pos = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
    msr.data.cmd_jnt_pos = msr.data.msr_jnt_pos;
    let mut bytes = [0u8; 916];
    msr.emit(&mut bytes).expect("916-byte buffer");
    bytes
}

fn bench(c: &mut Criterion) {
    let bytes = sample_measurement();
    let msr = Measurement::parse(&bytes).expect("valid sample");
    let mut out = [0u8; 376];
    let command = Command {
        head: fri::Header {
            send_seq_count: 7,
            refl_seq_count: 41,
        },
        ..Command::default()
    };

    // Calibration on this machine: copying the 916 bytes themselves.
    c.bench_function("baseline_copy_916_bytes", |b| {
        b.iter(|| {
            let copy: [u8; 916] = *black_box(&bytes);
            black_box(copy)
        })
    });
    c.bench_function("parse_measurement", |b| {
        b.iter(|| Measurement::parse(black_box(&bytes[..])))
    });
    c.bench_function("emit_command", |b| {
        b.iter(|| black_box(&command).emit(black_box(&mut out[..])))
    });
    c.bench_function("parse_msr_emit_cmd", |b| {
        b.iter(|| {
            let msr = Measurement::parse(black_box(&bytes[..])).expect("valid");
            let cmd = Command {
                head: fri::Header {
                    send_seq_count: 1,
                    refl_seq_count: msr.head.send_seq_count,
                },
                ..command
            };
            cmd.emit(black_box(&mut out[..]))
        })
    });

    // The daemon's real path: parse, session decides, session emits.
    let q = msr.measured_joint_positions();
    let mut session = RemoteSession::new(SessionConfig::default()).expect("default flags");
    let mut seq: u16 = 0;
    let mut buf = bytes;
    c.bench_function("cycle_parse_session_answer", |b| {
        b.iter(|| {
            // A fresh sequence number each time so the session never sees a duplicate.
            seq = seq.wrapping_add(1);
            buf[0..2].copy_from_slice(&seq.to_le_bytes());
            let msr = Measurement::parse(black_box(&buf[..])).expect("valid");
            let _status = session.on_measurement(&msr);
            session.answer(Some(black_box(&q)), black_box(&mut out[..]))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
