//! When the command answering a measurement was computed, as a simulated loop sees it: from
//! that measurement (`on_arrival`), or one cycle earlier (`ahead`, the daemon's
//! `realtime.answer = "ahead"`: the command for measurement k is computed right after the
//! answer to k-1 has gone, from measurement k-1 and its wrench).

use crate::controller::ControlInput;

/// Which measurement the command answering measurement k is computed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum AnswerTiming {
    /// Measurement k.
    #[default]
    OnArrival,
    /// Measurement k-1 (the first cycle has none before it and is answered on arrival, as
    /// the daemon answers its first command-mode cycle).
    Ahead,
}

/// The controller's inputs delayed as [`AnswerTiming`] says. `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnswerDelay {
    timing: AnswerTiming,
    previous: Option<ControlInput>,
}

impl AnswerDelay {
    /// Nothing seen yet.
    pub const fn new(timing: AnswerTiming) -> Self {
        Self {
            timing,
            previous: None,
        }
    }

    /// The input the controller steps from in the cycle whose measurement is `now`: `now`
    /// itself on arrival; ahead, the one of the cycle before (the first cycle: `now`).
    pub fn input(&mut self, now: ControlInput) -> ControlInput {
        match self.timing {
            AnswerTiming::OnArrival => now,
            AnswerTiming::Ahead => self.previous.replace(now).unwrap_or(now),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Wrench;

    fn at(q0: f64) -> ControlInput {
        let mut q = [0.0; 7];
        q[0] = q0;
        ControlInput {
            q_measured: q,
            wrench_base: Wrench::ZERO,
            dt: 0.005,
        }
    }

    #[test]
    fn ahead_steps_from_the_cycle_before_and_the_first_twice() {
        let mut ahead = AnswerDelay::new(AnswerTiming::Ahead);
        let seen: Vec<f64> = (0..4)
            .map(|k| ahead.input(at(f64::from(k))).q_measured[0])
            .collect();
        assert_eq!(seen, [0.0, 0.0, 1.0, 2.0]);
        let mut now = AnswerDelay::new(AnswerTiming::OnArrival);
        let seen: Vec<f64> = (0..4)
            .map(|k| now.input(at(f64::from(k))).q_measured[0])
            .collect();
        assert_eq!(seen, [0.0, 1.0, 2.0, 3.0]);
    }
}
