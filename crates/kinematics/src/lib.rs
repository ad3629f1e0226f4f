//! Serial-chain kinematics on unit dual quaternions, with DQ Robotics' conventions, and the
//! KUKA LWR4+ model.
//!
//! A [`SerialChain<N>`] is a standard-DH chain as DQ Robotics' `DQ_SerialManipulatorDH`
//! builds it: `x(q) = reference · A_0(q_0) ⋯ A_{N−1}(q_{N−1}) · effector`, where `x` is a
//! unit dual quaternion (`vec8 = [P.w P.x P.y P.z D.w D.x D.y D.z]`) and lengths are in metres.
//! It gives FK, the 8 x N pose Jacobian (`vec8(ẋ) = J q̇`), its time derivative
//! (`vec8(ẍ) = J̇ q̇ + J q̈`, O(N) closed form) and the 6 x N geometric Jacobian
//! (`[linear; angular]` in the reference frame).
//!
//! Real-time contract: every kinematic method is allocation-free, fixed-size and O(N), with
//! one sin/cos pair per revolute joint; nothing here blocks or reads a clock. [`Lwr4`] is the
//! 7-joint arm with its flange, limits and FRI joint names.

#![warn(missing_docs)]

mod chain;
mod dh;
mod error;
mod lwr4;
mod screw;

pub use chain::{
    GeometricJacobian, JointVector, PoseJacobian, SerialChain, UNIT_TOLERANCE, check_finite,
    unit_error,
};
pub use dh::{DhParameters, JointType};
pub use error::{KinematicsError, Result};
pub use lwr4::{
    FLANGE_OFFSET_M, JOINT_NAMES, JointLimits, LWR4_DH, LWR4_DOF, Lwr4, flange_effector,
};
