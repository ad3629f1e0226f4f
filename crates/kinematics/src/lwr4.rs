//! The KUKA LWR4+ model: DQ Robotics' `KukaLw4Robot` DH table, the tool flange, joint
//! limits and joint names.

use dq::{DualQuaternion, Vector3, Vector7};

use crate::chain::{GeometricJacobian, JointVector, PoseJacobian, SerialChain};
use crate::dh::DhParameters;
use crate::error::{KinematicsError, Result};

/// Degrees of freedom of the LWR4+.
pub const LWR4_DOF: usize = 7;

/// Joint names in FRI array order (index 0..6); KUKA calls the third joint E1.
pub const JOINT_NAMES: [&str; LWR4_DOF] = ["A1", "A2", "E1", "A3", "A4", "A5", "A6"];

/// Distance from the wrist point (DQ Robotics' last frame) to the tool flange along z (m).
pub const FLANGE_OFFSET_M: f64 = 0.078;

const FRAC_PI_2: f64 = core::f64::consts::FRAC_PI_2;

/// `KukaLw4Robot::kinematics()` (dqrobotics/cpp:src/robots/KukaLw4Robot.cpp), standard DH:
/// d = (0.31, 0, 0.4, 0, 0.39, 0, 0) m, a = 0, α = (π/2, −π/2, −π/2, π/2, π/2, −π/2, 0),
/// θ offsets 0, all revolute.
pub const LWR4_DH: [DhParameters; LWR4_DOF] = [
    DhParameters::revolute(0.0, 0.310, 0.0, FRAC_PI_2),
    DhParameters::revolute(0.0, 0.0, 0.0, -FRAC_PI_2),
    DhParameters::revolute(0.0, 0.400, 0.0, -FRAC_PI_2),
    DhParameters::revolute(0.0, 0.0, 0.0, FRAC_PI_2),
    DhParameters::revolute(0.0, 0.390, 0.0, FRAC_PI_2),
    DhParameters::revolute(0.0, 0.0, 0.0, -FRAC_PI_2),
    DhParameters::revolute(0.0, 0.0, 0.0, 0.0),
];

/// The tool-flange effector `1 + ε ½ 0.078 k`: the flange frame in DQ Robotics' last frame.
pub fn flange_effector() -> DualQuaternion {
    DualQuaternion::from_translation(&Vector3::new(0.0, 0.0, FLANGE_OFFSET_M))
}

/// Per-joint position and velocity limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits<const N: usize> {
    /// Lower position limits (rad).
    pub position_lower: JointVector<N>,
    /// Upper position limits (rad).
    pub position_upper: JointVector<N>,
    /// Symmetric limits on |q̇| (rad/s).
    pub velocity: JointVector<N>,
    /// Joint names used in errors.
    pub names: [&'static str; N],
}

impl JointLimits<LWR4_DOF> {
    /// The LWR4+ limits: ±170° (A1 E1 A4 A6) and ±120° (A2 A3 A5) in position; in velocity the
    /// KRC's own values from `rsidef7.dat` as TUM's `kuka_fri` quotes them (120 120 160 160 250
    /// 220 220 °/s; the open-source URDF's lower values are not the controller's, see
    /// docs/protocols.md).
    pub fn lwr4() -> Self {
        let position_deg = [170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 170.0];
        let velocity_deg = [120.0, 120.0, 160.0, 160.0, 250.0, 220.0, 220.0];
        let upper = Vector7::from(position_deg).map(f64::to_radians);
        Self {
            position_lower: -upper,
            position_upper: upper,
            velocity: Vector7::from(velocity_deg).map(f64::to_radians),
            names: JOINT_NAMES,
        }
    }
}

impl<const N: usize> JointLimits<N> {
    /// Checks `lower ≤ q ≤ upper` joint by joint.
    ///
    /// # Errors
    /// [`KinematicsError::NonFiniteJointValue`] or [`KinematicsError::PositionLimit`] for the
    /// first offending joint.
    pub fn check_position(&self, q: &JointVector<N>) -> Result<()> {
        crate::chain::check_finite("q", q)?;
        for i in 0..N {
            let (lower, upper) = (self.position_lower[i], self.position_upper[i]);
            if q[i] < lower || q[i] > upper {
                return Err(KinematicsError::PositionLimit {
                    name: self.names[i],
                    value: q[i],
                    lower,
                    upper,
                });
            }
        }
        Ok(())
    }

    /// Checks `|q̇| ≤ limit` joint by joint.
    ///
    /// # Errors
    /// [`KinematicsError::NonFiniteJointValue`] or [`KinematicsError::VelocityLimit`] for the
    /// first offending joint.
    pub fn check_velocity(&self, q_dot: &JointVector<N>) -> Result<()> {
        crate::chain::check_finite("q_dot", q_dot)?;
        for i in 0..N {
            if q_dot[i].abs() > self.velocity[i] {
                return Err(KinematicsError::VelocityLimit {
                    name: self.names[i],
                    value: q_dot[i],
                    limit: self.velocity[i],
                });
            }
        }
        Ok(())
    }
}

/// The KUKA LWR4+: DQ Robotics' chain, a settable effector, and the joint limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lwr4 {
    chain: SerialChain<LWR4_DOF>,
    limits: JointLimits<LWR4_DOF>,
}

impl Lwr4 {
    /// The LWR4+ with the given effector (pose in DQ Robotics' last frame, i.e. the wrist
    /// point; for a tool on the flange pass `flange_effector() * tool`).
    ///
    /// # Errors
    /// [`KinematicsError::NotUnitFrame`] if `effector` is not a finite unit dual quaternion.
    pub fn new(effector: DualQuaternion) -> Result<Self> {
        let mut chain = Self::dqrobotics().chain;
        chain.set_effector(effector)?;
        Ok(Self {
            chain,
            limits: JointLimits::lwr4(),
        })
    }

    /// The LWR4+ with the effector at the tool flange, 0.078 m along z of the last frame.
    pub fn with_flange() -> Self {
        let mut lwr = Self::dqrobotics();
        lwr.chain
            .set_effector(flange_effector())
            .expect("the flange translation is a unit dual quaternion");
        lwr
    }

    /// DQ Robotics' `KukaLw4Robot::kinematics()` as shipped: identity reference and effector
    /// (the effector is the wrist point).
    pub fn dqrobotics() -> Self {
        let chain = SerialChain::new(LWR4_DH).expect("the LWR4 DH table is finite");
        Self {
            chain,
            limits: JointLimits::lwr4(),
        }
    }

    /// The underlying chain.
    pub fn chain(&self) -> &SerialChain<LWR4_DOF> {
        &self.chain
    }

    /// The joint limits.
    pub fn limits(&self) -> &JointLimits<LWR4_DOF> {
        &self.limits
    }

    /// The effector (pose in the last DH frame).
    pub fn effector(&self) -> DualQuaternion {
        self.chain.effector()
    }

    /// See [`SerialChain::set_effector`].
    ///
    /// # Errors
    /// [`KinematicsError::NotUnitFrame`].
    pub fn set_effector(&mut self, effector: DualQuaternion) -> Result<()> {
        self.chain.set_effector(effector)
    }

    /// See [`SerialChain::set_reference_frame`].
    ///
    /// # Errors
    /// [`KinematicsError::NotUnitFrame`].
    pub fn set_reference_frame(&mut self, reference: DualQuaternion) -> Result<()> {
        self.chain.set_reference_frame(reference)
    }

    /// See [`SerialChain::fk`].
    #[inline]
    pub fn fk(&self, q: &Vector7) -> DualQuaternion {
        self.chain.fk(q)
    }

    /// See [`SerialChain::pose_jacobian`].
    #[inline]
    pub fn pose_jacobian(&self, q: &Vector7) -> PoseJacobian<LWR4_DOF> {
        self.chain.pose_jacobian(q)
    }

    /// See [`SerialChain::pose_jacobian_derivative`].
    #[inline]
    pub fn pose_jacobian_derivative(&self, q: &Vector7, q_dot: &Vector7) -> PoseJacobian<LWR4_DOF> {
        self.chain.pose_jacobian_derivative(q, q_dot)
    }

    /// See [`SerialChain::geometric_jacobian`].
    #[inline]
    pub fn geometric_jacobian(&self, q: &Vector7) -> GeometricJacobian<LWR4_DOF> {
        self.chain.geometric_jacobian(q)
    }

    /// See [`SerialChain::fk_jacobian`].
    #[inline]
    pub fn fk_jacobian(&self, q: &Vector7) -> (DualQuaternion, PoseJacobian<LWR4_DOF>) {
        self.chain.fk_jacobian(q)
    }

    /// See [`SerialChain::fk_jacobians`].
    #[inline]
    pub fn fk_jacobians(
        &self,
        q: &Vector7,
        q_dot: &Vector7,
    ) -> (
        DualQuaternion,
        PoseJacobian<LWR4_DOF>,
        PoseJacobian<LWR4_DOF>,
    ) {
        self.chain.fk_jacobians(q, q_dot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretched_arm_points_up() {
        let q = Vector7::zeros();
        let wrist = Lwr4::dqrobotics().fk(&q);
        assert!((wrist.translation() - Vector3::new(0.0, 0.0, 1.1)).amax() < 1e-15);
        let flange = Lwr4::with_flange().fk(&q);
        assert!((flange.translation() - Vector3::new(0.0, 0.0, 1.178)).amax() < 1e-15);
    }

    #[test]
    fn perf_anchor_geometry() {
        let q = Vector7::from([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
        let t = Lwr4::dqrobotics().fk(&q).translation();
        assert!(
            (t - Vector3::new(-0.013072, 0.043795, 1.082905)).amax() < 5e-7,
            "{t}"
        );
    }

    #[test]
    fn limits_alternate_and_name_joints() {
        let limits = JointLimits::lwr4();
        assert!((limits.position_upper[0] - 170f64.to_radians()).abs() < 1e-15);
        assert!((limits.position_upper[1] - 120f64.to_radians()).abs() < 1e-15);
        assert!((limits.velocity[4] - 250f64.to_radians()).abs() < 1e-15);
        let mut q = Vector7::zeros();
        assert!(limits.check_position(&q).is_ok());
        q[3] = -2.2;
        assert!(matches!(
            limits.check_position(&q),
            Err(KinematicsError::PositionLimit { name: "A3", .. })
        ));
        let mut qd = Vector7::zeros();
        qd[2] = 3.0;
        assert!(matches!(
            limits.check_velocity(&qd),
            Err(KinematicsError::VelocityLimit { name: "E1", .. })
        ));
        qd[2] = f64::NAN;
        assert!(matches!(
            limits.check_velocity(&qd),
            Err(KinematicsError::NonFiniteJointValue {
                quantity: "q_dot",
                joint: 2,
                ..
            })
        ));
    }

    #[test]
    fn new_refuses_non_unit_effector() {
        assert!(Lwr4::new(DualQuaternion::ZERO).is_err());
        assert_eq!(Lwr4::new(flange_effector()).unwrap(), Lwr4::with_flange());
    }
}
