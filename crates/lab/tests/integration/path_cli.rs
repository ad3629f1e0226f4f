//! `dq-lab path` end to end: both runs through the emulator and the daemon (lockstep, loopback
//! port 0), the numbers from `path_report.json`, the figures on disk.
//!
//! The bounds: the free run's tracking error was 0.020 mm max, 0.013 mm RMS (the daemon's own
//! dry run, with an ideal servo, says 0.02 mm). Without the desired motion's feed-forward the
//! inner loop alone would lag the 30 mm/s peak speed by about v K_D / K_P = 12 mm, and an
//! admittance that did not move with x_d by v B / K = 110 mm, so 0.5 mm (25 times what was
//! measured) separates a path that is followed from one that is lagged. The stiffness is the
//! brief's 3 % on every cycle of the path (measured: mean +0.02 %, cycles within 1.3 %).

use std::process::Command;

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_dq-lab");

/// Largest free-motion tracking error accepted, mm (see the module doc).
const FREE_TRACKING_MAX_MM: f64 = 0.5;

fn number(v: &Value, path: &str) -> f64 {
    let mut at = v;
    for key in path.split('.') {
        at = match key.parse::<usize>() {
            Ok(i) => &at[i],
            Err(_) => &at[key],
        };
    }
    at.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {v}"))
}

#[test]
fn a_square_is_followed_and_the_push_keeps_the_stiffness() {
    let out = tempfile::tempdir().unwrap();
    let started = std::time::Instant::now();
    let run = Command::new(BIN)
        .args(["path", "--quiet", "--force-n", "8", "--out"])
        .arg(out.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("within 3 % of K: yes"), "{stdout}");
    assert!(
        started.elapsed().as_secs() < 110,
        "took {:?}",
        started.elapsed()
    );

    let text = std::fs::read_to_string(out.path().join("path_report.json")).unwrap();
    let report: Value = serde_json::from_str(&text).unwrap();
    for run in ["free", "push"] {
        let duration = number(&report, &format!("{run}.plan_duration_s"));
        assert!(
            (duration - 20.0).abs() < 0.011,
            "{run}: plan lasted {duration} s"
        );
        assert!(number(&report, &format!("{run}.tracking.cycles")) >= 4000.0);
        assert!(number(&report, &format!("{run}.tracking.rotation_max_rad")) < 1e-3);
    }
    assert!(number(&report, "push.plan_start_s") >= 30.0, "{report}");

    let max = number(&report, "free.tracking.max_mm");
    let rms = number(&report, "free.tracking.rms_mm");
    assert!(max < FREE_TRACKING_MAX_MM, "free tracking max {max} mm");
    assert!(rms <= max, "RMS {rms} mm, max {max} mm");

    let k = number(&report, "stiffness.k");
    assert_eq!(k, 80.0);
    for key in ["whole", "away_from_corners"] {
        let mean = number(&report, &format!("stiffness.{key}.mean"));
        let (min, max) = (
            number(&report, &format!("stiffness.{key}.min")),
            number(&report, &format!("stiffness.{key}.max")),
        );
        for (what, v) in [("mean", mean), ("min", min), ("max", max)] {
            assert!(
                (v / k - 1.0).abs() <= 0.03,
                "{key}: apparent stiffness {what} {v} N/m, K = {k} N/m"
            );
        }
    }
    assert!(number(&report, "stiffness.whole.worst_deviation") <= 0.03);
    assert_eq!(report["stiffness"]["within_tolerance"], Value::Bool(true));
    // The push displaced the tool by F/K along z for the force the controller used.
    let dz = number(&report, "stiffness.displacement_mean_mm.2");
    let predicted = number(&report, "stiffness.predicted_mm.2");
    assert!(
        (dz / predicted - 1.0).abs() < 0.01,
        "d_z {dz} mm, F/K {predicted} mm"
    );

    for name in ["path_free.png", "tracking_error.png", "push_stiffness.png"] {
        let bytes = std::fs::read(out.path().join(name)).unwrap();
        assert!(bytes.len() > 1000, "{name}: {} bytes", bytes.len());
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name} is not a PNG");
    }
    let text = std::fs::read_to_string(out.path().join("path_report.txt")).unwrap();
    assert!(
        stdout.starts_with(&text[..text.find("wrote").unwrap()]),
        "{stdout}"
    );
}
