//! `dq-admittance replay` (and `--verify`) on corrupted copies of a small real session log
//! never crashes: every run ends with exit status 0 (read), 1 (verify mismatch) or 2 (bad
//! input), never 101 (panic), 134 (abort on a failed allocation) or a signal.
//!
//! The fixture `tests/fixtures/lockstep-push-release-1s.mcap` (about 100 KB) is one second of
//! the push-release scenario in lockstep, made with
//!
//! ```text
//! dq-lab demo --lockstep --seconds 1 --log-dir DIR
//! ```
//!
//! and renamed (a name outside the session scheme is read alone). The copies are derived from
//! it with a seeded generator, so every run tries the same ones.

use crate::daemon_common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use daemon_common::EXE;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/fixtures/lockstep-push-release-1s.mcap"
);
/// Single-bit copies.
const FLIPS: usize = 300;
/// Copies with other damage (bytes overwritten, a length field set to all ones, cut short).
const OTHERS: usize = 60;
/// The whole test must end within this (it takes about 6 s in a debug build: 720 runs).
const BUDGET: Duration = Duration::from_secs(240);

/// Exit status of `dq-admittance replay --quiet [--verify] PATH`; `None` for a signal.
fn replay(path: &Path, verify: bool) -> Option<i32> {
    let mut cmd = Command::new(EXE);
    cmd.arg("replay").arg("--quiet").arg(path);
    if verify {
        cmd.arg("--verify");
    }
    let out = cmd.output().expect("running dq-admittance replay");
    out.status.code()
}

fn scratch() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("replay_corrupt");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs both replays on `bytes`; returns a description of a crash, if any.
fn check(dir: &Path, name: &str, bytes: &[u8]) -> Option<String> {
    let path = dir.join(format!("{name}.mcap"));
    std::fs::write(&path, bytes).unwrap();
    for verify in [false, true] {
        let code = replay(&path, verify);
        if !matches!(code, Some(0..=2)) {
            // Kept for a look: the failing copy stays in the scratch folder.
            return Some(format!(
                "{name} (verify {verify}): exit {code:?}, copy kept at {}",
                path.display()
            ));
        }
    }
    let _ = std::fs::remove_file(&path);
    None
}

#[test]
fn the_clean_fixture_replays_and_verifies() {
    assert_eq!(replay(Path::new(FIXTURE), false), Some(0));
    // 1 would mean the RT core no longer reproduces the fixture: regenerate it (see above).
    assert_eq!(replay(Path::new(FIXTURE), true), Some(0));
}

#[test]
fn bit_flipped_and_damaged_copies_never_crash_the_replay() {
    let clean = std::fs::read(FIXTURE).unwrap();
    assert!(clean.len() < 200_000, "the fixture stays small");
    let dir = scratch();
    let started = Instant::now();
    let mut rng = ChaCha8Rng::seed_from_u64(0x11_c0de);
    let mut crashes = Vec::new();
    for i in 0..FLIPS {
        let bit = rng.random_range(0..clean.len() * 8);
        let mut copy = clean.clone();
        copy[bit / 8] ^= 1 << (bit % 8);
        crashes.extend(check(&dir, &format!("flip-{i}-bit-{bit}"), &copy));
        assert!(started.elapsed() < BUDGET, "over budget at flip {i}");
    }
    for i in 0..OTHERS {
        let mut copy = clean.clone();
        let at = rng.random_range(8..clean.len() - 8);
        match i % 3 {
            0 => {
                for _ in 0..16 {
                    let p = rng.random_range(0..copy.len());
                    copy[p] = rng.random();
                }
            }
            1 => copy[at..at + 8].copy_from_slice(&[0xff; 8]),
            _ => copy.truncate(at),
        }
        crashes.extend(check(&dir, &format!("damaged-{i}"), &copy));
        assert!(
            started.elapsed() < BUDGET,
            "over budget at damaged copy {i}"
        );
    }
    assert!(
        crashes.is_empty(),
        "replay crashed on:\n{}",
        crashes.join("\n")
    );
}
