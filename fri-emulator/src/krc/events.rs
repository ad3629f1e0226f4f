//! What the KRC reports: rule violations (each one an error on the real KRC's pendant) and
//! state changes, queued in a fixed-size buffer that the I/O layer drains every cycle.

use core::fmt;

use fri::{FriQuality, FriState};

/// A rule of the real KRC (mirroring, frozen flags, valid frames, limits, timing) that an
/// answer (or its absence) broke.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Violation {
    /// Outside command mode, `jntPos` differs from `cmdJntPos + cmdJntPosFriOffset` by more
    /// than the tolerance ("FRI interpolation error"). Refuses friStart.
    MirrorMismatch {
        /// Largest difference, rad.
        error_rad: f64,
    },
    /// `cmdFlags` differ from those in force when command mode began.
    FlagsChanged {
        /// Flags at friStart.
        active: u32,
        /// Flags received.
        received: u32,
    },
    /// Flags the emulated KRC does not execute (velocity, undefined or Cartesian bits).
    UnsupportedFlags {
        /// The offending bits.
        bits: u32,
    },
    /// Command mode needs `FRI_CMD_JNTPOS` with the joint strategies.
    MissingJointPosition,
    /// `jntPos[joint]` is NaN or infinite.
    NonFinite {
        /// Joint index 0..6.
        joint: usize,
    },
    /// `jntPos[joint]` beyond its position limit.
    PositionLimit {
        /// Joint index.
        joint: usize,
        /// Commanded value, rad.
        value: f64,
    },
    /// The step from the previous command exceeds the joint's velocity limit.
    VelocityLimit {
        /// Joint index.
        joint: usize,
        /// Implied velocity, rad/s.
        velocity: f64,
        /// Limit, rad/s.
        limit: f64,
    },
    /// CARTPOS set with a `cartPos` that is not a rigid frame ("cmd.cartPos not properly
    /// initialized").
    CartPosInvalid,
    /// More consecutive missing answers in command mode than can be bridged.
    AnswersStopped {
        /// Consecutive misses.
        misses: u32,
    },
    /// Quality fell to UNACCEPTABLE in command mode.
    QualityUnacceptable,
    /// friStart at a quality that does not allow commanding.
    StartAtUnacceptableQuality,
    /// friStart before any answer was received.
    NoAnswerYet,
}

impl Violation {
    /// Stable short name for counters and the report.
    pub fn kind(&self) -> &'static str {
        match self {
            Self::MirrorMismatch { .. } => "mirror_mismatch",
            Self::FlagsChanged { .. } => "flags_changed",
            Self::UnsupportedFlags { .. } => "unsupported_flags",
            Self::MissingJointPosition => "missing_joint_position",
            Self::NonFinite { .. } => "non_finite",
            Self::PositionLimit { .. } => "position_limit",
            Self::VelocityLimit { .. } => "velocity_limit",
            Self::CartPosInvalid => "cart_pos_invalid",
            Self::AnswersStopped { .. } => "answers_stopped",
            Self::QualityUnacceptable => "quality_unacceptable",
            Self::StartAtUnacceptableQuality => "start_at_unacceptable_quality",
            Self::NoAnswerYet => "no_answer_yet",
        }
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names = kinematics::JOINT_NAMES;
        match *self {
            Self::MirrorMismatch { error_rad } => write!(
                f,
                "FRI interpolation error: jntPos does not mirror cmdJntPos + cmdJntPosFriOffset ({error_rad:.3e} rad)"
            ),
            Self::FlagsChanged { active, received } => {
                write!(
                    f,
                    "cmdFlags changed during cmd mode (0x{active:04x} -> 0x{received:04x})"
                )
            }
            Self::UnsupportedFlags { bits } => write!(f, "cmdFlags 0x{bits:04x} not supported"),
            Self::MissingJointPosition => f.write_str("cmdFlags lack FRI_CMD_JNTPOS"),
            Self::NonFinite { joint } => write!(f, "jntPos[{}] is not finite", names[joint.min(6)]),
            Self::PositionLimit { joint, value } => {
                write!(
                    f,
                    "joint {} position limit: {:.4} rad commanded",
                    names[joint.min(6)],
                    value
                )
            }
            Self::VelocityLimit {
                joint,
                velocity,
                limit,
            } => write!(
                f,
                "joint {} velocity limit: {:.3} rad/s commanded, limit {:.3} rad/s",
                names[joint.min(6)],
                velocity,
                limit
            ),
            Self::CartPosInvalid => f.write_str("cmd.cartPos not properly initialized"),
            Self::AnswersStopped { misses } => write!(f, "{misses} consecutive answers missing"),
            Self::QualityUnacceptable => {
                f.write_str("communication quality UNACCEPTABLE in command mode")
            }
            Self::StartAtUnacceptableQuality => {
                f.write_str("friStart refused: quality UNACCEPTABLE")
            }
            Self::NoAnswerYet => f.write_str("friStart refused: no answer received yet"),
        }
    }
}

/// One reported event; `time_s` is KRC time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KrcEvent {
    /// `intf.state` changed.
    StateChanged {
        /// KRC time, s.
        time_s: f64,
        /// Before.
        from: FriState,
        /// After.
        to: FriState,
        /// Quality at the change.
        quality: FriQuality,
    },
    /// A violation; `fallback` when it ended command mode, `refused_start` when it stopped a
    /// friStart.
    Violation {
        /// KRC time, s.
        time_s: f64,
        /// What.
        violation: Violation,
        /// Command mode ended because of it.
        fallback: bool,
        /// friStart was refused because of it.
        refused_start: bool,
    },
    /// friClose: the KRL program ended.
    Closed {
        /// KRC time, s.
        time_s: f64,
    },
}

/// Capacity of the event queue (a cycle produces at most a handful).
pub const EVENT_CAPACITY: usize = 16;

/// Fixed-size FIFO; when full the oldest event is dropped and counted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventQueue {
    items: [Option<KrcEvent>; EVENT_CAPACITY],
    head: usize,
    len: usize,
    dropped: u64,
}

impl Default for EventQueue {
    fn default() -> Self {
        Self {
            items: [None; EVENT_CAPACITY],
            head: 0,
            len: 0,
            dropped: 0,
        }
    }
}

impl EventQueue {
    /// Appends.
    pub fn push(&mut self, event: KrcEvent) {
        if self.len == EVENT_CAPACITY {
            self.head = (self.head + 1) % EVENT_CAPACITY;
            self.len -= 1;
            self.dropped += 1;
        }
        self.items[(self.head + self.len) % EVENT_CAPACITY] = Some(event);
        self.len += 1;
    }

    /// Takes the oldest.
    pub fn pop(&mut self) -> Option<KrcEvent> {
        if self.len == 0 {
            return None;
        }
        let e = self.items[self.head].take();
        self.head = (self.head + 1) % EVENT_CAPACITY;
        self.len -= 1;
        e
    }

    /// Events lost to overflow.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn queue_is_fifo_and_drops_oldest() {
        let mut q = EventQueue::default();
        for k in 0..(EVENT_CAPACITY + 3) {
            q.push(KrcEvent::Closed { time_s: k as f64 });
        }
        assert_eq!(q.dropped(), 3);
        assert_eq!(q.pop(), Some(KrcEvent::Closed { time_s: 3.0 }));
        let mut n = 1;
        while q.pop().is_some() {
            n += 1;
        }
        assert_eq!(n, EVENT_CAPACITY);
    }

    #[test]
    fn messages_name_the_joint() {
        let v = Violation::VelocityLimit {
            joint: 2,
            velocity: 5.0,
            limit: 2.79,
        };
        assert!(v.to_string().contains("E1"));
        assert_eq!(v.kind(), "velocity_limit");
    }
}
