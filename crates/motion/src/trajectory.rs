//! Multi-waypoint trajectories: rest-to-rest [`Segment`]s through every waypoint, in a
//! fixed-capacity array.
//!
//! The desired pose stops at each waypoint (velocity and acceleration zero there), so the
//! whole trajectory is C² and every segment's limits are those of a single move. Blending
//! through waypoints would be faster; stopping is simpler to check and to explain.

use dq::DualQuaternion;

use crate::desired::Desired;
use crate::error::MotionError;
use crate::limits::Limits;
use crate::segment::{Segment, check_pose};

/// A pose to pass through at a given time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// Time, s, on the clock the trajectory is evaluated with (e.g. from the motion's start).
    pub time: f64,
    /// Pose, a unit dual quaternion in the base frame.
    pub pose: DualQuaternion,
}

/// A trajectory through up to `N` waypoints. `Copy`; planning and evaluation allocate
/// nothing (the storage is inline, so keep `N` to what a plan needs: a few kB per 10
/// waypoints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory<const N: usize> {
    /// Segment `k` runs from waypoint `k` to waypoint `k + 1`; only `count - 1` are used.
    segments: [Segment; N],
    /// Waypoint times, s; only `count` are used.
    times: [f64; N],
    /// Number of waypoints, `2..=N`.
    count: usize,
}

impl<const N: usize> Trajectory<N> {
    /// Through `waypoints` at their times (strictly increasing), each segment checked
    /// against `limits`. Waypoint `k`'s pose may be given with either sign.
    ///
    /// # Errors
    /// [`MotionError::WaypointCount`], then per waypoint in order:
    /// [`MotionError::InvalidTime`], [`MotionError::TimesNotIncreasing`], the pose errors,
    /// [`MotionError::HalfTurn`] and [`MotionError::LimitExceeded`], each naming the waypoint.
    pub fn timed(waypoints: &[Waypoint], limits: &Limits) -> Result<Self, MotionError> {
        let first = Self::first(waypoints.len(), waypoints.first().map(|w| &w.pose))?;
        limits.validate()?;
        if !waypoints[0].time.is_finite() {
            return Err(MotionError::InvalidTime {
                index: 0,
                time: waypoints[0].time,
            });
        }
        let mut plan = Self::holding(first, waypoints[0].time, waypoints.len());
        // Each segment starts where the previous one ended (with the sign it ended with).
        let mut from = first;
        for (index, pair) in waypoints.windows(2).enumerate().map(|(k, w)| (k + 1, w)) {
            let (previous, next) = (&pair[0], &pair[1]);
            if !next.time.is_finite() {
                return Err(MotionError::InvalidTime {
                    index,
                    time: next.time,
                });
            }
            if next.time <= previous.time {
                return Err(MotionError::TimesNotIncreasing {
                    index,
                    time: next.time,
                    previous: previous.time,
                });
            }
            let segment =
                Segment::ending_at(&from, &next.pose, next.time - previous.time, limits, index)?;
            from = segment.end();
            plan.push(index, segment, next.time);
        }
        Ok(plan)
    }

    /// Through `poses`, starting at time 0, each segment as short as `limits` allow.
    ///
    /// # Errors
    /// [`MotionError::WaypointCount`], [`MotionError::InvalidLimit`], and per waypoint the
    /// pose errors and [`MotionError::HalfTurn`].
    pub fn from_limits(poses: &[DualQuaternion], limits: &Limits) -> Result<Self, MotionError> {
        let first = Self::first(poses.len(), poses.first())?;
        limits.validate()?;
        let mut plan = Self::holding(first, 0.0, poses.len());
        let mut time = 0.0;
        let mut from = first;
        for (index, pose) in poses.iter().enumerate().skip(1) {
            let mut segment = Segment::geometry(&from, pose, index)?;
            let duration = limits.min_duration(segment.distance(), segment.angle());
            segment = if duration > 0.0 {
                Segment::ending_at(&from, pose, duration, limits, index)?
            } else {
                segment
            };
            time += duration;
            from = segment.end();
            plan.push(index, segment, time);
        }
        Ok(plan)
    }

    /// Checks the count and the first pose.
    fn first(count: usize, pose: Option<&DualQuaternion>) -> Result<DualQuaternion, MotionError> {
        if !(2..=N).contains(&count) {
            return Err(MotionError::WaypointCount { count, capacity: N });
        }
        let pose = pose.copied().unwrap_or(DualQuaternion::ONE);
        check_pose(&pose, 0)?;
        Ok(pose)
    }

    /// Every slot holding `pose` from `time`, with `count` waypoints to fill.
    fn holding(pose: DualQuaternion, time: f64, count: usize) -> Self {
        Self {
            segments: [Segment::hold(pose); N],
            times: [time; N],
            count,
        }
    }

    /// Stores the segment ending at waypoint `index` (at `time`).
    fn push(&mut self, index: usize, segment: Segment, time: f64) {
        self.segments[index - 1] = segment;
        self.times[index] = time;
    }

    /// The desired pose and its derivatives at `t` (s, on the waypoints' clock): the first
    /// waypoint at rest before the start, the last at rest after the end. A binary search
    /// over the waypoint times, no allocation.
    #[inline]
    pub fn evaluate(&self, t: f64) -> Desired {
        let last_segment = self.count - 2;
        let k = self.times[1..self.count]
            .partition_point(|&end| end <= t)
            .min(last_segment);
        self.segments[k].evaluate(t - self.times[k])
    }

    /// Number of waypoints.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Always false: a trajectory has at least two waypoints.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Time of waypoint `index` (s), if there is one.
    pub fn time(&self, index: usize) -> Option<f64> {
        self.times[..self.count].get(index).copied()
    }

    /// The segments in order (segment `k` ends at waypoint `k + 1`).
    pub fn segments(&self) -> &[Segment] {
        &self.segments[..self.count - 1]
    }

    /// Time of the first waypoint, s.
    pub fn start_time(&self) -> f64 {
        self.times[0]
    }

    /// Time of the last waypoint, s.
    pub fn end_time(&self) -> f64 {
        self.times[self.count - 1]
    }
}
