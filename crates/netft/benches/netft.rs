//! Per-cycle costs: RDT record decode and one conditioner step.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use dq::types::Vector3;
use nalgebra::Rotation3;
use netft::{
    Calibration, ConditionerConfig, Deadband, DeadbandMode, RdtDatagram, RdtRecord, SensorMount,
    Status, ToolLoad, WrenchConditioner,
};

fn record(sequence: u32) -> RdtRecord {
    RdtRecord {
        rdt_sequence: sequence,
        ft_sequence: sequence * 7,
        status: Status(0),
        counts: [1_200_000, -300_000, -4_900_000, 12_000, -98_000, 1_000],
    }
}

fn bench_decode(c: &mut Criterion) {
    let bytes = record(42).to_bytes();
    c.bench_function("rdt_record_decode", |b| {
        b.iter(|| RdtRecord::parse(black_box(&bytes)))
    });
    let mut datagram = [0u8; 36];
    datagram.copy_from_slice(&bytes);
    c.bench_function("rdt_datagram_check_and_decode_1", |b| {
        b.iter(|| {
            RdtDatagram::new_checked(black_box(&datagram)).map(|d| {
                d.records()
                    .fold(0i64, |acc, r| acc + i64::from(r.counts[2]))
            })
        })
    });
}

fn bench_step(c: &mut Criterion) {
    let mut config = ConditionerConfig::new(Calibration::mini45_si_145_5());
    config.tool = ToolLoad {
        mass: 0.5,
        centre_of_mass: Vector3::new(0.01, -0.02, 0.05),
    };
    config.mount = SensorMount {
        rotation: Rotation3::from_euler_angles(0.1, -0.2, 0.3),
        translation: Vector3::new(0.0, 0.0, 0.03),
    };
    config.low_pass_cutoff_hz = Some(30.0);
    config.deadband = Some(Deadband::uniform(0.1, 0.005, DeadbandMode::Shrink));
    let mut conditioner = WrenchConditioner::new(config).expect("valid config");
    let orientation = Rotation3::from_euler_angles(0.4, 0.5, -0.6);
    let mut sequence = 1u32;
    c.bench_function("conditioner_step_full_pipeline", |b| {
        b.iter(|| {
            sequence = sequence.wrapping_add(1);
            let sample = record(sequence);
            conditioner.step(black_box(Some(&sample)), black_box(&orientation), 0.001)
        })
    });
}

criterion_group!(benches, bench_decode, bench_step);
criterion_main!(benches);
