//! Bringing the joint command to a hold: each joint's velocity ramps to zero at a fixed
//! deceleration while the position integrates it (no step in position or velocity).

/// A decelerating joint trajectory. `Copy`, no heap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hold {
    q: [f64; 7],
    qdot: [f64; 7],
    deceleration: f64,
}

impl Hold {
    /// Starts at the last command `q` (rad) and its velocity `qdot` (rad/s); `deceleration`
    /// (rad/s², > 0; a non-finite or non-positive value stops at once).
    pub fn start(q: [f64; 7], qdot: [f64; 7], deceleration: f64) -> Self {
        let finite = qdot.iter().all(|v| v.is_finite());
        Self {
            q,
            qdot: if finite { qdot } else { [0.0; 7] },
            deceleration,
        }
    }

    /// Advances by `dt` (s) and returns the next joint command (rad).
    pub fn step(&mut self, dt: f64) -> [f64; 7] {
        let usable = self.deceleration.is_finite() && self.deceleration > 0.0;
        let dv = if usable && dt.is_finite() && dt > 0.0 {
            self.deceleration * dt
        } else {
            f64::INFINITY
        };
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        for (q, v) in self.q.iter_mut().zip(self.qdot.iter_mut()) {
            let next = if v.abs() <= dv {
                0.0
            } else {
                *v - dv * v.signum()
            };
            // Trapezoid: the position follows the ramp exactly.
            *q += 0.5 * (*v + next) * dt;
            *v = next;
        }
        self.q
    }

    /// Current command, rad.
    pub fn q(&self) -> [f64; 7] {
        self.q
    }

    /// Current velocity, rad/s.
    pub fn qdot(&self) -> [f64; 7] {
        self.qdot
    }

    /// Every joint has stopped.
    pub fn is_still(&self) -> bool {
        self.qdot.iter().all(|v| *v == 0.0)
    }
}
