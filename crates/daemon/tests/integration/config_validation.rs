//! Validation of configuration text: every error names its key and line and says what is
//! wrong; all errors are reported together; valid variants convert to the expected values.

use dq_admittance::config::{
    Calibration, Config, ConfigErrors, DeadbandMode, DesiredPose, KrlChoice, SHIPPED_CONFIG,
    TarePolicy,
};

/// The shipped file with each `(from, to)` replaced once (panics if `from` is absent, so a
/// test cannot silently test the unmodified file).
fn edit(edits: &[(&str, &str)]) -> String {
    let mut text = SHIPPED_CONFIG.to_owned();
    for (from, to) in edits {
        assert!(text.contains(from), "`{from}` not in the shipped file");
        text = text.replacen(from, to, 1);
    }
    text
}

fn errors(edits: &[(&str, &str)]) -> ConfigErrors {
    Config::from_toml_str(&edit(edits), "test.toml").expect_err("must be refused")
}

/// 1-based line of the first line of `text` starting with `prefix`.
fn line(text: &str, prefix: &str) -> usize {
    text.lines()
        .position(|l| l.starts_with(prefix))
        .unwrap_or_else(|| panic!("no line starts with {prefix:?}"))
        + 1
}

fn only(e: &ConfigErrors, key: &str) -> (Option<usize>, String) {
    let found: Vec<_> = e.about(key).collect();
    assert_eq!(found.len(), 1, "{key}: {e}");
    (found[0].line, found[0].message.clone())
}

#[test]
fn shipped_config_has_the_papers_values() {
    let c = Config::shipped().unwrap();
    assert_eq!(c.gains, control::Gains::new(paper_spec(&c)).unwrap());
    assert_eq!(c.robot.sample_time_s, 0.005);
    assert_eq!(c.network.robot_address.to_string(), "192.168.0.20");
    assert_eq!(c.network.fri_bind.port(), 49938);
    assert_eq!(c.sensor.calibration, Calibration::Auto);
    assert_eq!(c.sensor.conditioning.tare, TarePolicy::OnRequest);
    assert_eq!(c.sensor.conditioning.deadband_mode, DeadbandMode::Shrink);
    assert_eq!(c.sensor.conditioning.low_pass_cutoff_hz, Some(30.0));
    assert_eq!(c.sensor.stale_after_cycles(c.robot.sample_time_s), 4);
    assert_eq!(c.desired_pose, DesiredPose::AtStart);
    assert_eq!(c.robot.effector, kinematics::flange_effector());
    assert_eq!(
        c.line_of("admittance.law"),
        Some(line(SHIPPED_CONFIG, "law ="))
    );
}

/// The paper's gains with the shipped file's own (non-paper) limit and damping choices.
fn paper_spec(c: &Config) -> control::GainSpec {
    let mut s = control::GainSpec::paper();
    s.limits.joint_acceleration = dq::Vector7::repeat(2.0);
    s.singularity.max_damping = 0.01;
    assert_eq!(c.gains.spec().admittance, s.admittance);
    assert_eq!(c.gains.spec().inner, s.inner);
    s
}

#[test]
fn typo_names_key_line_and_suggestion() {
    let text = edit(&[("stiffness_translation = 80.0", "stifness = 80.0")]);
    let e = Config::from_toml_str(&text, "test.toml").unwrap_err();
    let (l, m) = only(&e, "admittance.stifness");
    assert_eq!(l, Some(line(&text, "stifness")));
    assert_eq!(
        m,
        "unknown key `stifness` in [admittance] (did you mean `stiffness_translation` or `stiffness_rotation`?)"
    );
    // The key it replaced is now missing, reported at the section header.
    let (l, m) = only(&e, "admittance.stiffness_translation");
    assert_eq!(l, Some(line(&text, "[admittance]")));
    assert_eq!(m, "missing key `stiffness_translation` in [admittance]");
}

#[test]
fn unknown_section_is_an_error() {
    let e = errors(&[("\n[reload]\n", "\n[reloads]\n")]);
    assert!(
        e.about("reloads")
            .any(|i| i.message == "unknown section [reloads] (did you mean [reload]?)"),
        "{e}"
    );
    assert!(
        e.about("reload")
            .any(|i| i.message == "missing section [reload]"),
        "{e}"
    );
}

#[test]
fn all_errors_are_reported_in_file_order() {
    let text = edit(&[
        (
            "robot_address = \"192.168.0.20\"",
            "robot_address = \"192.168.0.300\"",
        ),
        (
            "tool_rotation = [1.0, 0.0, 0.0, 0.0]",
            "tool_rotation = [1.0, 0.1, 0.0, 0.0]",
        ),
        (
            "stiffness_rotation = 80.0",
            "stiffness_rotation = [[80.0, 0.0, 0.0], [0.0, -3.0, 0.0], [0.0, 0.0, 80.0]]",
        ),
        ("k_d = 10.0", "k_d = nan"),
        ("priority = 80", "priority = 100"),
        ("ramp_s = 0.5", "ramp_s = \"fast\""),
    ]);
    let e = Config::from_toml_str(&text, "test.toml").unwrap_err();
    assert_eq!(e.issues.len(), 6, "{e}");
    let lines: Vec<_> = e.issues.iter().map(|i| i.line.unwrap()).collect();
    assert!(lines.windows(2).all(|w| w[0] <= w[1]), "{lines:?}");
    assert_eq!(
        only(&e, "network.robot_address"),
        (
            Some(line(&text, "robot_address")),
            "expected an IP address like \"192.168.0.20\" or an IP and port like \"127.0.0.1:49939\", found \"192.168.0.300\"".to_owned()
        )
    );
    let (l, m) = only(&e, "robot.tool_rotation");
    assert_eq!(l, Some(line(&text, "tool_rotation")));
    assert!(
        m.starts_with("must be a unit quaternion [w, x, y, z]: its norm is 1.00498"),
        "{m}"
    );
    let (l, m) = only(&e, "admittance.stiffness_rotation");
    assert_eq!(l, Some(line(&text, "stiffness_rotation")));
    assert_eq!(
        m,
        "must be symmetric positive definite: leading minor 2 is -240.0"
    );
    assert_eq!(only(&e, "inner_loop.k_d").1, "must be finite, found NaN");
    assert_eq!(
        only(&e, "realtime.priority").1,
        "must be an integer in 1..=99, found 100"
    );
    assert_eq!(
        only(&e, "reload.ramp_s").1,
        "expected a number, found a string (\"fast\")"
    );
    let shown = e.to_string();
    assert!(
        shown.starts_with("test.toml: 6 configuration errors\n"),
        "{shown}"
    );
    assert!(
        shown.contains(&format!(
            "test.toml:{}: reload.ramp_s: expected a number",
            line(&text, "ramp_s")
        )),
        "{shown}"
    );
}

#[test]
fn matrix_shapes() {
    let e = errors(&[("damping = 300.0", "damping = [300.0, 300.0]")]);
    assert_eq!(
        only(&e, "admittance.damping").1,
        "expected a 6x6 matrix, a 6-element diagonal or a number, found an array of 2"
    );
    let e = errors(&[(
        "inertia = [[1.5, 0.0, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, 1.5]]",
        "inertia = [[1.5, 0.0, 0.0], [0.0, 1.5], [0.0, 0.0, 1.5]]",
    )]);
    assert_eq!(
        only(&e, "admittance.inertia").1,
        "expected a 3x3 matrix, a 3-element diagonal or a number: row 1 must have 3 numbers, found an array of 2"
    );
    let e = errors(&[(
        "stiffness_translation = 80.0",
        "stiffness_translation = [[80.0, 1.0, 0.0], [0.0, 80.0, 0.0], [0.0, 0.0, 80.0]]",
    )]);
    assert!(
        only(&e, "admittance.stiffness_translation")
            .1
            .starts_with("must be symmetric: [0][1] is 1.0 but [1][0] is 0.0")
    );
    let e = errors(&[("k_p = 25.0", "k_p = [25.0, 25.0, 25.0, 25.0, 25.0, \"x\"]")]);
    assert_eq!(
        only(&e, "inner_loop.k_p").1,
        "element [5] must be a number, found a string (\"x\")"
    );

    let c = Config::from_toml_str(
        &edit(&[
            (
                "stiffness_translation = 80.0",
                "stiffness_translation = [60.0, 70, 80.0]",
            ),
            (
                "inertia = [[1.5, 0.0, 0.0], [0.0, 1.5, 0.0], [0.0, 0.0, 1.5]]",
                "inertia = 2",
            ),
            (
                "joint_velocity = 0.2",
                "joint_velocity = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]",
            ),
        ]),
        "t",
    )
    .unwrap();
    let a = &c.gains.spec().admittance;
    assert_eq!(
        a.k_p,
        dq::Matrix3::from_diagonal(&dq::Vector3::new(60.0, 70.0, 80.0))
    );
    assert_eq!(a.inertia, dq::Matrix3::identity() * 2.0);
    assert_eq!(c.limits.joint_velocity[6], 0.7);
    assert_eq!(c.gains.spec().limits.joint_velocity[6], 0.7);
}

#[test]
fn gain_signs_come_from_the_controller() {
    let e = errors(&[
        ("mass_kg = 1.5", "mass_kg = 0"),
        (
            "joint_acceleration = 2.0",
            "joint_acceleration = [2, 2, 2, -1, 2, 2, 2]",
        ),
    ]);
    assert_eq!(only(&e, "admittance.mass_kg").1, "must be > 0, found 0.0");
    assert_eq!(
        only(&e, "limits.joint_acceleration").1,
        "must be > 0 for every joint: joint 4 (A3) is -1.0"
    );
}

#[test]
fn non_finite_and_bad_addresses_are_refused() {
    let e = errors(&[
        ("sample_time_s = 0.005", "sample_time_s = inf"),
        ("fri_bind = \"0.0.0.0:49938\"", "fri_bind = \"0.0.0.0\""),
        (
            "sensor_address = \"192.168.1.1:49152\"",
            "sensor_address = \"192.168.1.1:0\"",
        ),
    ]);
    assert_eq!(
        only(&e, "robot.sample_time_s").1,
        "must be a finite number, found inf"
    );
    assert_eq!(
        only(&e, "network.fri_bind").1,
        "expected an address and port like \"192.168.0.20:49938\", found \"0.0.0.0\""
    );
    assert!(
        only(&e, "network.sensor_address")
            .1
            .contains("port other than 0")
    );
    let e = errors(&[(
        "robot_address = \"192.168.0.20\"",
        "robot_address = \"192.168.0.20:0\"",
    )]);
    assert!(
        only(&e, "network.robot_address")
            .1
            .starts_with("port 0 matches no sender")
    );
    let e = errors(&[(
        "robot_address = \"192.168.0.20\"",
        "robot_address = \"krc.local\"",
    )]);
    assert!(
        only(&e, "network.robot_address")
            .1
            .contains("or an IP and port like \"127.0.0.1:49939\"")
    );
}

/// Everything `run`'s command line sets, the file sets too: the KRC's source port and the
/// KRL convention.
#[test]
fn robot_address_takes_a_port_and_the_krl_convention_is_a_key() {
    let shipped = Config::from_toml_str(SHIPPED_CONFIG, "shipped").unwrap();
    assert_eq!(shipped.network.robot_port, None);
    assert_eq!(shipped.robot.krl, KrlChoice::Auto);
    let c = Config::from_toml_str(
        &edit(&[
            (
                "robot_address = \"192.168.0.20\"",
                "robot_address = \"127.0.0.1:49939\"",
            ),
            ("krl = \"auto\"", "krl = \"stanford\""),
        ]),
        "test.toml",
    )
    .unwrap();
    assert_eq!(c.network.robot_address.to_string(), "127.0.0.1");
    assert_eq!(c.network.robot_port, Some(49939));
    assert_eq!(c.robot.krl, KrlChoice::Stanford);
    // Optional: a file from before the key runs the KRL program that enters command mode.
    let c = Config::from_toml_str(&edit(&[("krl = \"auto\"\n", "")]), "test.toml").unwrap();
    assert_eq!(c.robot.krl, KrlChoice::Auto);
    let e = errors(&[("krl = \"auto\"", "krl = \"stanfrod\"")]);
    assert_eq!(
        only(&e, "robot.krl"),
        (
            Some(line(SHIPPED_CONFIG, "krl = ")),
            "must be one of \"auto\", \"stanford\", found \"stanfrod\"".to_owned()
        )
    );
}

#[test]
fn choices_and_conditional_keys() {
    let e = errors(&[("law = \"aclog\"", "law = \"aclg\"")]);
    assert_eq!(
        only(&e, "admittance.law").1,
        "must be one of \"aclog\", \"acim\", found \"aclg\""
    );
    let text = edit(&[
        ("calibration = \"auto\"", "calibration = \"explicit\""),
        ("counts_per_torque = 1000000.0\n", ""),
    ]);
    let e = Config::from_toml_str(&text, "t").unwrap_err();
    let (l, m) = only(&e, "sensor.counts_per_torque");
    assert_eq!(l, Some(line(&text, "[sensor]")));
    assert_eq!(
        m,
        "missing key `counts_per_torque` in [sensor] (needed because calibration = \"explicit\")"
    );
    // Not needed with "auto": absent is fine.
    let text = edit(&[("counts_per_torque = 1000000.0\n", "")]);
    assert!(Config::from_toml_str(&text, "t").is_ok());

    let c = Config::from_toml_str(&edit(&[("source = \"start\"", "source = \"joints\"")]), "t")
        .unwrap();
    let DesiredPose::Joints { q, pose } = c.desired_pose else {
        panic!("{:?}", c.desired_pose)
    };
    assert_eq!(pose, c.robot.model.fk(&dq::Vector7::from(q)));
    let c =
        Config::from_toml_str(&edit(&[("source = \"start\"", "source = \"pose\"")]), "t").unwrap();
    let DesiredPose::Pose(x) = c.desired_pose else {
        panic!()
    };
    assert!((x.translation() - dq::Vector3::new(0.0, 0.0, 0.9)).norm() < 1e-12);
    let e = errors(&[("joints = [0.0, 0.377,", "joints = [3.0, 0.377,")]);
    assert!(
        only(&e, "desired_pose.joints")
            .1
            .starts_with("outside the LWR4+ joint limits")
    );
}

#[test]
fn quaternions_are_normalised_after_the_check() {
    let c = Config::from_toml_str(
        &edit(&[(
            "tool_rotation = [1.0, 0.0, 0.0, 0.0]",
            "tool_rotation = [0.7071068, 0.0, 0.0, 0.7071068]",
        )]),
        "t",
    )
    .unwrap();
    assert!((c.robot.tool.rotation().norm() - 1.0).abs() < 1e-15);
    assert!((c.robot.effector.translation()[2] - kinematics::FLANGE_OFFSET_M).abs() < 1e-12);
}

#[test]
fn cross_key_rules() {
    let e = errors(&[
        ("filter_cutoff_hz = 30.0", "filter_cutoff_hz = 150.0"),
        ("stale_after_s = 0.02", "stale_after_s = 0.001"),
        ("ramp_s = 0.5", "ramp_s = 0.001"),
        ("tf_rate_hz = 50", "tf_rate_hz = 500"),
        ("lock_memory = true", "lock_memory = false"),
        (
            "path = \"/run/dq-admittance/control.sock\"",
            "path = \"control.sock\"",
        ),
    ]);
    assert!(
        only(&e, "sensor.filter_cutoff_hz")
            .1
            .contains("Nyquist frequency 100 Hz")
    );
    assert!(
        only(&e, "sensor.stale_after_s")
            .1
            .contains("at least one sample time")
    );
    assert!(
        only(&e, "reload.ramp_s")
            .1
            .contains("at least one sample time")
    );
    assert!(
        only(&e, "logging.tf_rate_hz")
            .1
            .contains("must not exceed the control rate 200 Hz")
    );
    assert!(
        only(&e, "realtime.lock_memory")
            .1
            .contains("realtime.require = true")
    );
    assert!(only(&e, "control_socket.path").1.contains("absolute path"));
    assert_eq!(e.issues.len(), 6, "{e}");
}

#[test]
fn syntax_errors_have_lines() {
    let text = edit(&[("mass_kg = 1.5", "mass_kg = = 1.5")]);
    let e = Config::from_toml_str(&text, "t").unwrap_err();
    assert!(!e.issues.is_empty());
    assert_eq!(e.issues[0].key, "");
    assert_eq!(e.issues[0].line, Some(line(&text, "mass_kg")));
    assert!(e.issues[0].message.starts_with("TOML syntax"), "{e}");
}

#[test]
fn wrong_value_types_are_named() {
    let e = errors(&[(
        "[control_socket]\n",
        "control_socket = 3\n[control_socket_x]\n",
    )]);
    assert!(e.issues.iter().any(|i| i.key == "control_socket_x"), "{e}");
    let e = errors(&[("enabled = true", "enabled = \"yes\"")]);
    assert_eq!(
        only(&e, "logging.enabled").1,
        "expected true or false, found a string (\"yes\")"
    );
    let e = errors(&[("rdt_rate_hz = 1000", "rdt_rate_hz = 1000.0")]);
    assert_eq!(
        only(&e, "sensor.rdt_rate_hz").1,
        "expected an integer, found a float (1000.0)"
    );
}

#[test]
fn load_reports_unreadable_files() {
    let e = Config::load(std::path::Path::new("/nonexistent/dq.toml")).unwrap_err();
    assert_eq!(e.source, "/nonexistent/dq.toml");
    assert!(e.issues[0].message.starts_with("cannot read the file"));
}

#[test]
fn idle_poll_is_optional_and_typed() {
    let shipped = Config::from_toml_str(SHIPPED_CONFIG, "t").expect("shipped config");
    assert!(!shipped.realtime.idle_poll);
    let on = Config::from_toml_str(&edit(&[("idle_poll = false", "idle_poll = true")]), "t")
        .expect("idle_poll = true");
    assert!(on.realtime.idle_poll);
    // Files written before the key existed still load, with the poller off.
    let absent = Config::from_toml_str(&edit(&[("idle_poll = false\n", "")]), "t")
        .expect("without idle_poll");
    assert!(!absent.realtime.idle_poll);
    let text = edit(&[("idle_poll = false", "idle_poll = 1")]);
    let e = Config::from_toml_str(&text, "t").expect_err("an integer");
    let (at, message) = only(&e, "realtime.idle_poll");
    assert_eq!(at, Some(line(&text, "idle_poll")));
    assert_eq!(message, "expected true or false, found an integer (1)");
}

#[test]
fn answer_is_optional_and_one_of_two_words() {
    use dq_admittance::config::AnswerMode;
    let from = |text: &str| Config::from_toml_str(text, "t");
    let ahead = from(&edit(&[("answer = \"on_arrival\"", "answer = \"ahead\"")])).unwrap();
    assert_eq!(ahead.realtime.answer, AnswerMode::Ahead);
    // Files and logs written before the key existed ran on arrival, and still do.
    let absent = from(&edit(&[("answer = \"on_arrival\"\n", "")])).unwrap();
    assert_eq!(absent.realtime.answer, AnswerMode::OnArrival);
    let text = edit(&[("answer = \"on_arrival\"", "answer = \"early\"")]);
    let e = from(&text).expect_err("not a mode");
    let (at, message) = only(&e, "realtime.answer");
    assert_eq!(at, Some(line(&text, "answer = ")));
    assert!(
        message.contains("on_arrival") && message.contains("ahead"),
        "{message}"
    );
}

#[test]
fn every_key_is_read_typed_and_all_type_errors_come_at_once() {
    // Every `key = value` line of the shipped file given a datetime instead.
    let text: String = SHIPPED_CONFIG
        .lines()
        .map(|l| match l.split_once(" = ") {
            Some((key, _)) if !l.starts_with('#') => format!("{key} = 1979-05-27\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    let e = Config::from_toml_str(&text, "t").unwrap_err();
    let keys = dq_admittance::config::schema::KEYS;
    assert_eq!(e.issues.len(), keys.len(), "{e}");
    for spec in keys {
        let name = spec.key.split_once('.').unwrap().1;
        let (at, message) = only(&e, spec.key);
        assert!(text.lines().nth(at.unwrap() - 1).unwrap().starts_with(name));
        assert!(
            message.ends_with("found a datetime (1979-05-27)"),
            "{message}"
        );
    }
}

#[test]
fn numbers_beyond_64_bits_and_sections_of_the_wrong_kind_are_reported_with_the_rest() {
    let text = edit(&[
        ("priority = 80", "priority = 99999999999999999999"),
        ("\n[reload]\n", "\n[[reload]]\n"),
        ("law = \"aclog\"", "law = \"aclg\""),
    ]);
    let e = Config::from_toml_str(&text, "t").unwrap_err();
    assert_eq!(e.issues.len(), 3, "{e}");
    assert_eq!(
        only(&e, "realtime.priority"),
        (
            Some(line(&text, "priority")),
            "holds an integer outside the 64-bit range".to_owned()
        )
    );
    assert_eq!(
        only(&e, "reload"),
        (
            Some(line(&text, "[[reload]]")),
            "expected a section [reload], found an array of 1".to_owned()
        )
    );
    assert!(only(&e, "admittance.law").1.starts_with("must be one of"));
}

#[test]
fn the_live_section_is_validated_like_the_others() {
    let c = Config::shipped().unwrap();
    assert!(c.live.enabled);
    assert_eq!(c.live.bind.to_string(), "127.0.0.1:8765");
    let text = edit(&[(
        "enabled = true\nbind = \"127.0.0.1:8765\"",
        "enabled = \"yes\"\nbnd = \"127.0.0.1:8765\"",
    )]);
    let e = Config::from_toml_str(&text, "test.toml").unwrap_err();
    assert_eq!(
        only(&e, "live.bnd"),
        (
            Some(line(&text, "bnd =")),
            "unknown key `bnd` in [live] (did you mean `bind`?)".to_owned()
        )
    );
    assert_eq!(
        only(&e, "live.bind"),
        (
            Some(line(&text, "[live]")),
            "missing key `bind` in [live]".to_owned()
        )
    );
    let (l, m) = only(&e, "live.enabled");
    assert_eq!(l, Some(line(&text, "enabled = \"yes\"")));
    assert!(m.contains("found a string"), "{m}");
    for bad in [
        "\"localhost:8765\"",
        "\"224.0.0.1:8765\"",
        "\"255.255.255.255:1\"",
    ] {
        let text = edit(&[("bind = \"127.0.0.1:8765\"", &format!("bind = {bad}"))]);
        let e = Config::from_toml_str(&text, "test.toml").unwrap_err();
        let (l, m) = only(&e, "live.bind");
        assert_eq!(l, Some(line(&text, "bind = ")), "{m}");
    }
    // Another address is accepted (the operator's decision, see docs/operations.md).
    let lan = edit(&[("bind = \"127.0.0.1:8765\"", "bind = \"0.0.0.0:8765\"")]);
    assert!(
        !Config::from_toml_str(&lan, "t")
            .unwrap()
            .live
            .bind
            .ip()
            .is_loopback()
    );
}

#[test]
fn a_log_from_before_the_live_view_replays_with_it_off_but_a_file_needs_the_section() {
    let start = SHIPPED_CONFIG
        .find("\n[live]")
        .expect("the shipped file has [live]");
    let older = &SHIPPED_CONFIG[..start + 1];
    // A file to run with must say what it wants.
    let e = Config::from_toml_str(older, "old.toml").expect_err("must be refused");
    assert!(e.to_string().contains("missing section [live]"), "{e}");
    // A logged snapshot of that version: the live view did not exist, so it was off.
    let c = Config::from_logged_toml(older, "snapshot").unwrap();
    assert!(!c.live.enabled);
    let now = Config::from_logged_toml(SHIPPED_CONFIG, "snapshot").unwrap();
    assert_eq!(now.live, Config::shipped().unwrap().live);
    // A problem in the logged text keeps its line.
    let bad = older.replacen(
        "stiffness_translation = 80.0",
        "stiffness_translation = -1.0",
        1,
    );
    assert_ne!(bad, older, "the edit must apply");
    let e = Config::from_logged_toml(&bad, "snapshot").expect_err("must be refused");
    let (l, _) = only(&e, "admittance.stiffness_translation");
    assert_eq!(l, Some(line(&bad, "stiffness_translation")));
}
