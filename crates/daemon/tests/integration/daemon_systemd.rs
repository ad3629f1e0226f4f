//! `systemd-analyze verify` on the shipped units, with ExecStart pointed at the built binaries
//! (`fri-emulator` is the emulator package's, built next to ours by `cargo test --workspace`).

use std::path::PathBuf;
use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_dq-admittance");

/// The emulator's binary, next to ours in the target folder.
fn emulator_exe() -> PathBuf {
    let path = std::path::Path::new(EXE).with_file_name("fri-emulator");
    assert!(
        path.is_file(),
        "{} is not built: run the tests with `cargo test --workspace` (or build -p fri-emulator)",
        path.display()
    );
    path
}

fn retarget(unit: &str, emulator: &str) -> String {
    unit.lines()
        .map(|l| {
            let Some(rest) = l
                .strip_prefix("ExecStart=")
                .or_else(|| l.strip_prefix("ExecReload="))
            else {
                return l.to_owned();
            };
            let key = &l[..l.len() - rest.len()];
            let mut words = rest.split_whitespace();
            let program = words.next().unwrap_or("");
            let args: Vec<&str> = words.collect();
            if program.ends_with("fri-emulator") {
                format!("{key}{emulator} {}", args.join(" "))
            } else if program.ends_with("dq-admittance") {
                format!("{key}{EXE} {}", args.join(" "))
            } else {
                l.to_owned()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
#[cfg_attr(
    not(has_systemd_analyze),
    ignore = "systemd-analyze does not run on this machine (install systemd)"
)]
fn shipped_units_verify() {
    let emulator = emulator_exe();
    let emulator = emulator.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../systemd/");
    let mut paths = Vec::new();
    for name in ["dq-admittance.service", "fri-emulator.service"] {
        let text = std::fs::read_to_string(format!("{root}{name}")).unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, retarget(&text, emulator)).unwrap();
        paths.push(path);
    }
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .args(&paths)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Only problems with our units count (the host's own units may warn).
    let ours: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("dq-admittance.service") || l.contains("fri-emulator.service"))
        .collect();
    assert!(out.status.success() && ours.is_empty(), "{stderr}");
}
