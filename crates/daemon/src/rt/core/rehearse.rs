//! A dry run of the cycle on copies of the state, shortly before the next measurement is
//! due. On a machine where the RT thread shares its CPU (or the CPU idles between cycles, as
//! a VM's vCPU does), the code and data of the cycle are evicted from the caches during the
//! wait, and the first cycle after it runs several times slower than a warm one (the figures
//! are in docs/performance.md, "End-to-end latency"). Rehearsing the cycle a little before
//! the measurement arrives brings them back, so the real cycle runs warm. Nothing of the real
//! state changes: every part is `Copy` and only copies step.

use std::hint::black_box;

use control::safety::{PreCheck, SensorHealth};
use control::{ControlInput, Wrench};
use fri::Measurement;

use super::CycleCore;

impl CycleCore {
    /// Runs the cycle's code on copies: session, kinematics, conditioner, supervisor,
    /// controller and the answer (into `scratch`, which is overwritten by the next answer).
    /// `msr` is the last measurement (the next one is not there yet).
    pub fn rehearse(&self, msr: &Measurement, scratch: &mut [u8]) {
        let dt = self.settings.config.robot.sample_time_s;
        let q = msr.measured_joint_positions();
        let (_, r_bt) = self.effector_pose(&q);
        let mut conditioner = self.conditioner;
        let wrench = match conditioner.step(self.last_sample.as_ref(), &r_bt, dt) {
            Ok(w) => super::in_base(&r_bt, &w),
            Err(_) => Wrench::ZERO,
        };
        let mut session = self.session;
        black_box(session.on_measurement(msr));
        let Some(mut controller) = self.controller else {
            black_box(session.answer(None, scratch).ok());
            return;
        };
        let mut supervisor = self.supervisor;
        let pre = PreCheck {
            q_measured: q,
            wrench,
            sensor: SensorHealth::Ok,
            quality_ok: true,
            fallback: false,
            motion: self
                .q_previous
                .map(|q_previous| control::safety::MeasuredMotion {
                    q_previous,
                    q_commanded: Some(self.last_command),
                    elapsed_s: dt,
                }),
        };
        black_box(supervisor.check_inputs(0, &pre));
        let out = controller.step(
            &ControlInput {
                q_measured: q,
                wrench_base: wrench,
                dt,
            },
            &self.gains,
        );
        black_box(supervisor.check_command(0, &out, &self.last_qdot, dt));
        black_box(session.answer(Some(&out.q_cmd), scratch).ok());
    }
}
