//! The controller's inputs rebuilt from a logged record: the FRI measurement and the sensor
//! sample, exactly as the RT loop handed them to the core.
//!
//! The record keeps every measurement field the session and the core read. The rest (the
//! Cartesian frames, Jacobian, mass matrix, gravity, temperatures, `intf.safetyLimits`,
//! `krl.fill`) is not read by either; it is filled as a KRC at rest would send it: identity
//! frames and zeros.

use fri::{
    FriControl, FriQuality, FriState, Header, InterfaceState, InterfaceStatistics, KrlData,
    Measurement, RobotData, RobotState, geometry::IDENTITY_FRAME,
};
use netft::{RdtRecord, Status};
use telemetry::{CycleRecord, FriInputs};

/// The measurement of a record.
///
/// # Errors
/// A logged code that is not a valid FRI value, naming the field.
pub(super) fn measurement_of(f: &FriInputs) -> Result<Measurement, String> {
    let state = FriState::from_wire(f.state).map_err(|e| format!("fri.state {}: {e}", f.state))?;
    let quality =
        FriQuality::from_wire(f.quality).map_err(|e| format!("fri.quality {}: {e}", f.quality))?;
    let control =
        FriControl::from_wire(f.control).map_err(|e| format!("fri.control {}: {e}", f.control))?;
    Ok(Measurement {
        head: Header {
            send_seq_count: f.send_seq,
            refl_seq_count: f.refl_seq,
        },
        krl: KrlData {
            real: f.krl_real,
            int: f.krl_int,
            bools: f.krl_bool,
            fill: 0,
        },
        intf: InterfaceState {
            timestamp: f.timestamp,
            state,
            quality,
            desired_msr_sample_time: f.desired_msr_sample_time,
            desired_cmd_sample_time: f.desired_cmd_sample_time,
            safety_limits: 0.0,
            stat: InterfaceStatistics {
                answer_rate: f.answer_rate,
                latency: f.latency,
                jitter: f.jitter,
                miss_rate: f.miss_rate,
                miss_counter: f.miss_counter,
            },
        },
        robot: RobotState {
            power: f.power,
            control,
            error: f.error,
            warning: f.warning,
            temperature: [0.0; 7],
        },
        data: RobotData {
            msr_jnt_pos: f.msr_jnt_pos,
            msr_cart_pos: IDENTITY_FRAME,
            cmd_jnt_pos: f.cmd_jnt_pos,
            cmd_jnt_pos_fri_offset: f.cmd_jnt_pos_fri_offset,
            cmd_cart_pos: IDENTITY_FRAME,
            cmd_cart_pos_fri_offset: [0.0; 12],
            msr_jnt_trq: f.msr_jnt_trq,
            est_ext_jnt_trq: f.est_ext_jnt_trq,
            est_ext_tcp_ft: f.est_ext_tcp_ft,
            jacobian: [0.0; 42],
            mass_matrix: [0.0; 49],
            gravity: [0.0; 7],
        },
    })
}

/// The sensor record the cycle used: `Some` only when a new one arrived (`sensor.fresh`).
pub(super) fn sample_of(rec: &CycleRecord) -> Option<RdtRecord> {
    let s = &rec.sensor;
    (s.fresh == 1).then_some(RdtRecord {
        rdt_sequence: s.rdt_sequence,
        ft_sequence: s.ft_sequence,
        status: Status(s.status),
        counts: s.counts,
    })
}

/// True when two input blocks are equal bit for bit (`==` would call NaN unequal to itself
/// and `-0.0` equal to `0.0`).
pub(super) fn same_bits(a: &FriInputs, b: &FriInputs) -> bool {
    let f = |x: &[f32], y: &[f32]| x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits());
    a.send_seq == b.send_seq
        && a.refl_seq == b.refl_seq
        && f(
            &[
                a.timestamp,
                a.desired_msr_sample_time,
                a.desired_cmd_sample_time,
                a.answer_rate,
                a.latency,
                a.jitter,
                a.miss_rate,
            ],
            &[
                b.timestamp,
                b.desired_msr_sample_time,
                b.desired_cmd_sample_time,
                b.answer_rate,
                b.latency,
                b.jitter,
                b.miss_rate,
            ],
        )
        && (a.state, a.quality, a.miss_counter) == (b.state, b.quality, b.miss_counter)
        && (a.power, a.control, a.error, a.warning) == (b.power, b.control, b.error, b.warning)
        && f(&a.msr_jnt_pos, &b.msr_jnt_pos)
        && f(&a.cmd_jnt_pos, &b.cmd_jnt_pos)
        && f(&a.cmd_jnt_pos_fri_offset, &b.cmd_jnt_pos_fri_offset)
        && f(&a.msr_jnt_trq, &b.msr_jnt_trq)
        && f(&a.est_ext_jnt_trq, &b.est_ext_jnt_trq)
        && f(&a.est_ext_tcp_ft, &b.est_ext_tcp_ft)
        && f(&a.krl_real, &b.krl_real)
        && a.krl_int == b.krl_int
        && a.krl_bool == b.krl_bool
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every logged field with a distinct value, in a valid command-mode measurement.
    fn inputs() -> FriInputs {
        let ramp7 = |base: f32| std::array::from_fn(|i| base + 0.01 * i as f32);
        FriInputs {
            send_seq: 65_530,
            refl_seq: 17,
            timestamp: 123.456,
            state: FriState::Command.to_wire(),
            quality: FriQuality::Ok.to_wire(),
            desired_msr_sample_time: 0.005,
            desired_cmd_sample_time: 0.005,
            answer_rate: 0.999,
            latency: 0.0012,
            jitter: 0.0003,
            miss_rate: 0.001,
            miss_counter: 42,
            power: 0x7f,
            control: FriControl::Position.to_wire(),
            error: 0x02,
            warning: 0x40,
            msr_jnt_pos: ramp7(0.1),
            cmd_jnt_pos: ramp7(0.2),
            cmd_jnt_pos_fri_offset: ramp7(-0.001),
            msr_jnt_trq: ramp7(3.0),
            est_ext_jnt_trq: ramp7(-1.0),
            est_ext_tcp_ft: [1.0, -2.0, 3.0, -0.1, 0.2, -0.3],
            krl_real: std::array::from_fn(|i| i as f32 * 0.5),
            krl_int: std::array::from_fn(|i| i as i32 - 8),
            krl_bool: 0b1010_0000_1111_0001,
        }
    }

    /// The logged fields of a parsed measurement (what `rt::record::fill_record` copies).
    fn logged_fields(m: &Measurement) -> FriInputs {
        FriInputs {
            send_seq: m.head.send_seq_count,
            refl_seq: m.head.refl_seq_count,
            timestamp: m.intf.timestamp,
            state: m.intf.state.to_wire(),
            quality: m.intf.quality.to_wire(),
            desired_msr_sample_time: m.intf.desired_msr_sample_time,
            desired_cmd_sample_time: m.intf.desired_cmd_sample_time,
            answer_rate: m.intf.stat.answer_rate,
            latency: m.intf.stat.latency,
            jitter: m.intf.stat.jitter,
            miss_rate: m.intf.stat.miss_rate,
            miss_counter: m.intf.stat.miss_counter,
            power: m.robot.power,
            control: m.robot.control.to_wire(),
            error: m.robot.error,
            warning: m.robot.warning,
            msr_jnt_pos: m.data.msr_jnt_pos,
            cmd_jnt_pos: m.data.cmd_jnt_pos,
            cmd_jnt_pos_fri_offset: m.data.cmd_jnt_pos_fri_offset,
            msr_jnt_trq: m.data.msr_jnt_trq,
            est_ext_jnt_trq: m.data.est_ext_jnt_trq,
            est_ext_tcp_ft: m.data.est_ext_tcp_ft,
            krl_real: m.krl.real,
            krl_int: m.krl.int,
            krl_bool: m.krl.bools,
        }
    }

    #[test]
    fn rebuilt_measurement_round_trips_through_the_wire_to_the_logged_fields() {
        let logged = inputs();
        let rebuilt = measurement_of(&logged).unwrap();
        let mut wire = [0u8; Measurement::SIZE];
        assert_eq!(rebuilt.emit(&mut wire).unwrap(), Measurement::SIZE);
        let parsed = Measurement::parse(&wire).unwrap();
        assert_eq!(parsed, rebuilt);
        assert!(same_bits(&logged_fields(&parsed), &logged));
        assert!(parsed.is_commanding());
    }

    #[test]
    fn a_bad_code_names_the_field() {
        let mut logged = inputs();
        logged.quality = 9;
        let err = measurement_of(&logged).unwrap_err();
        assert!(err.contains("fri.quality"), "{err}");
    }

    #[test]
    fn the_sample_is_there_only_when_fresh() {
        let mut rec = CycleRecord::default();
        rec.sensor.counts = [1, -2, 3, -4, 5, -6];
        rec.sensor.rdt_sequence = 9;
        assert!(sample_of(&rec).is_none());
        rec.sensor.fresh = 1;
        let s = sample_of(&rec).unwrap();
        assert_eq!((s.rdt_sequence, s.counts), (9, rec.sensor.counts));
    }
}
