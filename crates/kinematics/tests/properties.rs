//! Properties that need no external reference: the Jacobians are derivatives (checked by
//! central finite differences), FK is unit, and G(x) J = the geometric Jacobian.

use dq::{DualQuaternion, Quaternion, Vector3, Vector7, generalized_jacobian};
use kinematics::{DhParameters, JointType, Lwr4, SerialChain, unit_error};
use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;

/// Step of the central differences; the truncation error is O(h²) ≈ 1e-12 and the rounding
/// error O(ε/h) ≈ 1e-10, so 1e-8 leaves a wide margin while still catching any wrong term.
const H: f64 = 1e-6;
const FD_TOLERANCE: f64 = 1e-8;

fn unit_dq() -> impl Strategy<Value = DualQuaternion> {
    (
        prop::array::uniform4(-1.0..1.0f64),
        prop::array::uniform3(-0.5..0.5f64),
    )
        .prop_filter("rotation quaternion away from zero", |(r, _)| {
            r.iter().map(|v| v * v).sum::<f64>() > 1e-2
        })
        .prop_map(|(r, t)| {
            let r = Quaternion::new(r[0], r[1], r[2], r[3]);
            let r = r.scale(1.0 / r.norm());
            DualQuaternion::from_rotation_translation(r, &Vector3::from(t))
        })
}

fn joints7(half_width: f64) -> impl Strategy<Value = Vector7> {
    prop::array::uniform7(-half_width..half_width).prop_map(Vector7::from)
}

fn lwr4_with_frames() -> impl Strategy<Value = Lwr4> {
    (unit_dq(), unit_dq()).prop_map(|(reference, effector)| {
        let mut robot = Lwr4::new(effector).unwrap();
        robot.set_reference_frame(reference).unwrap();
        robot
    })
}

/// A random 4-joint chain mixing revolute and prismatic joints, with random frames.
fn generic_chain4() -> impl Strategy<Value = SerialChain<4>> {
    let row = (prop::array::uniform4(-2.0..2.0f64), any::<bool>()).prop_map(|(p, prismatic)| {
        DhParameters {
            theta: p[0],
            d: 0.3 * p[1],
            a: 0.3 * p[2],
            alpha: p[3],
            joint_type: if prismatic {
                JointType::Prismatic
            } else {
                JointType::Revolute
            },
        }
    });
    (prop::array::uniform4(row), unit_dq(), unit_dq()).prop_map(|(rows, reference, effector)| {
        let mut chain = SerialChain::new(rows).unwrap();
        chain.set_reference_frame(reference).unwrap();
        chain.set_effector(effector).unwrap();
        chain
    })
}

fn fd_jacobian<const N: usize>(chain: &SerialChain<N>, q: &SVector<f64, N>) -> SMatrix<f64, 8, N> {
    SMatrix::<f64, 8, N>::from_columns(&core::array::from_fn::<_, N, _>(|i| {
        let mut plus = *q;
        let mut minus = *q;
        plus[i] += H;
        minus[i] -= H;
        (chain.fk(&plus).vec8() - chain.fk(&minus).vec8()) / (2.0 * H)
    }))
}

/// d/dt J(q + t q̇) at t = 0.
fn fd_jacobian_derivative<const N: usize>(
    chain: &SerialChain<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> SMatrix<f64, 8, N> {
    (chain.pose_jacobian(&(q + H * qd)) - chain.pose_jacobian(&(q - H * qd))) / (2.0 * H)
}

fn check_chain<const N: usize>(
    chain: &SerialChain<N>,
    q: &SVector<f64, N>,
    qd: &SVector<f64, N>,
) -> Result<(), TestCaseError> {
    let (x, j, jd) = chain.fk_jacobians(q, qd);
    prop_assert!(unit_error(&x) < 1e-14, "FK not unit: {:e}", unit_error(&x));
    let j_err = (j - fd_jacobian(chain, q)).amax();
    prop_assert!(j_err < FD_TOLERANCE, "J vs finite differences: {j_err:e}");
    let jd_err = (jd - fd_jacobian_derivative(chain, q, qd)).amax();
    prop_assert!(
        jd_err < FD_TOLERANCE,
        "J_dot vs finite differences: {jd_err:e}"
    );

    let gj = generalized_jacobian(&x) * j;
    let jg = chain.geometric_jacobian(q);
    for i in 0..N {
        // G J = [0, J_v, 0, J_ω] (rows 0 and 4 vanish for a unit x).
        prop_assert!(gj[(0, i)].abs() < 1e-12 && gj[(4, i)].abs() < 1e-12);
        for r in 0..3 {
            prop_assert!(
                (gj[(1 + r, i)] - jg[(r, i)]).abs() < 1e-12,
                "linear row {r} col {i}"
            );
            prop_assert!(
                (gj[(5 + r, i)] - jg[(3 + r, i)]).abs() < 1e-12,
                "angular row {r} col {i}"
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn lwr4_jacobians_are_derivatives(robot in lwr4_with_frames(), q in joints7(3.0), qd in joints7(1.5)) {
        check_chain(robot.chain(), &q, &qd)?;
    }

    #[test]
    fn lwr4_flange_jacobians_are_derivatives(q in joints7(3.0), qd in joints7(1.5)) {
        check_chain(Lwr4::with_flange().chain(), &q, &qd)?;
    }

    #[test]
    fn generic_chain_jacobians_are_derivatives(
        chain in generic_chain4(),
        q in prop::array::uniform4(-2.0..2.0f64),
        qd in prop::array::uniform4(-1.5..1.5f64),
    ) {
        check_chain(&chain, &SVector::from(q), &SVector::from(qd))?;
    }

    /// Frames compose as DQ Robotics applies them: x = reference · raw · effector.
    #[test]
    fn frames_compose(robot in lwr4_with_frames(), q in joints7(3.0)) {
        let raw = Lwr4::dqrobotics().fk(&q);
        let expected = robot.chain().reference_frame() * raw * robot.effector();
        prop_assert!(robot.fk(&q).max_abs_diff(&expected) < 1e-14);
    }
}

#[test]
fn geometric_jacobian_at_stretched_pose() {
    // q = 0: every axis lies on the z axis or along ±y/±x; the flange is at (0, 0, 1.178).
    let jg = Lwr4::with_flange().geometric_jacobian(&Vector7::zeros());
    // Joint A1 rotates about z through the flange: no linear velocity, ω = z.
    assert!((jg.column(0) - SVector::<f64, 6>::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0)).amax() < 1e-15);
    // Joint A2's axis is ∓y at height 0.31: the flange 0.868 m above moves along x.
    let c1 = jg.column(1);
    assert!((c1[0].abs() - 0.868).abs() < 1e-15 && c1[1].abs() < 1e-15 && c1[2].abs() < 1e-15);
    assert!((c1[4].abs() - 1.0).abs() < 1e-15);
}
