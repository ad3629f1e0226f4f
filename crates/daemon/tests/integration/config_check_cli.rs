//! `dq-admittance check-config`, run as a binary: the shipped file passes and prints the
//! paper's behaviour; broken files fail with every error (key and line) on stderr.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dq_admittance::config::SHIPPED_CONFIG;

const BIN: &str = env!("CARGO_BIN_EXE_dq-admittance");

fn shipped_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/dq-admittance.toml")
}

fn check(path: &Path, json: bool) -> Output {
    let mut cmd = Command::new(BIN);
    cmd.arg("check-config").arg(path);
    if json {
        cmd.arg("--json");
    }
    cmd.output().expect("run dq-admittance")
}

/// Writes the shipped file with one edit into the test's temp dir.
fn edited(name: &str, from: &str, to: &str) -> PathBuf {
    assert!(
        SHIPPED_CONFIG.contains(from),
        "`{from}` not in the shipped file"
    );
    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("config-check-{name}.toml"));
    std::fs::write(&path, SHIPPED_CONFIG.replacen(from, to, 1)).unwrap();
    path
}

fn line_of(path: &Path, prefix: &str) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn shipped_config_passes_with_the_papers_behaviour() {
    let o = check(&shipped_path(), false);
    let out = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("law: aclog"), "{out}");
    assert!(out.contains("sample time: 0.005 s"), "{out}");
    // ω_n = √(80/1.5) ≈ 7.303 rad/s, ζ = 300/(2√(80·1.5)) ≈ 13.693 on every admittance axis.
    let is_axis_row = |l: &&str| {
        let first = l.split_whitespace().next().unwrap_or("");
        ["rx", "ry", "rz", "x", "y", "z"].contains(&first)
    };
    let rows: Vec<&str> = out
        .lines()
        .filter(is_axis_row)
        .filter(|l| l.contains("overdamped"))
        .collect();
    assert_eq!(rows.len(), 6, "{out}");
    // The shipped M = 1.5, B = 300, K = 80 on every axis: w_n = sqrt(K/M), zeta = B/(2 sqrt(KM)).
    let (m, b, k) = (1.5f64, 300.0f64, 80.0f64);
    let w_n = format!(" {:.3} ", (k / m).sqrt());
    let zeta = format!(" {:.3} ", b / (2.0 * (k * m).sqrt()));
    for row in rows {
        assert!(
            row.contains(&w_n) && row.contains(&zeta),
            "{row}: {w_n} {zeta}"
        );
    }
    assert_eq!(
        out.lines()
            .filter(is_axis_row)
            .filter(|l| l.contains("critically damped"))
            .count(),
        6,
        "{out}"
    );
    assert!(!out.contains("warning:"), "{out}");
    assert!(
        out.contains("effector (last DH frame): translation [0.0, 0.0, 0.078]"),
        "{out}"
    );
}

#[test]
fn json_output_has_the_same_numbers() {
    let o = check(&shipped_path(), true);
    assert_eq!(o.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["valid"], true);
    let b = &v["behaviour"];
    assert_eq!(b["law"], "aclog");
    let axes = b["admittance"].as_array().unwrap();
    assert_eq!(axes.len(), 6);
    for a in axes {
        let wn = a["natural_frequency_rad_s"].as_f64().unwrap();
        let zeta = a["damping_ratio"].as_f64().unwrap();
        assert!((wn - (80.0f64 / 1.5).sqrt()).abs() < 1e-5, "{a}");
        assert!(
            (zeta - 300.0 / (2.0 * (80.0f64 * 1.5).sqrt())).abs() < 1e-5,
            "{a}"
        );
        assert!(
            (a["natural_frequency_hz"].as_f64().unwrap() - wn / std::f64::consts::TAU).abs()
                < 1e-12
        );
    }
    for a in b["inner_loop"].as_array().unwrap() {
        assert!((a["natural_frequency_rad_s"].as_f64().unwrap() - 5.0).abs() < 1e-12);
        assert!((a["damping_ratio"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    }
    assert!(b["bandwidth_ratio"].as_f64().unwrap() > 3.0);
    assert_eq!(b["warnings"].as_array().unwrap().len(), 0);
}

#[test]
fn typo_fails_naming_key_and_line() {
    let p = edited(
        "typo",
        "stiffness_rotation = 80.0",
        "stifness_rotation = 80.0",
    );
    let o = check(&p, false);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    let line = line_of(&p, "stifness_rotation");
    assert!(
        err.contains(&format!(
            ":{line}: admittance.stifness_rotation: unknown key `stifness_rotation` in [admittance] (did you mean `stiffness_rotation`?)"
        )),
        "{err}"
    );
    assert!(o.stdout.is_empty());
}

#[test]
fn non_spd_stiffness_fails_naming_the_key() {
    let p = edited(
        "spd",
        "stiffness_translation = 80.0",
        "stiffness_translation = [[80.0, 90.0, 0.0], [90.0, 80.0, 0.0], [0.0, 0.0, 80.0]]",
    );
    let o = check(&p, false);
    assert_eq!(o.status.code(), Some(1));
    let err = stderr(&o);
    let line = line_of(&p, "stiffness_translation");
    assert!(
        err.contains(&format!(
            ":{line}: admittance.stiffness_translation: must be symmetric positive definite: leading minor 2 is -1700.0"
        )),
        "{err}"
    );
}

#[test]
fn bad_address_non_unit_quaternion_and_nan_are_refused() {
    for (name, from, to, key, message) in [
        (
            "address",
            "sensor_address = \"192.168.1.1:49152\"",
            "sensor_address = \"192.168.1:49152\"",
            "network.sensor_address",
            "expected an address and port",
        ),
        (
            "quaternion",
            "mount_rotation = [1.0, 0.0, 0.0, 0.0]",
            "mount_rotation = [1.0, 0.0, 0.01, 0.0]",
            "sensor.mount_rotation",
            "must be a unit quaternion",
        ),
        (
            "nan",
            "mass_kg = 1.5",
            "mass_kg = nan",
            "admittance.mass_kg",
            "must be a finite number, found NaN",
        ),
    ] {
        let p = edited(name, from, to);
        let o = check(&p, false);
        assert_eq!(o.status.code(), Some(1), "{name}");
        let err = stderr(&o);
        let line = line_of(&p, to.split(' ').next().unwrap());
        assert!(
            err.contains(&format!(":{line}: {key}: {message}")),
            "{name}: {err}"
        );
    }
}

#[test]
fn json_errors_and_missing_file() {
    let p = edited("json-errors", "priority = 80", "priority = 0");
    let o = check(&p, true);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["valid"], false);
    let issue = &v["errors"]["issues"][0];
    assert_eq!(issue["key"], "realtime.priority");
    assert_eq!(
        issue["line"].as_u64().unwrap() as usize,
        line_of(&p, "priority")
    );
    let o = check(Path::new("/nonexistent/dq-admittance.toml"), false);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("cannot read the file"));
}

#[test]
fn underdamped_admittance_is_a_warning_not_an_error() {
    let p = edited("underdamped", "damping = 300.0", "damping = 2.0");
    let o = check(&p, false);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.contains("warning: admittance axis rx is underdamped"),
        "{out}"
    );
}
