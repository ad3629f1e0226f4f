//! Agreement with the DQ Robotics Python package (fixtures from tools/fixtures/gen_lwr4.py):
//! FK, pose Jacobian and its derivative for the LWR4 as shipped, with the flange effector,
//! with a random reference frame and effector, and a generic 3-joint chain with prismatic
//! joints and non-zero θ offsets and a.

use dq::{DualQuaternion, Vector7, Vector8};
use kinematics::{Lwr4, SerialChain, flange_effector};
use nalgebra::{SMatrix, SVector};
use serde::Deserialize;

const TOLERANCE: f64 = 1e-12;
const FIXTURE: &str = include_str!("fixtures/dqrobotics_kinematics.json");

#[derive(Deserialize)]
struct Fixture {
    dqrobotics_version: String,
    chains: Vec<Chain>,
}

#[derive(Deserialize)]
struct Chain {
    name: String,
    dh: Vec<Vec<f64>>,
    reference: Vec<f64>,
    effector: Vec<f64>,
    cases: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    tag: String,
    q: Vec<f64>,
    q_dot: Vec<f64>,
    pose: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    jacobian_derivative: Vec<Vec<f64>>,
}

/// Largest absolute difference per quantity over a set of cases.
#[derive(Debug, Default)]
struct Worst {
    cases: usize,
    pose: f64,
    jacobian: f64,
    jacobian_derivative: f64,
}

fn fixture() -> Fixture {
    serde_json::from_str(FIXTURE).expect("fixture parses")
}

fn chain<'a>(f: &'a Fixture, name: &str) -> &'a Chain {
    f.chains
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("chain {name} in fixture"))
}

fn dq8(v: &[f64]) -> DualQuaternion {
    DualQuaternion::from_vec8(&Vector8::from_column_slice(v))
}

fn matrix<const N: usize>(rows: &[Vec<f64>]) -> SMatrix<f64, 8, N> {
    assert_eq!(rows.len(), 8);
    SMatrix::<f64, 8, N>::from_fn(|r, c| {
        assert_eq!(rows[r].len(), N);
        rows[r][c]
    })
}

fn compare<const N: usize>(chain: &SerialChain<N>, cases: &[Case], worst: &mut Worst) {
    for case in cases {
        let q = SVector::<f64, N>::from_column_slice(&case.q);
        let qd = SVector::<f64, N>::from_column_slice(&case.q_dot);
        let (x, j, jd) = chain.fk_jacobians(&q, &qd);
        let pose_err = x.max_abs_diff(&dq8(&case.pose));
        let j_err = (j - matrix::<N>(&case.jacobian)).amax();
        let jd_err = (jd - matrix::<N>(&case.jacobian_derivative)).amax();
        // The single-purpose methods must agree with the combined one.
        assert_eq!(chain.fk(&q), x, "{}", case.tag);
        assert_eq!(chain.pose_jacobian(&q), j, "{}", case.tag);
        assert_eq!(chain.pose_jacobian_derivative(&q, &qd), jd, "{}", case.tag);
        assert!(
            pose_err <= TOLERANCE && j_err <= TOLERANCE && jd_err <= TOLERANCE,
            "{}: pose {pose_err:e}, J {j_err:e}, J_dot {jd_err:e}",
            case.tag
        );
        worst.cases += 1;
        worst.pose = worst.pose.max(pose_err);
        worst.jacobian = worst.jacobian.max(j_err);
        worst.jacobian_derivative = worst.jacobian_derivative.max(jd_err);
    }
}

fn dh_matrix<const N: usize>(rows: &[Vec<f64>]) -> SMatrix<f64, 5, N> {
    SMatrix::<f64, 5, N>::from_fn(|r, c| rows[r][c])
}

#[test]
fn lwr4_as_shipped_matches_dqrobotics() {
    let f = fixture();
    let c = chain(&f, "lwr4_none");
    assert!(c.cases.len() >= 50);
    assert!(
        c.cases.iter().any(|k| k.q.iter().all(|&v| v == 0.0)),
        "q = 0 is covered"
    );
    assert_eq!(dq8(&c.effector), DualQuaternion::ONE);
    let robot = Lwr4::dqrobotics();
    let mut worst = Worst::default();
    compare(robot.chain(), &c.cases, &mut worst);
    println!("DQ Robotics {} lwr4_none: {worst:?}", f.dqrobotics_version);
}

#[test]
fn lwr4_flange_matches_dqrobotics_set_effector() {
    let f = fixture();
    let c = chain(&f, "lwr4_flange");
    assert!(c.cases.len() >= 50);
    assert!(dq8(&c.effector).max_abs_diff(&flange_effector()) == 0.0);
    let robot = Lwr4::with_flange();
    let mut worst = Worst::default();
    compare(robot.chain(), &c.cases, &mut worst);
    println!(
        "DQ Robotics {} lwr4_flange: {worst:?}",
        f.dqrobotics_version
    );
}

#[test]
fn dh_table_matches_dqrobotics_getters() {
    let f = fixture();
    let from_fixture =
        SerialChain::<7>::from_dqrobotics_dh(&dh_matrix::<7>(&chain(&f, "lwr4_none").dh)).unwrap();
    assert_eq!(from_fixture.dh(), Lwr4::dqrobotics().chain().dh());
}

#[test]
fn reference_frame_and_effector_match_dqrobotics() {
    let f = fixture();
    let c = chain(&f, "lwr4_reference");
    let mut robot = Lwr4::new(dq8(&c.effector)).unwrap();
    robot.set_reference_frame(dq8(&c.reference)).unwrap();
    let mut worst = Worst::default();
    compare(robot.chain(), &c.cases, &mut worst);
    println!(
        "DQ Robotics {} lwr4_reference: {worst:?}",
        f.dqrobotics_version
    );
}

#[test]
fn generic_chain_with_prismatic_joints_matches_dqrobotics() {
    let f = fixture();
    let c = chain(&f, "rpp3_generic");
    let mut robot = SerialChain::<3>::from_dqrobotics_dh(&dh_matrix::<3>(&c.dh)).unwrap();
    robot.set_reference_frame(dq8(&c.reference)).unwrap();
    robot.set_effector(dq8(&c.effector)).unwrap();
    let mut worst = Worst::default();
    compare(&robot, &c.cases, &mut worst);
    println!(
        "DQ Robotics {} rpp3_generic: {worst:?}",
        f.dqrobotics_version
    );
}

#[test]
fn named_configurations_are_present() {
    let f = fixture();
    let c = chain(&f, "lwr4_none");
    let find = |tag: &str| {
        c.cases
            .iter()
            .find(|k| k.tag == tag)
            .unwrap_or_else(|| panic!("{tag}"))
    };
    let qstart = find("dqrobotics_qstart");
    assert_eq!(qstart.q, vec![0.0, 0.3770, 0.1257, -0.5655, 0.0, 0.0, 0.0]);
    // q = (0.1 .. 0.7): the perf-anchor geometry check, to the 6 printed decimals.
    let tenths = find("tenths_0.1_to_0.7");
    let t = Lwr4::dqrobotics()
        .fk(&Vector7::from_column_slice(&tenths.q))
        .translation();
    let anchor = [-0.013072, 0.043795, 1.082905];
    for k in 0..3 {
        assert!((t[k] - anchor[k]).abs() < 5e-7, "{t}");
    }
    // q = 0: stretched along +z, 1 + ε 0.55 k.
    let zero = find("zero_stretched_singular");
    assert!(dq8(&zero.pose).max_abs_diff(&dq8(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.55])) < 1e-15);
}
