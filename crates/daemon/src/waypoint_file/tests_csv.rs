use super::*;

#[test]
fn csv_with_times_and_rotations() {
    let file = csv(CSV_OK).unwrap();
    assert_eq!(file.frame, Frame::Base);
    assert_eq!(file.waypoints.len(), 2);
    let [a, b] = [&file.waypoints[0], &file.waypoints[1]];
    assert_eq!(
        (a.line, a.time_s, a.translation_m),
        (4, Some(1.5), [0.5, 0.0, 0.6])
    );
    assert_eq!(a.rotation, Some([1.0, 0.0, 0.0, 0.0]));
    assert_eq!(
        (b.line, b.time_s, b.translation_m),
        (6, Some(3.0), [0.5, 0.1, 0.6])
    );
    // Within 1e-6 of unit, and normalised.
    let q = b.rotation.unwrap();
    assert!((q.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-15);
    assert!((q[0] - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
}

#[test]
fn csv_without_rotations_or_times() {
    let file = csv("time_s,x,y,z\n,0.5,0,0.6\n , 0.4, 0, 0.6 \n").unwrap();
    assert_eq!(file.waypoints.len(), 2);
    for w in &file.waypoints {
        assert_eq!((w.time_s, w.rotation), (None, None));
    }
    assert_eq!(file.waypoints[1].translation_m, [0.4, 0.0, 0.6]);
    let file = csv("time_s,x,y,z,qw,qx,qy,qz\n,0.5,0,0.6,0,1,0,0\n").unwrap();
    assert_eq!(file.waypoints[0].time_s, None);
    assert_eq!(file.waypoints[0].rotation, Some([0.0, 1.0, 0.0, 0.0]));
}

#[test]
fn csv_crlf_and_byte_order_mark_parse_alike() {
    let crlf = format!("\u{feff}{}", CSV_OK.replace('\n', "\r\n"));
    assert_eq!(csv(&crlf).unwrap(), csv(CSV_OK).unwrap());
    let e = csv_err("time_s,x,y,z\r\n\r\n1,0,0,abc\r\n");
    assert_eq!(e, "line 3: column z: `abc` is not a number");
}

/// Each text is rejected with exactly that message.
fn rejects(format: WaypointFormat, cases: &[(&str, &str)]) {
    for (text, want) in cases {
        let e = parse_waypoints(text, format).expect_err(text);
        assert_eq!(e.to_string(), *want, "{text:?}");
    }
}

const MUST: &str = "the header must be `time_s,x,y,z,qw,qx,qy,qz` (or `time_s,x,y,z` to keep the \
                    start rotation)";

#[test]
fn csv_header_errors() {
    let none = format!("{MUST}, but the file has only blank and comment lines");
    let (t, q) = (
        format!("line 2: {MUST}, found `t,x,y,z`"),
        format!("line 1: {MUST}, found `time_s,x,y,z,qw`"),
    );
    let data = format!("line 1: {MUST}, found `1.0,0.5,0,0.6` (the header line is missing)");
    rejects(
        WaypointFormat::Csv,
        &[
            ("", &none),
            ("# nothing\n\n  \n", &none),
            ("# comment\nt,x,y,z\n1,0,0,0\n", &t),
            ("time_s,x,y,z,qw\n", &q),
            ("1.0,0.5,0,0.6\n", &data),
        ],
    );
}

#[test]
fn csv_row_errors() {
    let e = csv(
        "time_s,x,y,z,qw,qx,qy,qz\n1,0,0,0,1,0,0,0\n\n# c\n2,0,0,0,1,0,0,0\n\n3,0,0,0,abc,0,0,0\n",
    )
    .unwrap_err()
    .with_source_name("trajectory.csv");
    assert_eq!(
        e.to_string(),
        "trajectory.csv line 7: column qw: `abc` is not a number"
    );
    assert_eq!(e.line(), Some(7));
    let h = "time_s,x,y,z,qw,qx,qy,qz\n";
    let texts = [
        "1,0,0,0,1,0,0\n",
        "1,0,,0,1,0,0,0\n",
        "1,0,0,0,1,0,0,\n",
        "1,inf,0,0,1,0,0,0\n",
        "NaN,0,0,0,1,0,0,0\n",
        "1,0,0,1e999,1,0,0,0\n",
        "1s,0,0,0,1,0,0,0\n",
        "1,0,0,0,1.000002,0,0,0\n",
        "1,0,0,0,0,0,0,0\n",
    ]
    .map(|row| format!("{h}{row}"));
    let unit = "not a unit quaternion, norm";
    rejects(
        WaypointFormat::Csv,
        &[
            (
                &texts[0],
                "line 2: 7 columns, expected 8 (`time_s,x,y,z,qw,qx,qy,qz`)",
            ),
            (
                "time_s,x,y,z\n1,0,0,0,\n",
                "line 2: 5 columns, expected 4 (`time_s,x,y,z`)",
            ),
            (&texts[1], "line 2: column y: empty, a number is required"),
            (&texts[2], "line 2: column qz: empty, a number is required"),
            (&texts[3], "line 2: column x: `inf` is not finite"),
            (&texts[4], "line 2: column time_s: `NaN` is not finite"),
            (&texts[5], "line 2: column z: `1e999` is not finite"),
            (&texts[6], "line 2: column time_s: `1s` is not a number"),
            (
                &texts[7],
                &format!(
                    "line 2: columns qw,qx,qy,qz: {unit} 1.000002 (must be 1 within 0.000001)"
                ),
            ),
            (
                &texts[8],
                &format!("line 2: columns qw,qx,qy,qz: {unit} 0 (must be 1 within 0.000001)"),
            ),
        ],
    );
    // 1 + 0.9e-6 passes, and is normalised.
    let file = csv(&format!("{h}1,0,0,0,1.0000009,0,0,0\n")).unwrap();
    assert_eq!(file.waypoints[0].rotation, Some([1.0, 0.0, 0.0, 0.0]));
}

#[test]
fn csv_times() {
    let all_or_none = "(give time_s on every waypoint or on none)";
    let missing =
        format!("line 4: time_s: missing, but the waypoint on line 2 has one {all_or_none}");
    let given = format!("line 4: time_s: given, but the waypoint on line 3 has none {all_or_none}");
    let positive = "s must be > 0 (the motion starts at the current pose at time 0)";
    let (zero, negative) = (
        format!("line 2: time_s: the first waypoint's time 0 {positive}"),
        format!("line 2: time_s: the first waypoint's time -1.5 {positive}"),
    );
    rejects(
        WaypointFormat::Csv,
        &[
            ("time_s,x,y,z\n1,0,0,0\n2,0,0,0\n,0,0,0\n", &missing),
            ("# c\ntime_s,x,y,z\n,0,0,0\n2,0,0,0\n", &given),
            ("time_s,x,y,z\n0,0,0,0\n", &zero),
            ("time_s,x,y,z\n-1.5,0,0,0\n", &negative),
            (
                "time_s,x,y,z\n1,0,0,0\n2.5,0,0,0\n# c\n2.5,0,0,0\n",
                "line 5: time_s: 2.5 s is not after 2.5 s on line 3 (times must strictly \
                 increase)",
            ),
            (
                "time_s,x,y,z\n1,0,0,0\n2,0,0,0\n1.5,0,0,0\n",
                "line 4: time_s: 1.5 s is not after 2 s on line 3 (times must strictly \
                 increase)",
            ),
        ],
    );
}
