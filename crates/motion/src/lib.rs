//! Motion generation for the desired pose `x_d` of the admittance controller: moves between
//! two poses, multi-waypoint trajectories and a filter for streamed references, all within
//! translation and rotation speed and acceleration limits.
//!
//! # What the controller gets
//!
//! Every generator returns a [`Desired`]: the unit dual quaternion `x_d` (base frame) with
//! its time derivatives `ẋ_d`, `ẍ_d` as dual quaternions (the form `control`'s inner-loop
//! reference takes for `x_r`, `ẋ_r`, `ẍ_r`), and the same motion as a twist `[ω; ṗ]` and its
//! derivative in the base frame (`ω = vec3(2 ṙ r*)`, `ṗ` the tool point's velocity: the
//! convention of `control`'s `ζ` and of `dq`'s `E`). The derivatives are analytic, never
//! finite differences.
//!
//! # Paths and time law
//!
//! A [`Segment`] goes from `x0` to `x1` along `x0 (x0* x1)^s`, which with DQ Robotics' log is
//! a straight line for the tool point and a SLERP for the rotation (not a screw motion). The
//! target's sign is chosen so the rotation takes the short way; a rotation too close to a half
//! turn is refused. `s(t)` is the quintic (minimum-jerk) law, rest to rest, whose peak speed
//! and acceleration are `1.875 L / T` and `5.7735 L / T²` ([`PEAK_VELOCITY`],
//! [`PEAK_ACCELERATION`]); [`Limits`] turns them into the shortest duration and into the
//! check of a requested one. A [`Trajectory`] chains segments and stops at every waypoint.
//! The [`StreamFilter`] follows the newest streamed pose with a critically damped second
//! order, clamped to the limits at every step, and brakes to rest on [`StreamFilter::stop`].
//!
//! # Real-time contract
//!
//! Pure: no I/O, clock, threads or heap. Every state is `Copy` and fixed-size;
//! [`Segment::evaluate`], [`Trajectory::evaluate`] and [`StreamFilter::step`] allocate nothing
//! (`tests/no_alloc.rs`) and never panic. Errors are one small `Copy` enum, [`MotionError`].
//! Time is always an argument (s), from whatever clock the caller runs on.

mod desired;
mod error;
mod filter;
mod generator;
mod limits;
mod segment;
mod time_law;
mod trajectory;

pub use desired::{Desired, Twist};
pub use error::{Limit, MotionError};
pub use filter::{DEFAULT_NATURAL_FREQUENCY, FilterMode, StreamFilter};
pub use generator::{
    Activity, Change, Generator, GeneratorSettings, MAX_PLAN_WAYPOINTS, MotionStatus, Refusal,
    Source,
};
pub use limits::Limits;
pub use segment::{MAX_SEGMENT_ANGLE, POSE_UNIT_TOLERANCE, Segment};
pub use time_law::{PEAK_ACCELERATION, PEAK_VELOCITY, Progress};
pub use trajectory::{Trajectory, Waypoint};
