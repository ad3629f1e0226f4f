//! Configurations that cannot run are refused, naming the key and its line: gains whose
//! derived figures overflow or leave their physical range, cycle counts that would turn a
//! check off, and files that are not regular files or are over 1 MiB. `check-config`, `run`
//! and a reload all read and validate through the same two functions (`Config::read_text`,
//! `Config::from_toml_str`), so the library tests cover all three; the binary tests show the
//! messages end to end.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use dq_admittance::config::{Config, ConfigErrors, SHIPPED_CONFIG};

const BIN: &str = env!("CARGO_BIN_EXE_dq-admittance");

fn edit(from: &str, to: &str) -> String {
    assert!(
        SHIPPED_CONFIG.contains(from),
        "`{from}` not in the shipped file"
    );
    SHIPPED_CONFIG.replacen(from, to, 1)
}

fn refused(from: &str, to: &str) -> (String, ConfigErrors) {
    let text = edit(from, to);
    let e = Config::from_toml_str(&text, "t.toml").expect_err("must be refused");
    (text, e)
}

fn line(text: &str, prefix: &str) -> usize {
    text.lines().position(|l| l.starts_with(prefix)).unwrap() + 1
}

/// Every issue is about `key`, at its line, and the first message contains `part`.
fn names(text: &str, e: &ConfigErrors, key: &str, prefix: &str, part: &str) {
    assert!(!e.issues.is_empty());
    for i in &e.issues {
        assert_eq!(i.key, key, "{e}");
        assert_eq!(i.line, Some(line(text, prefix)), "{e}");
    }
    assert!(e.issues[0].message.contains(part), "{e}");
}

#[test]
fn a_gain_that_overflows_is_refused() {
    let (text, e) = refused(
        "stiffness_translation = 80.0",
        "stiffness_translation = 1e308",
    );
    names(
        &text,
        &e,
        "admittance.stiffness_translation",
        "stiffness_translation",
        "at most 1e6 in magnitude",
    );
    let (text, e) = refused("damping = 300.0", "damping = 1e300");
    names(&text, &e, "admittance.damping", "damping", "at most 1e6");
}

#[test]
fn a_natural_frequency_at_or_above_nyquist_is_refused() {
    // sqrt(9e5 / 1.5) = 775 rad/s, above pi / 5 ms = 628 rad/s.
    let (text, e) = refused(
        "stiffness_translation = 80.0",
        "stiffness_translation = 900000.0",
    );
    names(
        &text,
        &e,
        "admittance.stiffness_translation",
        "stiffness_translation",
        "must be below the Nyquist frequency",
    );
    assert_eq!(e.issues.len(), 3, "one per translation axis: {e}");
    // The inner loop too: sqrt(5e5) = 707 rad/s.
    let (text, e) = refused("k_p = 25.0", "k_p = 500000.0");
    names(&text, &e, "inner_loop.k_p", "k_p", "Nyquist");
    // Just below is valid.
    Config::from_toml_str(
        &edit(
            "stiffness_translation = 80.0",
            "stiffness_translation = 5e5",
        ),
        "t",
    )
    .expect("sqrt(5e5/1.5) = 577 rad/s < 628 rad/s");
}

#[test]
fn an_axis_that_would_never_return_is_refused() {
    // Slow time constant about B/K = 300 / 0.01 = 30 000 s.
    let (text, e) = refused("stiffness_rotation = 80.0", "stiffness_rotation = 0.01");
    names(
        &text,
        &e,
        "admittance.stiffness_rotation",
        "stiffness_rotation",
        "slow time constant",
    );
}

#[test]
fn a_stale_check_that_never_fires_is_refused() {
    let (text, e) = refused("stale_after_s = 0.02", "stale_after_s = 1e300");
    names(
        &text,
        &e,
        "sensor.stale_after_s",
        "stale_after_s",
        "at most 1 s",
    );
    let (text, e) = refused("over_range_ratio = 1.0", "over_range_ratio = 1e9");
    names(
        &text,
        &e,
        "sensor.over_range_ratio",
        "over_range_ratio",
        "at most 10",
    );
}

#[test]
fn other_magnitudes_are_bounded() {
    for (from, to, key, prefix) in [
        (
            "rotate_duration_s = 600",
            "rotate_duration_s = 1e300",
            "logging.rotate_duration_s",
            "rotate_duration_s",
        ),
        (
            "tf_rate_hz = 50",
            "tf_rate_hz = 1e-9",
            "logging.tf_rate_hz",
            "tf_rate_hz",
        ),
        (
            "filter_cutoff_hz = 30.0",
            "filter_cutoff_hz = 1e-300",
            "sensor.filter_cutoff_hz",
            "filter_cutoff_hz",
        ),
        (
            "max_force_n = 80.0",
            "max_force_n = 1e300",
            "limits.max_force_n",
            "max_force_n",
        ),
        (
            "joint_velocity = 0.2",
            "joint_velocity = 1e9",
            "limits.joint_velocity",
            "joint_velocity",
        ),
        (
            "tool_mass_kg = 0.0",
            "tool_mass_kg = 1e9",
            "sensor.tool_mass_kg",
            "tool_mass_kg",
        ),
        (
            "tool_com_m = [0.0, 0.0, 0.0]",
            "tool_com_m = [0.0, 1e9, 0.0]",
            "sensor.tool_com_m",
            "tool_com_m",
        ),
    ] {
        let (text, e) = refused(from, to);
        names(&text, &e, key, prefix, "");
    }
}

fn check_config(path: &Path) -> Output {
    Command::new(BIN)
        .arg("check-config")
        .arg(path)
        .output()
        .expect("run dq-admittance")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("config_ranges")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn check_config_and_run_refuse_the_overflowing_gain_by_key_and_line() {
    let dir = scratch("overflow");
    let path = dir.join("dq.toml");
    let text = edit(
        "stiffness_translation = 80.0",
        "stiffness_translation = 1e308",
    );
    std::fs::write(&path, &text).unwrap();
    let at = format!(
        "{}:{}: admittance.stiffness_translation:",
        path.display(),
        line(&text, "stiffness_translation")
    );
    let o = check_config(&path);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains(&at), "{}", stderr(&o));
    // `run` refuses the same file before it binds anything.
    let o = Command::new(BIN)
        .args(["run", "--config"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&at), "{}", stderr(&o));
}

#[test]
fn files_that_are_not_regular_or_too_large_are_refused_by_name() {
    let dir = scratch("files");
    let fifo = dir.join("fifo.toml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let big = dir.join("big.toml");
    // 2 MiB of comments: valid TOML, but not a configuration file.
    std::fs::write(&big, "#".repeat(2 << 20)).unwrap();
    for (path, what) in [
        (
            PathBuf::from("/dev/zero"),
            "not a regular file (a character device)",
        ),
        (fifo, "not a regular file (a FIFO)"),
        (dir.clone(), "not a regular file (a directory)"),
        (big, "larger than 1048576 bytes"),
    ] {
        let started = std::time::Instant::now();
        let o = check_config(&path);
        assert!(started.elapsed() < std::time::Duration::from_secs(30));
        assert_eq!(
            o.status.code(),
            Some(1),
            "{}: {}",
            path.display(),
            stderr(&o)
        );
        let expected = format!("{}: {what}", path.display());
        assert!(stderr(&o).contains(&expected), "{}", stderr(&o));
        let e = Config::load(&path).unwrap_err();
        assert!(e.issues[0].message.starts_with(what), "{e}");
    }
}
