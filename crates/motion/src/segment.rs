//! One rest-to-rest move between two unit dual-quaternion poses: straight-line translation
//! with SLERP rotation, timed by the quintic law.
//!
//! With DQ Robotics' log (`log x = ½ (φ n + ε p)`), `x(s) = x0 (x0* x1)^s` is exactly this
//! path: the rotation is `r0 (r0* r1)^s` and the translation `p0 + s (p1 - p0)`, a straight
//! line in the base frame. It is evaluated in that decoupled form, which gives the
//! derivatives in closed form. (A screw motion, the other reading of "ScLERP", moves the tool
//! point on a helix; a straight line is what an operator expects of `move --to`, and its
//! workspace check needs only the end points.)

use dq::{DualQuaternion, Quaternion, Vector3};

use crate::desired::{Desired, Twist};
use crate::error::MotionError;
use crate::limits::Limits;
use crate::time_law::Progress;

/// Largest `|‖P‖ - 1|` or `|P·D|` accepted for a pose (the value `control` uses).
pub const POSE_UNIT_TOLERANCE: f64 = 1e-9;

/// Largest rotation (rad) between consecutive poses: near a half turn `q` and `-q` are
/// equally near, so the direction of the turn would hinge on rounding.
pub const MAX_SEGMENT_ANGLE: f64 = core::f64::consts::PI - 0.01;

/// A planned move from `start` to `end` in `duration` seconds. `Copy`; evaluating it
/// allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    /// Start pose, exactly as given.
    start: DualQuaternion,
    /// End pose: the target or its negative (the same pose), whichever continues the path
    /// from `start`, so the rotation takes the short way.
    end: DualQuaternion,
    /// Rotation of `start`.
    r0: Quaternion,
    /// Translation of `start`, m, base frame.
    p0: Vector3,
    /// `p1 - p0`, m, base frame.
    delta_p: Vector3,
    /// `log(r0* r1) = (φ/2) n`, `n` in the frame of `start`.
    half_rotation: Quaternion,
    /// `φ r0 n r0*`: the angular velocity per unit `ṡ`, rad, base frame.
    rotation_vector: Vector3,
    /// Rotation angle `φ ∈ [0, MAX_SEGMENT_ANGLE]`, rad.
    angle: f64,
    /// Duration, s (zero only for a move of zero length).
    duration: f64,
}

impl Segment {
    /// Standing still at `x` (zero length, zero duration). `x` is not checked.
    pub fn hold(x: DualQuaternion) -> Self {
        Self {
            start: x,
            end: x,
            r0: x.p,
            p0: x.translation(),
            delta_p: Vector3::zeros(),
            half_rotation: Quaternion::ZERO,
            rotation_vector: Vector3::zeros(),
            angle: 0.0,
            duration: 0.0,
        }
    }

    /// A move from `x0` to `x1` (unit, base frame) in `duration` seconds, checked against
    /// `limits`.
    ///
    /// # Errors
    /// [`MotionError::NonFinitePose`] / [`MotionError::NotUnitPose`] (waypoint 0 or 1),
    /// [`MotionError::HalfTurn`], [`MotionError::InvalidTime`] for a duration that is not
    /// finite and positive, [`MotionError::InvalidLimit`], and
    /// [`MotionError::LimitExceeded`] naming the limit and the peak value.
    pub fn with_duration(
        x0: &DualQuaternion,
        x1: &DualQuaternion,
        duration: f64,
        limits: &Limits,
    ) -> Result<Self, MotionError> {
        check_pose(x0, 0)?;
        Self::ending_at(x0, x1, duration, limits, 1)
    }

    /// The shortest move from `x0` to `x1` that respects `limits`
    /// ([`Limits::min_duration`]).
    ///
    /// # Errors
    /// As [`with_duration`](Self::with_duration), except the limit and time errors.
    pub fn from_limits(
        x0: &DualQuaternion,
        x1: &DualQuaternion,
        limits: &Limits,
    ) -> Result<Self, MotionError> {
        check_pose(x0, 0)?;
        limits.validate()?;
        let mut segment = Self::geometry(x0, x1, 1)?;
        segment.duration = limits.min_duration(segment.distance(), segment.angle);
        Ok(segment)
    }

    /// The move from `x0` (already checked) to waypoint `index` in `duration` s.
    pub(crate) fn ending_at(
        x0: &DualQuaternion,
        x1: &DualQuaternion,
        duration: f64,
        limits: &Limits,
        index: usize,
    ) -> Result<Self, MotionError> {
        limits.validate()?;
        let mut segment = Self::geometry(x0, x1, index)?;
        if !(duration.is_finite() && duration > 0.0) {
            return Err(MotionError::InvalidTime {
                index,
                time: duration,
            });
        }
        limits.check(segment.distance(), segment.angle, duration, index)?;
        segment.duration = duration;
        Ok(segment)
    }

    /// The path from `x0` to `x1` (waypoint `index`), with zero duration.
    pub(crate) fn geometry(
        x0: &DualQuaternion,
        x1: &DualQuaternion,
        index: usize,
    ) -> Result<Self, MotionError> {
        check_pose(x1, index)?;
        // Re(r0* r1) = r0 · r1: a negative value means x1's representative turns the long way.
        let end = if x0.p.dot(&x1.p) < 0.0 { -*x1 } else { *x1 };
        let r0 = x0.p;
        let half_rotation = (r0.conj() * end.p).log();
        let angle = 2.0 * half_rotation.im_norm();
        if angle > MAX_SEGMENT_ANGLE {
            return Err(MotionError::HalfTurn {
                index,
                angle,
                max: MAX_SEGMENT_ANGLE,
            });
        }
        let p0 = x0.translation();
        Ok(Self {
            start: *x0,
            end,
            r0,
            p0,
            delta_p: end.translation() - p0,
            half_rotation,
            rotation_vector: (r0 * half_rotation * r0.conj()).vec3() * 2.0,
            angle,
            duration: 0.0,
        })
    }

    /// The desired pose and its derivatives `t` seconds after the start. Before the start it
    /// is `start` at rest, from `duration` on `end` at rest, both exactly.
    #[inline]
    pub fn evaluate(&self, t: f64) -> Desired {
        if t >= self.duration {
            return Desired::at_rest(self.end);
        }
        if t <= 0.0 || t.is_nan() {
            return Desired::at_rest(self.start);
        }
        let law = Progress::quintic(t, self.duration);
        self.at(&law)
    }

    /// The pose at path parameter `law.s` moving with `ṡ`, `s̈`: `r = r0 exp(s log(r0* r1))`,
    /// `p = p0 + s Δp`; `ω = ṡ φ r0 n r0*`, `ṗ = ṡ Δp`, and likewise with `s̈`.
    #[inline]
    fn at(&self, law: &Progress) -> Desired {
        let r = self.r0 * self.half_rotation.scale(law.s).exp();
        let p = self.p0 + self.delta_p * law.s;
        let twist = Twist {
            angular: self.rotation_vector * law.s_dot,
            linear: self.delta_p * law.s_dot,
        };
        let acceleration = Twist {
            angular: self.rotation_vector * law.s_ddot,
            linear: self.delta_p * law.s_ddot,
        };
        Desired::moving(
            DualQuaternion::from_rotation_translation(r, &p),
            twist,
            acceleration,
        )
    }

    /// The pose at path parameter `s ∈ [0, 1]` (no timing): `x0 (x0* x1)^s`.
    pub fn pose_at(&self, s: f64) -> DualQuaternion {
        self.at(&Progress {
            s,
            s_dot: 0.0,
            s_ddot: 0.0,
        })
        .x
    }

    /// Start pose, as given.
    pub fn start(&self) -> DualQuaternion {
        self.start
    }

    /// End pose: the target, or its negative when that continues the path (same pose).
    pub fn end(&self) -> DualQuaternion {
        self.end
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Length of the straight-line path of the tool point, m.
    pub fn distance(&self) -> f64 {
        self.delta_p.norm()
    }

    /// Rotation angle, the short way, rad.
    pub fn angle(&self) -> f64 {
        self.angle
    }
}

/// `x` is finite and unit, or the error naming waypoint `index`.
pub(crate) fn check_pose(x: &DualQuaternion, index: usize) -> Result<(), MotionError> {
    if !x.is_finite() {
        return Err(MotionError::NonFinitePose { index });
    }
    if !x.is_unit(POSE_UNIT_TOLERANCE) {
        return Err(MotionError::NotUnitPose { index });
    }
    Ok(())
}
