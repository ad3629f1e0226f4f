//! Tests of the replay summary's first pass.
use super::*;

fn event(cycle: u64, kind: EventKind) -> Event {
    Event {
        stamp_ns: cycle * 5_000_000,
        cycle,
        kind,
    }
}

/// A cycle record of `cycle` with the fault flags `flags`.
fn record(cycle: u64, flags: u32) -> CycleRecord {
    let mut rec = CycleRecord {
        cycle,
        ..CycleRecord::default()
    };
    rec.output.fault_flags = flags;
    rec
}

/// 101 stale-sensor faults, each re-latched in the cycle after its clear: the records'
/// fault flags never drop to 0, so only the events tell them apart.
#[test]
fn every_fault_occurrence_is_counted_with_its_first_and_last_cycle() {
    let stale = control::safety::FaultKind::SensorStale.bit();
    let force = control::safety::FaultKind::Force.bit();
    let mut scan = Scan::default();
    let mut last: Option<CycleRecord> = None;
    for cycle in 1..=300u64 {
        let rec = record(cycle, if cycle >= 10 { stale } else { 0 });
        scan.cycle(&rec, last.as_ref());
        last = Some(rec);
        if (10..=210).contains(&cycle) && cycle % 2 == 0 {
            scan.event(event(cycle, EventKind::Fault { flags: stale }));
            scan.event(event(cycle, EventKind::FaultCleared { flags: stale }));
        }
    }
    scan.event(event(250, EventKind::Fault { flags: force }));
    scan.settle_faults();
    let tallies = scan.summary.fault_tallies();
    assert_eq!(
        tallies,
        [
            FaultTally {
                flags: stale,
                count: 101,
                first_cycle: 10,
                last_cycle: 210
            },
            FaultTally {
                flags: force,
                count: 1,
                first_cycle: 250,
                last_cycle: 250
            }
        ]
    );
    let session = Session {
        files: Vec::new(),
        sizes: Vec::new(),
        part: None,
    };
    let text = scan.summary.render(&session);
    assert!(
        text.contains(
            "faults:           sensor_stale 101 times (first at cycle 10, last at cycle 210); force at cycle 250"
        ),
        "{text}"
    );
}

#[test]
fn without_fault_events_the_records_transitions_are_counted() {
    let stale = control::safety::FaultKind::SensorStale.bit();
    let mut scan = Scan::default();
    let mut last: Option<CycleRecord> = None;
    for cycle in 1..=40u64 {
        // Latched at 5, cleared at 15, latched again at 25.
        let latched = (5..15).contains(&cycle) || cycle >= 25;
        let rec = record(cycle, if latched { stale } else { 0 });
        scan.cycle(&rec, last.as_ref());
        last = Some(rec);
    }
    scan.settle_faults();
    assert_eq!(scan.summary.faults, [(5, stale), (25, stale)]);
}

/// Two texts that alternate 998 times: 2 distinct contents, 997 changes.
#[test]
fn alternating_configs_are_two_distinct_and_every_change_counted() {
    let mut scan = Scan::default();
    for i in 0..998u64 {
        let toml = if i % 2 == 0 { "a = 1\n" } else { "a = 2\n" };
        scan.config(ConfigSnapshot {
            log_time_ns: i,
            toml: toml.into(),
        });
        // A repeat of the same text is no change.
        scan.config(ConfigSnapshot {
            log_time_ns: i,
            toml: toml.into(),
        });
    }
    scan.summary.config_snapshots = scan.configs.len();
    scan.summary.config_distinct = scan.config_hashes.len();
    let session = Session {
        files: Vec::new(),
        sizes: Vec::new(),
        part: None,
    };
    let text = scan.summary.render(&session);
    assert!(
        text.contains("config snapshots: 2 distinct, 997 changes"),
        "{text}"
    );
}

#[test]
fn percentiles_by_nearest_rank() {
    let v: Vec<u32> = (1..=1000).collect();
    assert_eq!(percentiles(&v), Some([500, 990, 999, 1000]));
    assert_eq!(percentiles(&[7]), Some([7, 7, 7, 7]));
    assert_eq!(percentiles(&[]), None);
}
