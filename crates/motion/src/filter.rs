//! The streamed-reference filter: from the newest streamed pose (arriving at, say, 30 Hz) to a
//! smooth desired pose at the cycle rate, within the speed and acceleration limits.
//!
//! Each channel (the tool point's translation, and the rotation as a rotation vector in the
//! base frame) follows its target as a critically damped second-order system,
//! `a = ωₙ² e - 2 ωₙ v`, with `e` the error to the target: `p_t - p` for translation and
//! `2 vec3(log(r_t r*))` (the short way) for rotation. Every step the acceleration is
//! clamped to the acceleration limit (by norm), the new velocity `v + a dt` to the speed
//! limit, and the pose is moved with it (semi-implicit Euler: `p += v dt`,
//! `r = exp(ω dt / 2) r`, as in `control`'s outer loop). Clamping the velocity is a
//! projection onto a ball that contains the old velocity, so it never increases the
//! acceleration actually applied: both limits hold at every step, whatever the stream does.
//!
//! [`StreamFilter::stop`] replaces the target by a brake: each channel decelerates along its
//! velocity at the acceleration limit (the last step takes exactly what is left) and then
//! holds. The acceleration may step (when a sample arrives, at a stop); the velocity and
//! pose are continuous.

use dq::{DualQuaternion, Quaternion, Vector3};

use crate::desired::{Desired, Twist};
use crate::error::MotionError;
use crate::limits::Limits;
use crate::segment::check_pose;

/// Default natural frequency `ωₙ` of the follower, rad/s: a time constant of 0.2 s, the one
/// franka_ros's example controllers filter their targets with.
pub const DEFAULT_NATURAL_FREQUENCY: f64 = 5.0;

/// What the filter does with its state each step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FilterMode {
    /// Following the newest target.
    Following,
    /// Braking to rest (and then holding) after [`StreamFilter::stop`].
    Stopping,
}

/// The filter state: the desired pose it emits, its twist, the newest target. `Copy`;
/// [`step`](Self::step) allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamFilter {
    limits: Limits,
    natural_frequency: f64,
    /// Current desired pose, rotation part (kept unit and continuous in sign).
    r: Quaternion,
    /// Current desired pose, translation, m, base frame.
    p: Vector3,
    /// Last output.
    desired: Desired,
    /// Newest target, on the same side as `r`; moved on by `target_twist` every step.
    target: DualQuaternion,
    /// The target's own twist (base frame), a feed-forward; zero for a target at rest.
    target_twist: Twist,
    mode: FilterMode,
}

impl StreamFilter {
    /// At rest at `x` (unit, base frame), with `x` as its target.
    ///
    /// # Errors
    /// [`MotionError::InvalidLimit`], [`MotionError::InvalidParameter`] for a natural
    /// frequency (rad/s) that is not finite and positive, and the pose errors (waypoint 0).
    pub fn at_rest(
        x: &DualQuaternion,
        limits: &Limits,
        natural_frequency: f64,
    ) -> Result<Self, MotionError> {
        limits.validate()?;
        if !(natural_frequency.is_finite() && natural_frequency > 0.0) {
            return Err(MotionError::InvalidParameter {
                what: "natural frequency (rad/s)",
                value: natural_frequency,
            });
        }
        check_pose(x, 0)?;
        Ok(Self {
            limits: *limits,
            natural_frequency,
            r: x.p,
            p: x.translation(),
            desired: Desired::at_rest(*x),
            target: *x,
            target_twist: Twist::zero(),
            mode: FilterMode::Following,
        })
    }

    /// Taking over a desired pose that is moving (`desired`, e.g. a trajectory's at the
    /// moment it is stopped): the filter starts at its pose and twist, with its pose as the
    /// target; call [`stop`](Self::stop) to brake it, [`set_target`](Self::set_target) to
    /// follow.
    ///
    /// # Errors
    /// As [`at_rest`](Self::at_rest).
    pub fn from_desired(
        desired: &Desired,
        limits: &Limits,
        natural_frequency: f64,
    ) -> Result<Self, MotionError> {
        let mut filter = Self::at_rest(&desired.x, limits, natural_frequency)?;
        filter.desired = Desired::moving(desired.x, desired.twist, Twist::zero());
        Ok(filter)
    }

    /// The newest streamed pose (unit, base frame) becomes the target; after a
    /// [`stop`](Self::stop) this resumes following.
    ///
    /// # Errors
    /// The pose errors (waypoint 0); the filter is unchanged then.
    pub fn set_target(&mut self, target: &DualQuaternion) -> Result<(), MotionError> {
        self.set_target_moving(target, &Twist::zero())
    }

    /// As [`set_target`](Self::set_target), for a target that moves with `twist` (base
    /// frame, rad/s and m/s): the follower feeds the twist forward, `a = ωₙ² e + 2 ωₙ
    /// (v_t - v)`, and moves the target on with it every step until the next sample, so a
    /// stream with its twist is followed without the lag of the filter.
    ///
    /// # Errors
    /// The pose errors (waypoint 0), [`MotionError::InvalidParameter`] for a non-finite
    /// twist; the filter is unchanged then.
    pub fn set_target_moving(
        &mut self,
        target: &DualQuaternion,
        twist: &Twist,
    ) -> Result<(), MotionError> {
        check_pose(target, 0)?;
        if !(twist.angular.iter().chain(twist.linear.iter())).all(|v| v.is_finite()) {
            return Err(MotionError::InvalidParameter {
                what: "target twist",
                value: f64::NAN,
            });
        }
        self.target = if self.r.dot(&target.p) < 0.0 {
            -*target
        } else {
            *target
        };
        self.target_twist = *twist;
        self.mode = FilterMode::Following;
        Ok(())
    }

    /// Brake to rest within the acceleration limits, then hold there until the next
    /// [`set_target`](Self::set_target).
    pub fn stop(&mut self) {
        self.mode = FilterMode::Stopping;
    }

    /// Advances by `dt` seconds and returns the new desired pose with its twist and the
    /// acceleration applied over the step.
    ///
    /// # Errors
    /// [`MotionError::InvalidParameter`] for a `dt` that is not finite and positive; the
    /// filter is unchanged then.
    #[inline]
    pub fn step(&mut self, dt: f64) -> Result<Desired, MotionError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(MotionError::InvalidParameter {
                what: "filter step (s)",
                value: dt,
            });
        }
        let l = self.limits;
        let (v, w) = (self.desired.twist.linear, self.desired.twist.angular);
        let (v_next, w_next) = match self.mode {
            FilterMode::Following => {
                self.advance_target(dt);
                let e_lin = self.target.translation() - self.p;
                let rotation_to_target = self.target.p * self.r.conj();
                let short = if rotation_to_target.w < 0.0 {
                    -rotation_to_target
                } else {
                    rotation_to_target
                };
                let e_rot = short.log().vec3() * 2.0;
                let tw = self.target_twist;
                let a_lin = self.follow(&e_lin, &(v - tw.linear), l.translation_acceleration);
                let a_rot = self.follow(&e_rot, &(w - tw.angular), l.rotation_acceleration);
                (
                    clamp_norm(v + a_lin * dt, l.translation_speed),
                    clamp_norm(w + a_rot * dt, l.rotation_speed),
                )
            }
            FilterMode::Stopping => (
                braked(&v, l.translation_acceleration, dt),
                braked(&w, l.rotation_acceleration, dt),
            ),
        };
        self.p += v_next * dt;
        let r = Quaternion::pure(&(w_next * (0.5 * dt))).exp() * self.r;
        self.r = r.scale(1.0 / r.norm());
        let twist = Twist {
            angular: w_next,
            linear: v_next,
        };
        let acceleration = Twist {
            angular: (w_next - w) / dt,
            linear: (v_next - v) / dt,
        };
        self.desired = Desired::moving(
            DualQuaternion::from_rotation_translation(self.r, &self.p),
            twist,
            acceleration,
        );
        Ok(self.desired)
    }

    /// Moves the target on by its twist over `dt` (nothing for a target at rest, so a
    /// target without a twist stays bit for bit where it was set).
    #[inline]
    fn advance_target(&mut self, dt: f64) {
        let tw = self.target_twist;
        if tw == Twist::zero() {
            return;
        }
        let p = self.target.translation() + tw.linear * dt;
        let r = Quaternion::pure(&(tw.angular * (0.5 * dt))).exp() * self.target.p;
        let r = r.scale(1.0 / r.norm());
        self.target = DualQuaternion::from_rotation_translation(r, &p);
    }

    /// The critically damped acceleration toward error `e` at velocity `v`, clamped to
    /// `a_max` by norm.
    #[inline]
    fn follow(&self, e: &Vector3, v: &Vector3, a_max: f64) -> Vector3 {
        let wn = self.natural_frequency;
        clamp_norm(e * (wn * wn) - v * (2.0 * wn), a_max)
    }

    /// The last output (the desired pose now).
    pub fn desired(&self) -> &Desired {
        &self.desired
    }

    /// The target being followed.
    pub fn target(&self) -> DualQuaternion {
        self.target
    }

    /// The twist of the target (zero unless set with [`set_target_moving`](Self::set_target_moving)).
    pub fn target_twist(&self) -> Twist {
        self.target_twist
    }

    /// Following or stopping.
    pub fn mode(&self) -> FilterMode {
        self.mode
    }

    /// True when both velocities are exactly zero.
    pub fn is_at_rest(&self) -> bool {
        self.desired.twist.linear == Vector3::zeros()
            && self.desired.twist.angular == Vector3::zeros()
    }

    /// The limits enforced.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
}

/// Velocity `v` after one step of braking at `a_max`: exactly zero when less than
/// `a_max dt` is left.
#[inline]
fn braked(v: &Vector3, a_max: f64, dt: f64) -> Vector3 {
    let speed = v.norm();
    if speed <= a_max * dt {
        Vector3::zeros()
    } else {
        v * (1.0 - a_max * dt / speed)
    }
}

/// `v` scaled down to norm `max` when longer.
#[inline]
fn clamp_norm(v: Vector3, max: f64) -> Vector3 {
    let n = v.norm();
    if n > max { v * (max / n) } else { v }
}
