//! Writer throughput (records/s) and file size per cycle at 1 kHz and 200 Hz.
//!
//! Run: `cargo bench -p telemetry --bench writer -- --warm-up-time 1 --measurement-time 3`.
//! Besides criterion's timing of 1000-cycle batches, it prints bytes per cycle and GB per hour
//! for 60 s sessions of synthetic data in which every signal moves all the time (worst case).

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::{Duration, Instant, UNIX_EPOCH};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use telemetry::{LogOptions, SessionLogWriter};

fn size_report(period_ns: u64, label: &str, options: &LogOptions) {
    let dir = tempfile::tempdir().unwrap();
    let start = UNIX_EPOCH + Duration::from_secs(common::START_S);
    let urdf = common::urdf();
    let cycles = 60_000_000_000 / period_ns; // 60 s of log time
    let records: Vec<_> = (0..cycles).map(|i| common::cycle(i, period_ns)).collect();
    let t0 = Instant::now();
    let mut w =
        SessionLogWriter::create_at(dir.path(), common::CONFIG, &urdf, options.clone(), start)
            .unwrap();
    for rec in &records {
        w.write_cycle(rec).unwrap();
    }
    let files = w.finish().unwrap();
    let elapsed = t0.elapsed();
    let bytes: u64 = files
        .iter()
        .map(|f| std::fs::metadata(f).unwrap().len())
        .sum();
    let per_cycle = bytes as f64 / cycles as f64;
    let per_hour = per_cycle * 3.6e12 / period_ns as f64;
    println!(
        "{label}: {cycles} cycles (60 s) -> {bytes} B, {per_cycle:.0} B/cycle, {:.2} GB/h, \
         written in {:.2} s ({:.0} records/s)",
        per_hour / 1e9,
        elapsed.as_secs_f64(),
        cycles as f64 / elapsed.as_secs_f64()
    );
}

fn bench_writer(c: &mut Criterion) {
    let defaults = LogOptions::default();
    size_report(
        1_000_000,
        "1 kHz, defaults (viewing 100 Hz, /tf 100 Hz)",
        &defaults,
    );
    size_report(5_000_000, "200 Hz, defaults", &defaults);
    let full_view = LogOptions {
        view_decimation: 1,
        ..defaults.clone()
    };
    size_report(1_000_000, "1 kHz, viewing channels every cycle", &full_view);
    let level3 = LogOptions {
        compression_level: 3,
        ..defaults.clone()
    };
    size_report(1_000_000, "1 kHz, defaults but zstd level 3", &level3);
    let half_rate_view = LogOptions {
        tf_decimation: 20,
        view_decimation: 20,
        ..defaults.clone()
    };
    size_report(
        1_000_000,
        "1 kHz, viewing and /tf at 50 Hz",
        &half_rate_view,
    );
    let level3_half_rate = LogOptions {
        compression_level: 3,
        ..half_rate_view.clone()
    };
    size_report(
        1_000_000,
        "1 kHz, viewing and /tf at 50 Hz, zstd level 3",
        &level3_half_rate,
    );
    let big_chunks = LogOptions {
        chunk_bytes: 4 << 20,
        chunk_duration: Duration::from_secs(4),
        ..defaults.clone()
    };
    size_report(
        1_000_000,
        "1 kHz, defaults but 4 MiB / 4 s chunks",
        &big_chunks,
    );
    let inline = LogOptions {
        compression_threads: 0,
        ..defaults.clone()
    };
    size_report(1_000_000, "1 kHz, defaults but inline zstd", &inline);

    let dir = tempfile::tempdir().unwrap();
    let start = UNIX_EPOCH + Duration::from_secs(common::START_S);
    let records: Vec<_> = (0..100_000).map(|i| common::cycle(i, 1_000_000)).collect();
    let mut w =
        SessionLogWriter::create_at(dir.path(), common::CONFIG, &common::urdf(), defaults, start)
            .unwrap();
    let mut next = 0usize;
    let mut group = c.benchmark_group("writer");
    group.throughput(Throughput::Elements(1000));
    group.bench_function("write_cycle x1000 (1 kHz data)", |b| {
        b.iter(|| {
            for _ in 0..1000 {
                let mut rec = records[next % records.len()];
                // Keep cycle and time increasing (rotation and loss accounting see one session).
                rec.cycle = next as u64;
                rec.stamp_ns = records[0].stamp_ns + next as u64 * 1_000_000;
                w.write_cycle(black_box(&rec)).unwrap();
                next += 1;
            }
        });
    });
    group.finish();
    let stats = w.stats();
    w.finish().unwrap();
    println!(
        "bench session: {} cycles, {} files",
        stats.cycles, stats.files
    );
}

criterion_group!(benches, bench_writer);
criterion_main!(benches);
