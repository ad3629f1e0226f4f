//! Controller + plant + wrench source, stepped in lockstep.

use dq::{DualQuaternion, Vector7};

use crate::controller::{ControlInput, ControlOutput, Controller};
use crate::gains::Gains;
use crate::simulation::plant::Lwr4Plant;
use crate::wrench::Wrench;

/// A closed loop: each [`ClosedLoop::step`] measures the plant, computes the wrench
/// `wrench(t, x_measured)`, runs one controller cycle and moves the plant by `dt`.
#[derive(Debug, Clone)]
pub struct ClosedLoop<W> {
    /// The controller.
    pub controller: Controller,
    /// The arm.
    pub plant: Lwr4Plant,
    /// Gains (may be changed between steps).
    pub gains: Gains,
    /// Sample time (s).
    pub dt: f64,
    /// Simulated time (s) of the next step.
    pub t: f64,
    /// Wrench source: `(t, measured pose) -> wrench in the base frame`.
    pub wrench: W,
}

impl<W: FnMut(f64, &DualQuaternion) -> Wrench> ClosedLoop<W> {
    /// A loop starting at `t = 0`.
    pub fn new(controller: Controller, plant: Lwr4Plant, gains: Gains, dt: f64, wrench: W) -> Self {
        Self {
            controller,
            plant,
            gains,
            dt,
            t: 0.0,
            wrench,
        }
    }

    /// One cycle.
    pub fn step(&mut self) -> ControlOutput {
        let x = self.controller.robot().fk(&self.plant.q);
        let wrench_base = (self.wrench)(self.t, &x);
        let input = ControlInput {
            q_measured: self.plant.measured(),
            wrench_base,
            dt: self.dt,
        };
        let out = self.controller.step(&input, &self.gains);
        self.plant.step(&Vector7::from(out.q_cmd), self.dt);
        self.t += self.dt;
        out
    }

    /// `steps` cycles, calling `observe` after each.
    pub fn run(&mut self, steps: usize, mut observe: impl FnMut(&ControlOutput)) {
        for _ in 0..steps {
            let out = self.step();
            observe(&out);
        }
    }
}
