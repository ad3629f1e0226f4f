//! `config/lwr4plus.urdf` agrees with the frames and transforms `/tf` publishes.

mod common;

use telemetry::robot;

/// Attribute `name` of the first tag starting with `open` at or after `from`.
fn attr<'a>(text: &'a str, from: usize, open: &str, name: &str) -> (&'a str, usize) {
    let start = from
        + text[from..]
            .find(open)
            .unwrap_or_else(|| panic!("{open} after {from}"));
    let end = start + text[start..].find('>').unwrap();
    let tag = &text[start..end];
    let key = format!("{name}=\"");
    let v = tag.find(&key).unwrap_or_else(|| panic!("{name} in {tag}")) + key.len();
    let value = &tag[v..v + tag[v..].find('"').unwrap()];
    (value, end)
}

fn numbers(s: &str) -> Vec<f64> {
    s.split_whitespace().map(|v| v.parse().unwrap()).collect()
}

#[test]
fn joints_links_and_origins_match_the_dh_chain() {
    let urdf = common::urdf();
    let mut parent = robot::BASE_FRAME;
    for (i, name) in robot::JOINT_NAMES.iter().enumerate() {
        let at = urdf
            .find(&format!("<joint name=\"{name}\" type=\"revolute\">"))
            .unwrap_or_else(|| panic!("joint {name}"));
        let (p, _) = attr(&urdf, at, "<parent", "link");
        let (c, _) = attr(&urdf, at, "<child", "link");
        assert_eq!((p, c), (parent, robot::LINK_NAMES[i]), "{name}");
        let (xyz, _) = attr(&urdf, at, "<origin", "xyz");
        let (rpy, _) = attr(&urdf, at, "<origin", "rpy");
        let (axis, _) = attr(&urdf, at, "<axis", "xyz");
        assert_eq!(numbers(axis), [0.0, 0.0, 1.0]);
        let origin = robot::joint_origin(i);
        let (xyz, rpy) = (numbers(xyz), numbers(rpy));
        for (got, want) in xyz.iter().zip(origin.translation) {
            assert!((got - want).abs() < 1e-9, "{name} xyz");
        }
        // Only roll is used: the origin rotation is Rx(roll) = (cos r/2, sin r/2, 0, 0).
        assert_eq!((rpy[1], rpy[2]), (0.0, 0.0));
        let (s, c) = (0.5 * rpy[0]).sin_cos();
        assert!(
            (c - origin.rotation[0]).abs() < 1e-9 && (s - origin.rotation[1]).abs() < 1e-9,
            "{name} rpy"
        );
        let (lower, _) = attr(&urdf, at, "<limit", "lower");
        let (upper, _) = attr(&urdf, at, "<limit", "upper");
        let limit: f64 = upper.parse().unwrap();
        assert_eq!(lower.parse::<f64>().unwrap(), -limit);
        let deg = limit.to_degrees();
        assert!(
            (deg - 170.0).abs() < 1e-6 || (deg - 120.0).abs() < 1e-6,
            "{name}: {deg}"
        );
        parent = robot::LINK_NAMES[i];
    }
    let at = urdf
        .find("<joint name=\"lwr_flange_joint\" type=\"fixed\">")
        .unwrap();
    assert_eq!(attr(&urdf, at, "<child", "link").0, robot::FLANGE_FRAME);
    assert_eq!(
        numbers(attr(&urdf, at, "<origin", "xyz").0)[2],
        robot::flange_origin().translation[2]
    );
    assert!(!urdf.contains("<mesh"), "primitive geometry only");
    assert_eq!(urdf.matches("<joint ").count(), 8);
}
