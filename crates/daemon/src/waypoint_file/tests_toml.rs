use super::*;

#[test]
fn toml_happy_paths() {
    let file = toml(TOML_OK).unwrap();
    assert_eq!(file.frame, Frame::Tool);
    let want = vec![
        FileWaypoint {
            line: 4,
            time_s: Some(2.0),
            translation_m: [0.5, 0.0, 0.6],
            rotation: Some([1.0, 0.0, 0.0, 0.0]),
        },
        FileWaypoint {
            line: 9,
            time_s: Some(4.0),
            translation_m: [0.5, 0.1, 0.6],
            rotation: Some([0.0, 0.0, 0.0, 1.0]),
        },
    ];
    assert_eq!(file.waypoints, want);
    assert_eq!(toml(&TOML_OK.replace('\n', "\r\n")).unwrap(), file);

    // Default frame, no times, no rotations, an inline array of tables.
    let file = toml("waypoint = [{ translation_m = [1, 2, 3] }, { translation_m = [4, 5, 6.5] }]")
        .unwrap();
    assert_eq!(file.frame, Frame::Base);
    assert_eq!(file.waypoints[1].translation_m, [4.0, 5.0, 6.5]);
    assert!(
        file.waypoints
            .iter()
            .all(|w| w.time_s.is_none() && w.rotation.is_none())
    );
    let file = toml("frame = \"base\"\n[[waypoint]]\ntranslation_m = [0, 0, 0x10]\n").unwrap();
    assert_eq!(
        (file.frame, file.waypoints[0].translation_m),
        (Frame::Base, [0.0, 0.0, 16.0])
    );
}

#[test]
fn toml_syntax_errors_name_the_line() {
    let e = toml("frame = \"base\"\n[[waypoint]]\ntranslation_m = [0, 0,\n").unwrap_err();
    assert!(e.to_string().starts_with("line 3: TOML syntax: "), "{e}");
    assert_eq!(e.line(), Some(3));
    let e = toml_err("frame = \n");
    assert!(e.starts_with("line 1: TOML syntax: "), "{e}");
    let e = toml_err("[[waypoint]]\ntranslation_m = [0, 0, 0]\ntime_s = 1\ntime_s = 2\n");
    assert!(e.starts_with("line 4: TOML syntax: "), "{e}");
}

#[test]
fn toml_unknown_keys() {
    assert_eq!(
        toml_err("frme = \"base\"\n"),
        "line 1: unknown key `frme` at the top level (did you mean `frame`?); the known keys \
         are frame, waypoint"
    );
    assert_eq!(
        toml_err("[[waypoints]]\ntranslation_m = [0, 0, 0]\n"),
        "line 1: unknown key `waypoints` at the top level (did you mean `waypoint`?); the known \
         keys are frame, waypoint"
    );
    assert_eq!(
        toml_err("[[waypoint]]\ntranslation_m = [0, 0, 0]\n\n[[waypoint]]\ntime = 1\n"),
        "line 5: unknown key `time` in [[waypoint]] (did you mean `time_s`?); the known keys \
         are time_s, translation_m, rotation"
    );
    assert_eq!(
        toml_err("[[waypoint]]\ntranslation_m = [0, 0, 0]\nspeed = 3\n"),
        "line 3: unknown key `speed` in [[waypoint]]; the known keys are time_s, \
         translation_m, rotation"
    );
}

#[test]
fn toml_wrong_types() {
    let cases = [
        (
            "frame = \"world\"",
            r#"line 1: frame: expected "base" or "tool", found string "world""#,
        ),
        (
            "frame = 1",
            r#"line 1: frame: expected "base" or "tool", found integer 1"#,
        ),
        (
            "waypoint = 3",
            "line 1: waypoint: expected [[waypoint]] tables, found integer 3",
        ),
        (
            "[waypoint]\ntranslation_m = [0, 0, 0]",
            "line 1: waypoint: expected [[waypoint]] tables, found a table",
        ),
        (
            "waypoint = [1]",
            "line 1: waypoint: expected a table, found integer 1",
        ),
        (
            "[[waypoint]]\ntranslation_m = [0.5, 0]",
            "line 2: translation_m: expected an array of 3 numbers [x, y, z] (metres), found an \
             array of 2",
        ),
        (
            "[[waypoint]]\ntranslation_m = \"0 0 0\"",
            "line 2: translation_m: expected an array of 3 numbers [x, y, z] (metres), found \
             string \"0 0 0\"",
        ),
        (
            "[[waypoint]]\ntranslation_m = [0,\n  \"x\", 0]",
            r#"line 3: translation_m[1]: expected a number, found string "x""#,
        ),
        (
            "[[waypoint]]\ntime_s = \"2\"\ntranslation_m = [0, 0, 0]",
            r#"line 2: time_s: expected a number, found string "2""#,
        ),
        (
            "[[waypoint]]\ntranslation_m = [0, 0, 0]\nrotation = [1, 0, 0]",
            "line 3: rotation: expected an array of 4 numbers [w, x, y, z] (a unit quaternion), \
             found an array of 3",
        ),
        (
            "[[waypoint]]\ntranslation_m = [0, 0, 0]\nrotation = [true, 0, 0, 0]",
            "line 3: rotation[0]: expected a number, found boolean true",
        ),
    ];
    for (text, want) in cases {
        assert_eq!(toml_err(text), want, "{text}");
    }
}

#[test]
fn toml_values() {
    assert_eq!(
        toml_err("frame = \"tool\"\n\n[[waypoint]]\ntime_s = 1\n"),
        "line 3: [[waypoint]] has no translation_m (required: [x, y, z] in metres)"
    );
    assert_eq!(
        toml_err("[[waypoint]]\ntranslation_m = [inf, 0, 0]"),
        "line 2: translation_m[0]: `inf` is not finite"
    );
    assert_eq!(
        toml_err("[[waypoint]]\ntime_s = -nan\ntranslation_m = [0, 0, 0]"),
        "line 2: time_s: `-nan` is not finite"
    );
    assert_eq!(
        toml_err("[[waypoint]]\ntranslation_m = [0, 0, 0]\nrotation = [1, 1, 0, 0]"),
        "line 3: rotation: not a unit quaternion, norm 1.4142135623730951 (must be 1 within \
         0.000001)"
    );
}

#[test]
fn toml_all_or_none() {
    let a = "[[waypoint]]\ntime_s = 1\ntranslation_m = [0, 0, 0]\nrotation = [1, 0, 0, 0]\n";
    let b = "[[waypoint]]\ntranslation_m = [0, 0, 0]\nrotation = [1, 0, 0, 0]\n";
    let c = "[[waypoint]]\ntime_s = 2\ntranslation_m = [0, 0, 0]\n";
    assert_eq!(
        toml_err(&format!("{a}{b}")),
        "line 5: time_s: missing, but the waypoint on line 1 has one (give time_s on every \
         waypoint or on none)"
    );
    assert_eq!(
        toml_err(&format!("{b}{a}")),
        "line 5: time_s: given, but the waypoint on line 1 has none (give time_s on every \
         waypoint or on none)"
    );
    assert_eq!(
        toml_err(&format!("{a}{c}")),
        "line 5: rotation: missing, but the waypoint on line 1 has one (give rotation on every \
         waypoint or on none)"
    );
    assert_eq!(
        toml_err(&format!("{c}{a}")),
        "line 7: rotation: given, but the waypoint on line 1 has none (give rotation on every \
         waypoint or on none)"
    );
}

#[test]
fn toml_times() {
    let wp = |t: &str| format!("[[waypoint]]\ntranslation_m = [0, 0, 0]\ntime_s = {t}\n");
    assert_eq!(
        toml_err(&wp("0.0")),
        "line 3: time_s: the first waypoint's time 0 s must be > 0 (the motion starts at the \
         current pose at time 0)"
    );
    assert_eq!(
        toml_err(&format!("{}{}{}", wp("1"), wp("3"), wp("2"))),
        "line 9: time_s: 2 s is not after 3 s on line 6 (times must strictly increase)"
    );
}
