//! Scripted external wrenches.

use crate::wrench::Wrench;

/// A wrench as a function of time (base frame). For anything else, [`super::ClosedLoop`]
/// takes a closure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WrenchProfile {
    /// Free motion.
    Zero,
    /// The same wrench at all times.
    Constant(Wrench),
    /// `wrench` for `start ≤ t < end` (s), zero otherwise (a push and release).
    Window {
        /// Start (s).
        start: f64,
        /// End (s).
        end: f64,
        /// Wrench while active.
        wrench: Wrench,
    },
}

impl WrenchProfile {
    /// The wrench at time `t` (s).
    pub fn at(&self, t: f64) -> Wrench {
        match *self {
            Self::Zero => Wrench::ZERO,
            Self::Constant(w) => w,
            Self::Window { start, end, wrench } => {
                if t >= start && t < end {
                    wrench
                } else {
                    Wrench::ZERO
                }
            }
        }
    }
}
