//! Runs the built `dq-lab kinematics` with piped stdin.

use std::io::Write;
use std::process::{Command, Output, Stdio};

use dq::{DualQuaternion, Vector7, Vector8};
use kinematics::Lwr4;
use serde_json::Value;

fn run(args: &[&str], stdin: &str) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dq-lab"))
        .arg("kinematics")
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts");
    child
        .stdin
        .take()
        .expect("stdin piped")
        .write_all(stdin.as_bytes())
        .expect("stdin written");
    child.wait_with_output().expect("binary finishes")
}

fn json_lines(out: &Output) -> Vec<Value> {
    String::from_utf8(out.stdout.clone())
        .expect("utf-8 stdout")
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is one JSON object"))
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("rows").iter().map(floats).collect()
}

const Q1: [f64; 7] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7];
const QD1: [f64; 7] = [0.5, -0.25, 0.125, 1.0, -1.0, 0.75, -0.5];

#[test]
fn good_lines_match_the_library_bit_for_bit() {
    let input = "# header comment\n\
                 0.1 0.2 0.3 0.4 0.5 0.6 0.7\n\
                 \n\
                 0.1,0.2, 0.3 ,0.4\t0.5 0.6 0.7   0.5 -0.25 0.125 1 -1 0.75 -0.5 # with q_dot\n\
                 0 0 0 0 0 0 0\n";
    let out = run(&[], input);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stderr.is_empty());
    let lines = json_lines(&out);
    assert_eq!(lines.len(), 3);

    let robot = Lwr4::with_flange();
    let q = Vector7::from(Q1);
    let (x, j, jd) = robot.fk_jacobians(&q, &Vector7::from(QD1));
    for line in &lines[..2] {
        assert_eq!(floats(&line["q"]), Q1.to_vec());
        // serde_json prints f64 so that it round-trips: exact equality is expected.
        assert_eq!(floats(&line["pose"]), x.vec8().as_slice().to_vec());
        let jac = rows(&line["jacobian"]);
        assert_eq!(jac.len(), 8);
        for (r, row) in jac.iter().enumerate() {
            assert_eq!(row.len(), 7);
            for (c, v) in row.iter().enumerate() {
                assert_eq!(*v, j[(r, c)]);
            }
        }
    }
    assert!(
        lines[0].get("jacobian_derivative").is_none(),
        "no q_dot, no derivative"
    );
    let jdot = rows(&lines[1]["jacobian_derivative"]);
    assert_eq!(jdot.len(), 8);
    for (r, row) in jdot.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            assert_eq!(*v, jd[(r, c)]);
        }
    }
    // q = 0 with the flange: 1 + ε ½ 1.178 k.
    let pose = DualQuaternion::from_vec8(&Vector8::from_column_slice(&floats(&lines[2]["pose"])));
    assert!((pose.translation()[2] - 1.178).abs() < 1e-15);
}

#[test]
fn effector_none_is_dqrobotics_as_shipped() {
    let out = run(&["--effector", "none"], "0.1 0.2 0.3 0.4 0.5 0.6 0.7\n");
    assert!(out.status.success());
    let lines = json_lines(&out);
    let pose = DualQuaternion::from_vec8(&Vector8::from_column_slice(&floats(&lines[0]["pose"])));
    let t = pose.translation();
    // The perf-anchor geometry check.
    let anchor = [-0.013072, 0.043795, 1.082905];
    for k in 0..3 {
        assert!((t[k] - anchor[k]).abs() < 5e-7, "{t}");
    }
}

#[test]
fn unknown_effector_is_a_usage_error() {
    let out = run(&["--effector", "wrist"], "");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("wrist"));
}

/// Each kind of bad line: exit status 2, stderr names the line and the problem, and the
/// output of the lines before it is kept (and nothing after it is printed).
#[test]
fn bad_lines_stop_with_status_2() {
    let good = "0.1 0.2 0.3 0.4 0.5 0.6 0.7\n# comment\n\n0 0 0 0 0 0 0 1 1 1 1 1 1 1\n";
    let after = "0 0 0 0 0 0 0\n";
    let cases = [
        (
            "1 2 3",
            "expected 7 numbers (q) or 14 numbers (q then q_dot), found 3",
        ),
        ("1 2 3 4 5 6 7 8", "found 8"),
        ("0 0 0 0 0 0 0 0 0 0 0 0 0 0 0", "found 15"),
        ("0 0 0 abc 0 0 0", "token 4 (\"abc\") is not a number"),
        ("0 0 0 0 0 0 0x10", "is not a number"),
        ("0 0 0 0 0 0 NaN", "q[6] is not finite (NaN)"),
        (
            "0 0 0 0 0 0 0 0 inf 0 0 0 0 0",
            "q_dot[1] is not finite (inf)",
        ),
        ("1e400 0 0 0 0 0 0", "q[0] is not finite"),
    ];
    for (bad, message) in cases {
        let out = run(&[], &format!("{good}{bad}\n{after}"));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains("line 5"), "{bad}: {stderr}");
        assert!(stderr.contains(message), "{bad}: {stderr}");
        let lines = json_lines(&out);
        assert_eq!(
            lines.len(),
            2,
            "{bad}: the two good lines before it are kept, none after"
        );
        assert!(lines[1].get("jacobian_derivative").is_some());
    }
}

#[test]
fn empty_input_prints_nothing() {
    let out = run(&[], "\n# nothing\n");
    assert!(out.status.success());
    assert!(out.stdout.is_empty());
}

/// A reader that has gone (`dq-lab kinematics < joints | head -1`) ends the command quietly:
/// exit 0, nothing on stderr.
#[test]
fn a_closed_stdout_ends_quietly() {
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let mut child = Command::new(env!("CARGO_BIN_EXE_dq-lab"))
        .arg("kinematics")
        .stdin(Stdio::piped())
        .stdout(writer)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    // The child may stop reading (and close stdin) as soon as its output fails.
    let _ = input.write_all("0 0.3 0 -1.2 0 0.5 0\n".repeat(2000).as_bytes());
    drop(input);
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
