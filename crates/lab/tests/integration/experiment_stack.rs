//! `dq-lab experiment --through-stack` on a short configuration (4 poses, 6 s runs, the
//! 50 s push-release): every run goes through the daemon and fri-emulator in lockstep over
//! loopback UDP. The JSON has the usual parts plus `through_stack`, the in-process twins,
//! the differences, the conclusions and the throughput; the through-stack results stay close
//! to their twins and the paper's findings point the same way. Lockstep makes every run
//! deterministic in simulated time, so nothing here depends on scheduling; each run has a
//! wall-clock bound inside the command.

use std::process::Command;

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

fn number(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn through_stack_reports_both_twins_and_the_same_findings() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("stack.json");
    let output = Command::new(BIN)
        .args([
            "experiment",
            "--through-stack",
            "--samples",
            "4",
            "--duration",
            "6",
            "--json",
        ])
        .arg(&json)
        .output()
        .expect("binary runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "stdout: {stdout}\nstderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("Through the stack vs in process"),
        "{stdout}"
    );
    assert!(
        stdout.contains("lockstep cycles over loopback UDP"),
        "{stdout}"
    );
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();

    // The usual schema, plus the flag and the comparison.
    assert_eq!(report["through_stack"], true);
    for key in [
        "settings",
        "statistical",
        "special_cases",
        "unwinding",
        "stiffness",
    ] {
        assert!(!report[key].is_null(), "{key} missing");
    }
    let comparison = &report["comparison"];
    assert!(
        comparison["desired_pose_mechanism"]
            .as_str()
            .unwrap()
            .contains("[desired_pose]")
    );
    let twin = &comparison["in_process"];
    for key in ["statistical", "special_cases", "stiffness"] {
        assert!(!twin[key].is_null(), "in_process.{key} missing");
    }
    let st = &report["statistical"]["metrics"];
    let twin_st = &twin["statistical"]["metrics"];
    for key in [
        "discrepancy_integral",
        "outer_effort_max",
        "inner_effort_mean",
    ] {
        assert_eq!(st[key]["aclog"].as_array().unwrap().len(), 4, "{key}");
        // Through the stack and in process agree to a few per cent on every sample.
        let d = &comparison["differences"]["statistical"][key];
        for law in 0..2 {
            let relative = number(&d["max_relative"][law]);
            assert!(relative < 0.05, "{key} law {law}: {relative}");
        }
        assert_eq!(
            number(&d["p_value"][0]),
            number(&st[key]["p_value"]),
            "{key}"
        );
        assert_eq!(
            number(&d["p_value"][1]),
            number(&twin_st[key]["p_value"]),
            "{key}"
        );
    }
    // ACLog's discrepancy below ACIm's, through the stack as in process.
    for key in [
        "discrepancy_integral",
        "discrepancy_max",
        "discrepancy_mean",
    ] {
        assert!(
            number(&st[key]["aclog_median"]) < number(&st[key]["acim_median"]),
            "{key}"
        );
    }

    // Special cases through the stack.
    let cases = report["special_cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    let final_error = |c: &Value, law: &str| number(&c[law]["final_error_norm"]);
    let turned = |c: &Value, law: &str| number(&c[law]["rotation_travel_rad"]);
    // Case 1: ACIm stays at pi, ACLog is on its way.
    assert!(final_error(&cases[0], "acim") > 0.9 * std::f64::consts::PI);
    assert!(final_error(&cases[0], "aclog") < 0.5 * final_error(&cases[0], "acim"));
    // Case 3: no motion; case 4: the short way.
    for law in ["aclog", "acim"] {
        assert!(turned(&cases[2], law) < 1e-3, "case 3 {law}");
        assert!(turned(&cases[3], law) < 1.1, "case 4 {law}");
    }
    let conclusions = &comparison["conclusions"]["through_stack"];
    assert_eq!(conclusions["case3_no_motion"], true);
    assert_eq!(conclusions["case4_short_way"], true);

    // Push-release: the apparent stiffness within 3 % of F/K on both loaded axes.
    let stiffness = &report["stiffness"];
    assert_eq!(stiffness["axes"].as_array().unwrap().len(), 6);
    assert!(number(&stiffness["worst_relative_error"]) < 0.03);
    assert_eq!(stiffness["within_tolerance"], true);
    assert_eq!(conclusions["stiffness_within_3_percent"], true);

    let throughput = &comparison["throughput"];
    assert_eq!(throughput["runs"], 4 * 2 + 4 * 2 + 1);
    assert!(number(&throughput["cycles"]) > 17.0 * 1200.0);
    assert!(number(&throughput["cycles_per_s"]) > 0.0);
    assert!(throughput["answer_misses"].is_u64());
}

#[test]
fn in_process_experiment_says_so_and_has_the_stiffness() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("in-process.json");
    let output = Command::new(BIN)
        .args(["experiment", "--samples", "3", "--duration", "2", "--json"])
        .arg(&json)
        .output()
        .expect("binary runs");
    assert!(output.status.success());
    let report: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["through_stack"], false);
    assert!(report["comparison"].is_null());
    assert_eq!(report["stiffness"]["within_tolerance"], true);
}

fn json_of(args: &[&str]) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("report.json");
    let output = Command::new(BIN)
        .arg("experiment")
        .args(args)
        .arg("--json")
        .arg(&json)
        .output()
        .expect("binary runs");
    assert!(
        output.status.success(),
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

/// Answering ahead in the simulated loop: the outer loop never sees a measurement in free
/// motion, so the discrepancy and the outer effort are those on arrival, to the bit; the inner
/// loop steps from the pose one cycle older and its effort moves, a little.
#[test]
fn answering_ahead_moves_only_the_inner_loop() {
    let short = ["--samples", "3", "--duration", "3"];
    let on = json_of(&short);
    let ahead = json_of(&[&short[..], &["--answer", "ahead"]].concat());
    assert_eq!(on["settings"]["answer"], "on_arrival");
    assert_eq!(ahead["settings"]["answer"], "ahead");
    let (m_on, m_ahead) = (
        &on["statistical"]["metrics"],
        &ahead["statistical"]["metrics"],
    );
    for key in [
        "discrepancy_integral",
        "outer_effort_max",
        "outer_effort_mean",
    ] {
        assert_eq!(m_on[key]["aclog"], m_ahead[key]["aclog"], "{key}");
        assert_eq!(m_on[key]["acim"], m_ahead[key]["acim"], "{key}");
    }
    let inner = |m: &Value| number(&m["inner_effort_integral"]["aclog_median"]);
    let moved = (inner(m_ahead) - inner(m_on)) / inner(m_on);
    // 0.1-0.5 % over the full 35 s runs; these 3 s are mostly the start transient.
    assert!(
        moved != 0.0 && moved.abs() < 0.05,
        "inner effort moved {moved}"
    );
    assert_eq!(ahead["stiffness"]["within_tolerance"], true);
}

/// Through the stack with `realtime.answer = "ahead"`: the in-process twins are the `ahead`
/// simulation, and the daemon agrees with it.
#[test]
fn through_the_stack_ahead_agrees_with_the_ahead_simulation() {
    let report = json_of(&[
        "--through-stack",
        "--answer",
        "ahead",
        "--samples",
        "2",
        "--duration",
        "4",
    ]);
    assert_eq!(report["settings"]["answer"], "ahead");
    let stack = &report["statistical"]["metrics"]["inner_effort_integral"];
    let twin =
        &report["comparison"]["in_process"]["statistical"]["metrics"]["inner_effort_integral"];
    for law in ["aclog_median", "acim_median"] {
        let (a, b) = (number(&stack[law]), number(&twin[law]));
        assert!((a - b).abs() <= 1e-3 * b.abs(), "{law}: {a} vs {b}");
    }
    let conclusions = &report["comparison"]["conclusions"]["through_stack"];
    assert_eq!(
        conclusions["stiffness_within_3_percent"], true,
        "{conclusions}"
    );
}
