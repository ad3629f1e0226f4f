//! `dq-lab replay LOG --csv FILE --plot DIR` on a committed session log (1 s of the
//! push-release demo in lockstep): one CSV row per cycle record, the five figures, and the
//! service's summary and `--verify` still in front of them.

use std::path::Path;
use std::process::Command;

use telemetry::LogItem;

const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../daemon/tests/fixtures/lockstep-push-release-1s.mcap"
);

#[test]
fn csv_has_a_row_per_cycle_and_the_figures_are_pngs() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("cycles.csv");
    let plots = dir.path().join("plots");
    let out = Command::new(env!("CARGO_BIN_EXE_dq-lab"))
        .arg("replay")
        .arg(FIXTURE)
        .arg("--verify")
        .arg("--csv")
        .arg(&csv)
        .arg("--plot")
        .arg(&plots)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("bit-exact"), "{stdout}");
    assert!(
        stdout.contains(&format!("csv: {}", csv.display())),
        "{stdout}"
    );

    let (items, _) = telemetry::read_all(Path::new(FIXTURE)).unwrap();
    let cycles = items
        .iter()
        .filter(|i| matches!(i, LogItem::Cycle(_)))
        .count();
    assert!(cycles > 100, "{cycles} cycles in the fixture");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("cycle,time_s,krc_time_s,q1"), "{header}");
    assert_eq!(lines.count(), cycles);
    for name in ["poses", "wrench", "errors", "energy", "latency"] {
        let png = std::fs::read(plots.join(format!("{name}.png"))).unwrap();
        assert!(png.starts_with(b"\x89PNG"), "{name}.png");
    }
}
