//! `systemd-analyze verify` on the shipped units, with ExecStart pointed at the built binary.

use std::process::Command;

const EXE: &str = env!("CARGO_BIN_EXE_dq-admittance");

fn retarget(unit: &str) -> String {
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
            // fri-emulator runs as our hidden subcommand; everything else is the daemon.
            if program.ends_with("fri-emulator") {
                format!("{key}{EXE} emulator {}", args.join(" "))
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
fn shipped_units_verify() {
    if Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_err()
    {
        println!("note: systemd-analyze is not installed; unit verification skipped");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../systemd/");
    let mut paths = Vec::new();
    for name in ["dq-admittance.service", "fri-emulator.service"] {
        let text = std::fs::read_to_string(format!("{root}{name}")).unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, retarget(&text)).unwrap();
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
