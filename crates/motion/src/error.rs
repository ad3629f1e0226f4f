//! The crate's error type: small and `Copy`, so planning and stepping can fail on the
//! real-time path without allocating.

use core::fmt;

/// One of the four motion limits of [`Limits`](crate::Limits).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// Translation speed of the tool point, m/s.
    TranslationSpeed,
    /// Rotation speed, rad/s.
    RotationSpeed,
    /// Translation acceleration, m/s².
    TranslationAcceleration,
    /// Rotation acceleration, rad/s².
    RotationAcceleration,
}

impl Limit {
    /// The SI unit of the limit's values.
    pub fn unit(self) -> &'static str {
        match self {
            Self::TranslationSpeed => "m/s",
            Self::RotationSpeed => "rad/s",
            Self::TranslationAcceleration => "m/s²",
            Self::RotationAcceleration => "rad/s²",
        }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::TranslationSpeed => "translation speed",
            Self::RotationSpeed => "rotation speed",
            Self::TranslationAcceleration => "translation acceleration",
            Self::RotationAcceleration => "rotation acceleration",
        })
    }
}

/// Why a motion could not be planned, or a filter step not taken.
///
/// Waypoint indices count from 0 in the order given; for a single move the start is
/// waypoint 0 and the target waypoint 1. A segment is named by the waypoint it ends at.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A pose has a NaN or infinite coefficient.
    #[error("waypoint {index}: the pose has a non-finite coefficient")]
    NonFinitePose {
        /// Waypoint index.
        index: usize,
    },
    /// A pose is not a unit dual quaternion within [`POSE_UNIT_TOLERANCE`](crate::POSE_UNIT_TOLERANCE).
    #[error("waypoint {index}: the pose is not a unit dual quaternion")]
    NotUnitPose {
        /// Waypoint index.
        index: usize,
    },
    /// The rotation to this waypoint is (nearly) a half turn, whose direction is ambiguous
    /// (`q` and `-q` would turn opposite ways).
    #[error(
        "waypoint {index}: the rotation from the previous pose is {angle} rad, too close to a half turn to have a direction (at most {max} rad); add a waypoint"
    )]
    HalfTurn {
        /// Waypoint index.
        index: usize,
        /// Rotation angle the short way, rad.
        angle: f64,
        /// Largest accepted angle, rad.
        max: f64,
    },
    /// Waypoint times are not strictly increasing.
    #[error("waypoint {index}: time {time} s is not after the previous waypoint's {previous} s")]
    TimesNotIncreasing {
        /// Waypoint index.
        index: usize,
        /// Its time, s.
        time: f64,
        /// The previous waypoint's time, s.
        previous: f64,
    },
    /// A time or duration is not finite, or a duration is negative or zero where a motion
    /// has to happen.
    #[error("waypoint {index}: the time {time} s is not usable (not finite, or not positive)")]
    InvalidTime {
        /// Waypoint index.
        index: usize,
        /// The time or duration given, s.
        time: f64,
    },
    /// The requested timing would make the segment ending at `index` exceed a limit.
    #[error(
        "waypoint {index}: the peak {limit} would be {value:.6} {unit}, over the limit of {max} {unit}",
        unit = limit.unit()
    )]
    LimitExceeded {
        /// Waypoint the segment ends at.
        index: usize,
        /// The limit exceeded.
        limit: Limit,
        /// Peak value the motion would reach, in the limit's unit.
        value: f64,
        /// The limit, in its unit.
        max: f64,
    },
    /// A limit is not finite and positive.
    #[error("the {limit} limit {value} {unit} is not finite and positive", unit = limit.unit())]
    InvalidLimit {
        /// Which limit.
        limit: Limit,
        /// Its value.
        value: f64,
    },
    /// Fewer than two waypoints, or more than the trajectory's capacity.
    #[error("{count} waypoints given; a trajectory takes 2 to {capacity}")]
    WaypointCount {
        /// Number given.
        count: usize,
        /// Largest number accepted.
        capacity: usize,
    },
    /// A filter parameter (natural frequency, s⁻¹) or step (s) is not finite and positive.
    #[error("the {what} {value} is not finite and positive")]
    InvalidParameter {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f64,
    },
}
