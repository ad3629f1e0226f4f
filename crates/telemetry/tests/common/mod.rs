//! Shared helpers: deterministic synthetic cycles and the schema-driven decoder.

#![allow(dead_code, unreachable_pub)]

pub mod ros2msg;

use telemetry::{CycleRecord, LogItem, robot};

/// Session start used by the tests: 2026-01-02T03:04:05Z.
pub const START_S: u64 = 1_767_323_045;

/// A realistic cycle: f32 measurements (as FRI sends them), full-precision f64 outputs,
/// poses from the URDF chain, every field non-trivial so a misplaced field shows.
/// The cycle indices of the cycle records among `items`, in order.
pub fn cycle_indices(items: &[LogItem]) -> Vec<u64> {
    items
        .iter()
        .filter_map(|i| match i {
            LogItem::Cycle(c) => Some(c.cycle),
            _ => None,
        })
        .collect()
}

pub fn cycle(i: u64, period_ns: u64) -> CycleRecord {
    let t = i as f64 * period_ns as f64 * 1e-9;
    let mut rec = CycleRecord {
        stamp_ns: START_S * 1_000_000_000 + 1_000_000 + i * period_ns,
        cycle: i,
        sample_time_s: period_ns as f64 * 1e-9,
        ..CycleRecord::default()
    };
    let q: [f64; 7] = core::array::from_fn(|j| 0.3 * (t * (0.5 + j as f64 * 0.1) + j as f64).sin());
    let f = &mut rec.fri;
    f.send_seq = i as u16;
    f.refl_seq = i.wrapping_sub(1) as u16;
    f.timestamp = (100.0 + t) as f32;
    f.state = 2;
    f.quality = 3;
    f.desired_msr_sample_time = 0.001;
    f.desired_cmd_sample_time = 0.001;
    f.answer_rate = 1.0;
    f.latency = 0.000_21;
    f.jitter = 0.000_01;
    f.miss_counter = (i / 5000) as u32;
    f.power = 0x7f;
    f.control = 1;
    f.msr_jnt_pos = q.map(|v| v as f32);
    // In command mode cmdJntPos holds the KRL position and the FRI offset carries the motion.
    let krl_hold: [f64; 7] = core::array::from_fn(|j| 0.3 * (j as f64).sin());
    f.cmd_jnt_pos = krl_hold.map(|v| v as f32);
    f.cmd_jnt_pos_fri_offset = core::array::from_fn(|j| (q[j] + 1e-4 - krl_hold[j]) as f32);
    f.msr_jnt_trq = core::array::from_fn(|j| (10.0 * (t + j as f64).cos()) as f32);
    f.est_ext_jnt_trq = core::array::from_fn(|j| (0.5 * (3.0 * t + j as f64).sin()) as f32);
    f.est_ext_tcp_ft = core::array::from_fn(|j| (j as f64 * 0.1 + t.sin()) as f32);
    f.krl_real[0] = 1.5;
    f.krl_int[15] = 10;
    f.krl_bool = 0b101;
    let s = &mut rec.sensor;
    s.rdt_sequence = i as u32 * 7;
    s.ft_sequence = i as u32 * 7 + 3;
    s.counts = core::array::from_fn(|j| (1000.0 * (t + j as f64).sin()) as i32 - 500 * j as i32);
    s.fresh = u8::from(i % 7 != 3);
    s.wrench = core::array::from_fn(|j| 2.0 * (t + 0.3 * j as f64).sin() + 1e-9 * i as f64);
    let o = &mut rec.output;
    o.state = 3;
    o.status_flags = 0x11;
    o.joint_position_command = q.map(|v| v + 1e-4 * t.cos());
    let x = robot::link7_pose(&q).vec8();
    o.x = core::array::from_fn(|j| x[j]);
    let xr = robot::link7_pose(&q.map(|v| v + 0.01)).vec8();
    o.x_r = core::array::from_fn(|j| xr[j]);
    let xd = robot::link7_pose(&[0.0, 0.4, 0.0, -1.2, 0.0, 0.6, 0.0]).vec8();
    o.x_d = core::array::from_fn(|j| xd[j]);
    o.y_d_r = core::array::from_fn(|j| 0.01 * (t + j as f64).sin());
    o.y_tilde = core::array::from_fn(|j| 0.001 * (2.0 * t + j as f64).cos());
    o.zeta = core::array::from_fn(|j| 0.05 * (0.7 * t + j as f64).sin());
    o.x_r_ddot = core::array::from_fn(|j| 0.2 * (1.3 * t + j as f64).cos());
    o.u = core::array::from_fn(|j| 0.3 * (1.1 * t - j as f64).sin());
    o.energy = 0.5 * t.sin().powi(2);
    let tm = &mut rec.timing;
    tm.receive_to_send_ns = 40_000 + (i % 97) as u32 * 100;
    tm.compute_ns = 12_000 + (i % 13) as u32 * 50;
    tm.period_ns = period_ns as u32 + (i % 11) as u32;
    tm.deadline_misses = (i / 10_000) as u32;
    rec
}

pub const CONFIG: &str =
    "[controller]\nkind = \"aclog\"\nk_p = 2.5\n\n[logging]\ndir = \"/var/log/dq-admittance\"\n";

pub fn urdf() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../config/lwr4plus.urdf"
    ))
    .expect("config/lwr4plus.urdf")
}
