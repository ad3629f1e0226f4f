//! The LWR4+ joint servo: how measured joints follow the commanded ones.

use dq::Vector7;

use crate::config::{ServoConfig, ServoModelKind};

/// Sub-step bound for the second-order model: omega * h <= this keeps semi-implicit Euler
/// accurate (and stable far beyond it).
const MAX_OMEGA_H: f64 = 0.05;

/// Joint servo state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    kind: ServoModelKind,
    omega: f64,
    zeta: f64,
    q: Vector7,
    q_dot: Vector7,
}

impl Servo {
    /// At rest at `q0`, rad.
    pub fn new(config: &ServoConfig, q0: Vector7) -> Self {
        Self {
            kind: config.model,
            omega: core::f64::consts::TAU * config.bandwidth_hz,
            zeta: config.damping_ratio,
            q: q0,
            q_dot: Vector7::zeros(),
        }
    }

    /// Advances by `dt` s towards `target` (rad). Delay model: the joints are at the target
    /// after one step (the command of cycle k is measured in cycle k+1). Second order:
    /// `q'' = w^2 (target - q) - 2 z w q'`.
    pub fn step(&mut self, dt: f64, target: &Vector7) {
        match self.kind {
            ServoModelKind::Delay => {
                self.q_dot = (target - self.q) / dt;
                self.q = *target;
            }
            ServoModelKind::SecondOrder => {
                let steps = (self.omega * dt / MAX_OMEGA_H).ceil().max(1.0) as u32;
                let h = dt / f64::from(steps);
                let w2 = self.omega * self.omega;
                let c = 2.0 * self.zeta * self.omega;
                for _ in 0..steps {
                    let acc = (target - self.q) * w2 - self.q_dot * c;
                    self.q_dot += acc * h;
                    self.q += self.q_dot * h;
                }
            }
        }
    }

    /// True joint positions, rad.
    pub fn position(&self) -> Vector7 {
        self.q
    }

    /// True joint velocities, rad/s.
    pub fn velocity(&self) -> Vector7 {
        self.q_dot
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delay_reaches_target_in_one_step() {
        let cfg = ServoConfig {
            model: ServoModelKind::Delay,
            ..ServoConfig::default()
        };
        let mut s = Servo::new(&cfg, Vector7::zeros());
        let target = Vector7::repeat(0.01);
        s.step(0.005, &target);
        assert_eq!(s.position(), target);
        assert!((s.velocity()[0] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn second_order_settles_without_overshoot_when_critically_damped() {
        let cfg = ServoConfig {
            model: ServoModelKind::SecondOrder,
            bandwidth_hz: 10.0,
            damping_ratio: 1.0,
        };
        let mut s = Servo::new(&cfg, Vector7::zeros());
        let target = Vector7::repeat(0.1);
        let mut max: f64 = 0.0;
        for _ in 0..200 {
            s.step(0.005, &target);
            max = max.max(s.position()[0]);
        }
        assert!((s.position()[0] - 0.1).abs() < 1e-6, "{}", s.position()[0]);
        assert!(max <= 0.1 + 1e-9, "overshoot {max}");
        // One bandwidth period in, the lag is clearly visible.
        let mut s = Servo::new(&cfg, Vector7::zeros());
        for _ in 0..4 {
            s.step(0.005, &target);
        }
        assert!(s.position()[0] < 0.05);
    }
}
