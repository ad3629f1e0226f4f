//! `dq-lab margin`: the table of the stability margin answering ahead costs, printed and as
//! JSON, for both sample times and both servo models.

use std::process::Command;

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

#[test]
fn margin_prints_and_writes_the_table() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("margin.json");
    let out = Command::new(BIN)
        // 5 ms only: at 1 ms the delay margin's search builds matrices of a thousand rows,
        // slow in a debug build.
        .args(["margin", "--dt", "0.005", "--json"])
        .arg(&json)
        .output()
        .expect("binary runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("k_e on arrival"), "{stdout}");
    let rows: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for r in rows {
        let (on, ahead) = (
            r["k_e_on_arrival"].as_f64().unwrap(),
            r["k_e_ahead"].as_f64().unwrap(),
        );
        assert!(ahead > 0.0 && ahead < on, "{r}");
        assert!(r["delay_margin_cycles"].as_u64().unwrap() > 50, "{r}");
    }
}
