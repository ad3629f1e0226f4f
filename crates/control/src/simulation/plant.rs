//! The LWR4+ as a joint-position-controlled plant.

use dq::Vector7;

/// How the joints follow the position command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ServoModel {
    /// `q = q_cmd` at the next sample (the paper's perfect inner tracking of joint commands).
    Ideal,
    /// First-order lag per joint with time constant `time_constant` (s), integrated exactly
    /// over each sample: `q += (1 - e^(-dt/τ)) (q_cmd - q)`.
    FirstOrderLag {
        /// τ (s), > 0.
        time_constant: f64,
    },
}

/// Joint positions of a position-controlled arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lwr4Plant {
    /// Measured joint positions (rad).
    pub q: Vector7,
    /// Servo model.
    pub model: ServoModel,
}

impl Lwr4Plant {
    /// At `q` with servo `model`.
    pub fn new(q: Vector7, model: ServoModel) -> Self {
        Self { q, model }
    }

    /// Advances by `dt` (s) under command `q_cmd`.
    pub fn step(&mut self, q_cmd: &Vector7, dt: f64) {
        match self.model {
            ServoModel::Ideal => self.q = *q_cmd,
            ServoModel::FirstOrderLag { time_constant } => {
                let k = 1.0 - (-dt / time_constant).exp();
                self.q += (q_cmd - self.q) * k;
            }
        }
    }

    /// Measured joints as an FRI-style array.
    pub fn measured(&self) -> [f64; 7] {
        self.q.into()
    }
}
