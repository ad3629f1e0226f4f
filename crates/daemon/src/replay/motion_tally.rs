//! What moved the desired pose in a session, for the summary.

/// What moved the desired pose in a session.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MotionTally {
    /// Moves sent.
    pub moves: u64,
    /// Trajectories sent.
    pub trajectories: u64,
    /// Their waypoints.
    pub waypoints: u64,
    /// Stops.
    pub stops: u64,
    /// Streamed samples applied (taken or refused by the RT thread).
    pub samples: u64,
    /// Plans that reached their last waypoint.
    pub finished: u64,
    /// Plans refused by the RT thread.
    pub refused: u64,
    /// Motions a fault ended.
    pub faulted: u64,
}

impl MotionTally {
    pub(super) fn input(&mut self, m: &telemetry::MotionInput) {
        use telemetry::MotionInputKind as K;
        match m.kind {
            K::Waypoint => {
                self.waypoints += 1;
                if m.index == 0 {
                    match m.source {
                        1 => self.moves += 1,
                        _ => self.trajectories += 1,
                    }
                }
            }
            K::Stop => self.stops += 1,
            K::StreamSample => self.samples += 1,
        }
    }

    pub(super) fn change(&mut self, change: u8) {
        use telemetry::motion_change as c;
        match change {
            c::FINISHED => self.finished += 1,
            c::REFUSED => self.refused += 1,
            c::FAULTED => self.faulted += 1,
            _ => {}
        }
    }

    /// True when nothing moved the desired pose.
    pub fn is_empty(&self) -> bool {
        self.moves + self.trajectories + self.stops + self.samples == 0
    }
}
