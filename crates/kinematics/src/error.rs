//! The crate's error type.

/// Why a chain could not be built or an input was refused.
///
/// Small and `Copy` (no strings), so it can be returned from a real-time loop.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// A DH parameter is NaN or infinite.
    #[error("DH parameter {parameter} of joint {joint} is not finite ({value})")]
    NonFiniteDhParameter {
        /// 0-based joint index.
        joint: usize,
        /// `"theta"`, `"d"`, `"a"` or `"alpha"`.
        parameter: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A joint-type code other than DQ Robotics' 0 (revolute) or 1 (prismatic).
    #[error("joint type code of joint {joint} is {code}, expected 0 (revolute) or 1 (prismatic)")]
    UnknownJointType {
        /// 0-based joint index.
        joint: usize,
        /// The offending code.
        code: f64,
    },
    /// A reference frame or effector that is not a finite unit dual quaternion.
    #[error(
        "{frame} is not a unit dual quaternion (| |P|^2 - 1 | or |P.D| is {unit_error:e}, tolerance {tolerance:e})"
    )]
    NotUnitFrame {
        /// `"reference frame"` or `"effector"`.
        frame: &'static str,
        /// `max(| |P|^2 - 1 |, |P.D|)`, NaN if a coefficient is not finite.
        unit_error: f64,
        /// The accepted tolerance.
        tolerance: f64,
    },
    /// A joint position or velocity is NaN or infinite.
    #[error("{quantity}[{joint}] is not finite ({value})")]
    NonFiniteJointValue {
        /// `"q"` or `"q_dot"`.
        quantity: &'static str,
        /// 0-based joint index.
        joint: usize,
        /// The offending value.
        value: f64,
    },
    /// A joint position outside its limits.
    #[error("joint {name} position {value} rad is outside [{lower}, {upper}] rad")]
    PositionLimit {
        /// Joint name (LWR4+: A1 A2 E1 A3 A4 A5 A6).
        name: &'static str,
        /// Commanded or measured position (rad).
        value: f64,
        /// Lower limit (rad).
        lower: f64,
        /// Upper limit (rad).
        upper: f64,
    },
    /// A joint velocity whose magnitude exceeds its limit.
    #[error("joint {name} velocity {value} rad/s exceeds the limit {limit} rad/s")]
    VelocityLimit {
        /// Joint name (LWR4+: A1 A2 E1 A3 A4 A5 A6).
        name: &'static str,
        /// Velocity (rad/s).
        value: f64,
        /// Symmetric limit on |velocity| (rad/s).
        limit: f64,
    },
}

/// `Result` with [`KinematicsError`].
pub type Result<T> = core::result::Result<T, KinematicsError>;
