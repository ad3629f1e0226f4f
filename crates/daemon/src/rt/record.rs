//! Filling the per-cycle [`CycleRecord`] in place (no heap: plain array copies).

use control::{ControlOutput, Wrench};
use dq::DualQuaternion;
use fri::Measurement;
use netft::RdtRecord;
use telemetry::CycleRecord;

fn vec8(x: &DualQuaternion) -> [f64; 8] {
    x.vec8().into()
}

/// Copies the measurement, the sensor sample and the controller output into `r`.
pub(crate) fn fill_record(
    r: &mut CycleRecord,
    msr: &Measurement,
    sample: &Option<RdtRecord>,
    sensor_lost_total: u64,
    wrench_base: &Wrench,
    output: Option<&ControlOutput>,
    x: &DualQuaternion,
) {
    let f = &mut r.fri;
    f.send_seq = msr.head.send_seq_count;
    f.refl_seq = msr.head.refl_seq_count;
    f.timestamp = msr.intf.timestamp;
    f.state = msr.intf.state.to_wire();
    f.quality = msr.intf.quality.to_wire();
    f.desired_msr_sample_time = msr.intf.desired_msr_sample_time;
    f.desired_cmd_sample_time = msr.intf.desired_cmd_sample_time;
    f.answer_rate = msr.intf.stat.answer_rate;
    f.latency = msr.intf.stat.latency;
    f.jitter = msr.intf.stat.jitter;
    f.miss_rate = msr.intf.stat.miss_rate;
    f.miss_counter = msr.intf.stat.miss_counter;
    f.power = msr.robot.power;
    f.control = msr.robot.control.to_wire();
    f.error = msr.robot.error;
    f.warning = msr.robot.warning;
    f.msr_jnt_pos = msr.data.msr_jnt_pos;
    f.cmd_jnt_pos = msr.data.cmd_jnt_pos;
    f.cmd_jnt_pos_fri_offset = msr.data.cmd_jnt_pos_fri_offset;
    f.msr_jnt_trq = msr.data.msr_jnt_trq;
    f.est_ext_jnt_trq = msr.data.est_ext_jnt_trq;
    f.est_ext_tcp_ft = msr.data.est_ext_tcp_ft;
    f.krl_real = msr.krl.real;
    f.krl_int = msr.krl.int;
    f.krl_bool = msr.krl.bools;

    let s = &mut r.sensor;
    if let Some(rec) = sample {
        s.rdt_sequence = rec.rdt_sequence;
        s.ft_sequence = rec.ft_sequence;
        s.status = rec.status.0;
        s.counts = rec.counts;
    }
    s.lost_total = u32::try_from(sensor_lost_total).unwrap_or(u32::MAX);
    s.wrench = [
        wrench_base.force.x,
        wrench_base.force.y,
        wrench_base.force.z,
        wrench_base.torque.x,
        wrench_base.torque.y,
        wrench_base.torque.z,
    ];

    let o = &mut r.output;
    o.x = vec8(x);
    if let Some(out) = output {
        o.x_r = vec8(&out.x_r);
        o.x_d = vec8(&out.x_d);
        o.y_d_r = out.y_dr.into();
        o.y_tilde = out.y_tilde.into();
        o.zeta = out.zeta.into();
        o.x_r_ddot = vec8(&out.x_r_ddot);
        o.u = out.u;
        o.energy = out.energy.total;
    }
}
