//! Speed and acceleration limits of the desired pose, and the durations they allow.

use crate::error::{Limit, MotionError};
use crate::time_law::{PEAK_ACCELERATION, PEAK_VELOCITY};

/// Relative slack of the limit checks, so that a duration computed by
/// [`Limits::min_duration`] passes [`Limits::check`] despite rounding.
const CHECK_SLACK: f64 = 1e-9;

/// Limits on the motion of the desired pose `x_d`, all in SI units.
///
/// Translation is the tool point's path in the base frame; rotation is the angle turned
/// (the norm of the angular velocity). The defaults are conservative for an arm working next
/// to people.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest translation speed, m/s.
    pub translation_speed: f64,
    /// Largest rotation speed, rad/s.
    pub rotation_speed: f64,
    /// Largest translation acceleration, m/s².
    pub translation_acceleration: f64,
    /// Largest rotation acceleration, rad/s².
    pub rotation_acceleration: f64,
}

impl Default for Limits {
    /// 0.1 m/s, 0.5 rad/s, 0.25 m/s², 1 rad/s².
    fn default() -> Self {
        Self {
            translation_speed: 0.1,
            rotation_speed: 0.5,
            translation_acceleration: 0.25,
            rotation_acceleration: 1.0,
        }
    }
}

impl Limits {
    /// The limits as `(which, value)` pairs.
    fn all(&self) -> [(Limit, f64); 4] {
        [
            (Limit::TranslationSpeed, self.translation_speed),
            (Limit::RotationSpeed, self.rotation_speed),
            (
                Limit::TranslationAcceleration,
                self.translation_acceleration,
            ),
            (Limit::RotationAcceleration, self.rotation_acceleration),
        ]
    }

    /// Checks that every limit is finite and positive.
    ///
    /// # Errors
    /// [`MotionError::InvalidLimit`] naming the first bad limit.
    pub fn validate(&self) -> Result<(), MotionError> {
        for (limit, value) in self.all() {
            if !(value.is_finite() && value > 0.0) {
                return Err(MotionError::InvalidLimit { limit, value });
            }
        }
        Ok(())
    }

    /// The shortest duration (s) of a rest-to-rest quintic move of `distance` (m) and
    /// `angle` (rad) that keeps both channels within their speed and acceleration limits:
    /// `max(1.875 L / v, √(5.7735 L / a), 1.875 φ / ω, √(5.7735 φ / α))`. Zero for a move
    /// of zero length. The limits are assumed valid ([`validate`](Self::validate)).
    pub fn min_duration(&self, distance: f64, angle: f64) -> f64 {
        let speed = |len: f64, v: f64| PEAK_VELOCITY * len / v;
        let accel = |len: f64, a: f64| (PEAK_ACCELERATION * len / a).sqrt();
        speed(distance, self.translation_speed)
            .max(accel(distance, self.translation_acceleration))
            .max(speed(angle, self.rotation_speed))
            .max(accel(angle, self.rotation_acceleration))
    }

    /// Checks a rest-to-rest quintic move of `distance` (m) and `angle` (rad) in `duration`
    /// (s, positive) against the limits; `index` names the waypoint it ends at in the error.
    ///
    /// # Errors
    /// [`MotionError::LimitExceeded`] with the first limit exceeded (speeds before
    /// accelerations, translation before rotation) and the peak value the move would reach.
    pub fn check(
        &self,
        distance: f64,
        angle: f64,
        duration: f64,
        index: usize,
    ) -> Result<(), MotionError> {
        let v = PEAK_VELOCITY / duration;
        let a = PEAK_ACCELERATION / (duration * duration);
        let peaks = [
            (
                Limit::TranslationSpeed,
                v * distance,
                self.translation_speed,
            ),
            (Limit::RotationSpeed, v * angle, self.rotation_speed),
            (
                Limit::TranslationAcceleration,
                a * distance,
                self.translation_acceleration,
            ),
            (
                Limit::RotationAcceleration,
                a * angle,
                self.rotation_acceleration,
            ),
        ];
        for (limit, value, max) in peaks {
            if value > max * (1.0 + CHECK_SLACK) {
                return Err(MotionError::LimitExceeded {
                    index,
                    limit,
                    value,
                    max,
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_50_mm_move_in_2_s_is_accepted_with_the_defaults() {
        let limits = Limits::default();
        limits.validate().expect("defaults are valid");
        limits.check(0.05, 0.0, 2.0, 1).expect("accepted");
        assert!(limits.min_duration(0.05, 0.0) <= 2.0);
    }

    #[test]
    fn the_minimum_duration_passes_the_check_and_anything_shorter_fails() {
        let limits = Limits::default();
        for (d, phi) in [
            (0.05, 0.0),
            (0.3, 0.1),
            (0.001, 1.5),
            (0.0, 0.2),
            (1.0, 3.0),
        ] {
            let t = limits.min_duration(d, phi);
            limits.check(d, phi, t, 1).expect("the minimum is allowed");
            assert!(limits.check(d, phi, t * 0.999, 1).is_err(), "{d} {phi}");
        }
    }

    #[test]
    fn a_refusal_names_the_limit_and_the_number() {
        // 0.5 m in 2 s: peak speed 1.875 * 0.5 / 2 = 0.46875 m/s.
        let err = Limits::default().check(0.5, 0.0, 2.0, 3).unwrap_err();
        assert_eq!(
            err,
            MotionError::LimitExceeded {
                index: 3,
                limit: Limit::TranslationSpeed,
                value: 0.46875,
                max: 0.1
            }
        );
        assert_eq!(
            err.to_string(),
            "waypoint 3: the peak translation speed would be 0.468750 m/s, over the limit of 0.1 m/s"
        );
        // 1 rad in 0.5 s: peak rotation acceleration 5.7735 * 1 / 0.25 = 23.09 rad/s²,
        // but its speed 3.75 rad/s is named first.
        let err = Limits::default().check(0.0, 1.0, 0.5, 1).unwrap_err();
        assert!(matches!(
            err,
            MotionError::LimitExceeded {
                limit: Limit::RotationSpeed,
                ..
            }
        ));
        // Slow but short: only the acceleration is over (0.01 m in 0.1 s: 5.77 m/s²).
        let err = Limits {
            translation_speed: 1.0,
            ..Limits::default()
        }
        .check(0.01, 0.0, 0.1, 1)
        .unwrap_err();
        assert!(
            err.to_string().contains("translation acceleration"),
            "{err}"
        );
        assert!(err.to_string().contains("m/s²"), "{err}");
    }

    #[test]
    fn invalid_limits_are_named() {
        let bad = Limits {
            rotation_acceleration: 0.0,
            ..Limits::default()
        };
        assert_eq!(
            bad.validate(),
            Err(MotionError::InvalidLimit {
                limit: Limit::RotationAcceleration,
                value: 0.0
            })
        );
        let nan = Limits {
            translation_speed: f64::NAN,
            ..Limits::default()
        };
        assert!(nan.validate().is_err());
    }
}
