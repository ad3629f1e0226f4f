//! Chunk headers whose sizes were corrupted stop reading with a reason, before anything is
//! allocated from them (a flipped bit in a size field once aborted the reader with an
//! allocation of 491470063163389705 bytes).

mod common;

use std::time::{Duration, UNIX_EPOCH};

use telemetry::{LogOptions, SessionLogWriter, read_all};

/// The file offsets of every chunk record's body (after opcode and length).
fn chunk_bodies(bytes: &[u8]) -> Vec<usize> {
    bodies_of(bytes, 0x06)
}

/// The file offsets of the bodies of the top-level records with `op`.
fn bodies_of(bytes: &[u8], op: u8) -> Vec<usize> {
    let mut at = 8;
    let mut found = Vec::new();
    while at + 9 <= bytes.len() {
        let opcode = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        if opcode == op {
            found.push(at + 9);
        }
        if opcode == 0x0F || opcode == 0x02 {
            break;
        }
        at += 9 + len;
    }
    found
}

#[test]
fn a_corrupt_chunk_size_is_a_reported_stop_not_an_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let start = UNIX_EPOCH + Duration::from_secs(common::START_S);
    let options = LogOptions {
        chunk_bytes: 16 * 1024,
        ..LogOptions::default()
    };
    let mut w =
        SessionLogWriter::create_at(dir.path(), common::CONFIG, &common::urdf(), options, start)
            .unwrap();
    for i in 0..400 {
        w.write_cycle(&common::cycle(i, 1_000_000)).unwrap();
    }
    let files = w.finish().unwrap();
    let full = std::fs::read(&files[0]).unwrap();
    let bodies = chunk_bodies(&full);
    assert!(bodies.len() >= 3, "{} chunks", bodies.len());
    // Chunk body: start time (8), end time (8), uncompressed size (8), CRC (4), ...
    let last = *bodies.last().unwrap();
    let (clean, _) = read_all(&files[0]).unwrap();
    for (name, value) in [
        ("huge", 0x06D2_0000_0000_0009u64),
        ("all ones", u64::MAX),
        ("ratio", 1 << 31),
    ] {
        let mut bad = full.clone();
        bad[last + 16..last + 24].copy_from_slice(&value.to_le_bytes());
        let path = dir.path().join(format!("{name}.mcap"));
        std::fs::write(&path, &bad).unwrap();
        let (items, report) = read_all(&path).unwrap();
        let why = report.stopped_by.clone().unwrap_or_default();
        assert!(!report.complete, "{name}");
        assert!(why.contains("corrupt chunk header"), "{name}: {why}");
        // Everything before the corrupt chunk is still read.
        assert!(!items.is_empty() && items.len() < clean.len(), "{name}");
        assert!(report.readable_bytes < last as u64, "{name}");
    }
}

#[test]
fn a_corrupt_string_length_is_a_reported_stop_not_an_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let start = UNIX_EPOCH + Duration::from_secs(common::START_S);
    let mut w = SessionLogWriter::create_at(
        dir.path(),
        common::CONFIG,
        &common::urdf(),
        LogOptions::default(),
        start,
    )
    .unwrap();
    for i in 0..50 {
        w.write_cycle(&common::cycle(i, 1_000_000)).unwrap();
    }
    let files = w.finish().unwrap();
    let full = std::fs::read(&files[0]).unwrap();
    // A metadata record: its name is a u32 length then the bytes.
    let at = *bodies_of(&full, 0x0C).first().expect("a metadata record");
    let mut bad = full.clone();
    bad[at..at + 4].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
    let path = dir.path().join("bad-string.mcap");
    std::fs::write(&path, &bad).unwrap();
    let (_, report) = read_all(&path).unwrap();
    let why = report.stopped_by.unwrap_or_default();
    assert!(
        why.contains("a length inside it runs past its end"),
        "{why}"
    );
}
