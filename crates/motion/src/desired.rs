//! The desired pose with its first two time derivatives, in the two forms the controller
//! needs: the dual-quaternion derivatives `ẋ_d`, `ẍ_d` (what `control::Reference` carries) and
//! the twist `[ω; v]` with its derivative.

use dq::{DualQuaternion, Quaternion, Vector3, Vector6, stack6};

/// A twist (or its time derivative) of a pose `x = r + ε ½ p r`, **in the base frame**:
/// `angular = ω = vec3(2 ṙ r*)` (rad/s) and `linear = ṗ` (m/s), the velocity of the tool point.
///
/// This is the convention of `control` (its `ζ = [ω; v]`, there in `F_r`) and of `dq`'s
/// `E` matrix: `ω + ε ṗ = E(x) ẏ`. It is not the screw twist `ξ` of `ẋ = ½ ξ x`, whose dual
/// part is `ṗ + p × ω`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Angular part (rad/s, or rad/s² for an acceleration), base frame.
    pub angular: Vector3,
    /// Linear part (m/s, or m/s²), base frame.
    pub linear: Vector3,
}

impl Twist {
    /// Zero.
    pub fn zero() -> Self {
        Self::default()
    }

    /// `vec6 = [angular; linear]`, the layout of `control`'s `ζ`.
    pub fn vec6(&self) -> Vector6 {
        stack6(&self.angular, &self.linear)
    }
}

/// The desired pose at one instant and its time derivatives, all in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desired {
    /// `x_d`, a unit dual quaternion.
    pub x: DualQuaternion,
    /// `ẋ_d`, the time derivative of `x_d` (1/s), as `control::Reference::x_dot` takes it.
    pub x_dot: DualQuaternion,
    /// `ẍ_d` (1/s²), as `control::Reference::x_ddot` takes it.
    pub x_ddot: DualQuaternion,
    /// `[ω; ṗ]` of `x_d`, base frame (rad/s, m/s).
    pub twist: Twist,
    /// `[ω̇; p̈]`, base frame (rad/s², m/s²).
    pub acceleration: Twist,
}

impl Desired {
    /// At rest at `x`.
    pub fn at_rest(x: DualQuaternion) -> Self {
        Self {
            x,
            x_dot: DualQuaternion::ZERO,
            x_ddot: DualQuaternion::ZERO,
            twist: Twist::zero(),
            acceleration: Twist::zero(),
        }
    }

    /// The pose `x` moving with `twist` and `acceleration` (base frame), with `ẋ`, `ẍ`
    /// from `ṙ = ½ ω r`, `r̈ = ½ (ω̇ r + ω ṙ)`, `ẋ = ṙ + ε ½ (ṗ r + p ṙ)`,
    /// `ẍ = r̈ + ε ½ (p̈ r + 2 ṗ ṙ + p r̈)`.
    pub fn moving(x: DualQuaternion, twist: Twist, acceleration: Twist) -> Self {
        let r = x.p;
        let p = Quaternion::pure(&x.translation());
        let w = Quaternion::pure(&twist.angular);
        let v = Quaternion::pure(&twist.linear);
        let r_dot = (w * r).scale(0.5);
        let r_ddot = (Quaternion::pure(&acceleration.angular) * r + w * r_dot).scale(0.5);
        let x_dot = DualQuaternion::new(r_dot, (v * r + p * r_dot).scale(0.5));
        let x_ddot = DualQuaternion::new(
            r_ddot,
            (Quaternion::pure(&acceleration.linear) * r + (v * r_dot).scale(2.0) + p * r_ddot)
                .scale(0.5),
        );
        Self {
            x,
            x_dot,
            x_ddot,
            twist,
            acceleration,
        }
    }
}
