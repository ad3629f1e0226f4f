//! Our own message types: `ControllerState` (one per cycle, the exact replay inputs and the
//! outputs), `Event` and `FlightRecorder`.
//!
//! `ControllerState`'s field list is written once (the `controller_state_fields!` table below)
//! and expands into the schema text, the encoder and the decoder, so the three cannot drift.
//! Fixed arrays only (no length prefixes; PlotJuggler shows `field[i]`); new fields go at the end.

use crate::cdr::{CdrReader, CdrWriter};
use crate::error::{CdrError, CdrErrorKind};
use crate::record::{CycleRecord, Event, EventKind, MotionInput, MotionInputKind};
use crate::schemas;

/// A value with a fixed CDR layout and a `ros2msg` type name.
trait CdrField: Sized {
    fn ros_type() -> String;
    fn put(&self, w: &mut CdrWriter<'_>);
    fn get(r: &mut CdrReader<'_>, field: &'static str) -> Result<Self, CdrError>;
}

macro_rules! primitive_field {
    ($($t:ty => $ros:literal, $method:ident;)*) => {$(
        impl CdrField for $t {
            fn ros_type() -> String {
                $ros.to_owned()
            }
            fn put(&self, w: &mut CdrWriter<'_>) {
                w.$method(*self);
            }
            fn get(r: &mut CdrReader<'_>, field: &'static str) -> Result<Self, CdrError> {
                r.$method(field)
            }
        }
    )*};
}

primitive_field! {
    u8 => "uint8", u8;
    u16 => "uint16", u16;
    u32 => "uint32", u32;
    u64 => "uint64", u64;
    i32 => "int32", i32;
    f32 => "float32", f32;
    f64 => "float64", f64;
}

impl<T: CdrField + Copy + Default, const N: usize> CdrField for [T; N] {
    fn ros_type() -> String {
        format!("{}[{N}]", T::ros_type())
    }
    fn put(&self, w: &mut CdrWriter<'_>) {
        for v in self {
            v.put(w);
        }
    }
    fn get(r: &mut CdrReader<'_>, field: &'static str) -> Result<Self, CdrError> {
        let mut out = [T::default(); N];
        for v in &mut out {
            *v = T::get(r, field)?;
        }
        Ok(out)
    }
}

/// The `ControllerState` table: `name: rust type = path in CycleRecord, "comment";`.
/// The message starts with `builtin_interfaces/Time stamp` (from `stamp_ns`).
// KUKA's torque measurement and estimates (`msrJntTrq`, `estExtJntTrq`, `estExtTcpFT`) are not
// controller inputs; they go to the viewing channels (`/lwr/joint_states` effort,
// `/lwr/kuka/external_torque`, `/lwr/kuka/external_wrench`) at the viewing rate. Every cycle
// they would cost about 90 of the 740 bytes a cycle takes (noise-like f32 arrays).
macro_rules! controller_state_fields {
    ($then:ident) => {
        $then! {
            cycle: u64 = cycle, "cycle index since the session started";
            sample_time: f64 = sample_time_s, "s, the controller's integration step";
            fri_send_seq: u16 = fri.send_seq, "FRI header sendSeqCount";
            fri_refl_seq: u16 = fri.refl_seq, "FRI header reflSeqCount";
            fri_timestamp: f32 = fri.timestamp, "s, intf.timestamp (KRC clock)";
            fri_state: u16 = fri.state, "intf.state: 1 monitor, 2 command";
            fri_quality: u16 = fri.quality, "intf.quality: 0 unacceptable .. 3 perfect";
            fri_desired_msr_sample_time: f32 = fri.desired_msr_sample_time, "s";
            fri_desired_cmd_sample_time: f32 = fri.desired_cmd_sample_time, "s";
            fri_answer_rate: f32 = fri.answer_rate, "0..1";
            fri_latency: f32 = fri.latency, "s";
            fri_jitter: f32 = fri.jitter, "s";
            fri_miss_rate: f32 = fri.miss_rate, "0..1";
            fri_miss_counter: u32 = fri.miss_counter, "missing answers, absolute";
            fri_power: u16 = fri.power, "robot.power, one bit per drive";
            fri_control: u16 = fri.control, "robot.control (FRI_CTRL)";
            fri_error: u16 = fri.error, "robot.error, one bit per drive";
            fri_warning: u16 = fri.warning, "robot.warning, one bit per drive";
            fri_msr_jnt_pos: [f32; 7] = fri.msr_jnt_pos, "rad, A1 A2 E1 A3 A4 A5 A6";
            fri_cmd_jnt_pos: [f32; 7] = fri.cmd_jnt_pos, "rad, commanded before FRI";
            fri_cmd_jnt_pos_fri_offset: [f32; 7] = fri.cmd_jnt_pos_fri_offset, "rad, offset due to FRI";
            fri_krl_real: [f32; 16] = fri.krl_real, "KRL realData";
            fri_krl_int: [i32; 16] = fri.krl_int, "KRL intData";
            fri_krl_bool: u16 = fri.krl_bool, "KRL boolData";
            ft_rdt_sequence: u32 = sensor.rdt_sequence, "Net F/T RDT sequence";
            ft_sequence: u32 = sensor.ft_sequence, "Net F/T internal sequence";
            ft_status: u32 = sensor.status, "Net F/T status word";
            ft_counts: [i32; 6] = sensor.counts, "raw counts Fx Fy Fz Tx Ty Tz, sensor frame";
            ft_fresh: u8 = sensor.fresh, "1 when a new sample arrived this cycle";
            ft_lost_total: u32 = sensor.lost_total, "sensor records lost, cumulative";
            wrench: [f64; 6] = sensor.wrench, "N Nm, conditioned [f; tau] in frame r";
            state: u8 = output.state, "controller/supervisor state code";
            status_flags: u32 = output.status_flags, "status bits";
            fault_flags: u32 = output.fault_flags, "latched fault bits, 0 = none";
            joint_position_command: [f64; 7] = output.joint_position_command, "rad";
            x: [f64; 8] = output.x, "measured pose, vec8 of a unit dual quaternion, base frame";
            x_r: [f64; 8] = output.x_r, "reference pose, vec8";
            x_d: [f64; 8] = output.x_d, "desired pose, vec8";
            y_d_r: [f64; 6] = output.y_d_r, "log(x_r* x_d), vec6";
            y_tilde: [f64; 6] = output.y_tilde, "log(x* x_r), vec6";
            zeta: [f64; 6] = output.zeta, "reference twist, vec6";
            x_r_ddot: [f64; 8] = output.x_r_ddot, "second derivative of x_r, vec8";
            u: [f64; 7] = output.u, "rad/s^2, inner-loop joint input";
            energy: f64 = output.energy, "J, stored energy K + U";
            receive_to_send_ns: u32 = timing.receive_to_send_ns, "ns";
            compute_ns: u32 = timing.compute_ns, "ns";
            period_ns: u32 = timing.period_ns, "ns since the previous receive";
            deadline_misses: u32 = timing.deadline_misses, "cumulative";
            log_drops: u64 = timing.log_drops, "records the RT thread could not queue, cumulative";
        }
    };
}

macro_rules! gen_definition {
    ($($name:ident : $ty:ty = $($path:ident).+ , $doc:literal;)*) => {
        /// The `.msg` text of `ControllerState` (without its dependencies).
        pub(crate) fn controller_state_msg() -> String {
            let mut s = String::from(
                "# One control cycle of dq-admittance: the exact controller inputs and its outputs.\n\
                 builtin_interfaces/Time stamp  # measurement receive time\n",
            );
            $(
                s.push_str(&<$ty as CdrField>::ros_type());
                s.push(' ');
                s.push_str(stringify!($name));
                s.push_str("  # ");
                s.push_str($doc);
                s.push('\n');
            )*
            s
        }
    };
}

macro_rules! gen_codec {
    ($($name:ident : $ty:ty = $($path:ident).+ , $doc:literal;)*) => {
        fn put_controller_state(w: &mut CdrWriter<'_>, rec: &CycleRecord) {
            w.stamp(rec.stamp_ns);
            $( CdrField::put(&rec $(.$path)+, w); )*
        }

        fn get_controller_state(r: &mut CdrReader<'_>) -> Result<CycleRecord, CdrError> {
            let mut rec = CycleRecord {
                stamp_ns: r.stamp("stamp")?,
                ..CycleRecord::default()
            };
            $( rec $(.$path)+ = <$ty as CdrField>::get(r, stringify!($name))?; )*
            Ok(rec)
        }
    };
}

controller_state_fields!(gen_definition);
controller_state_fields!(gen_codec);

/// Encodes a `dq_admittance_msgs/msg/ControllerState`.
pub fn controller_state(buf: &mut Vec<u8>, rec: &CycleRecord) {
    let mut w = CdrWriter::new(buf);
    put_controller_state(&mut w, rec);
}

/// Decodes a `dq_admittance_msgs/msg/ControllerState`, bit-exact.
pub fn decode_controller_state(bytes: &[u8]) -> Result<CycleRecord, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::CONTROLLER_STATE)?;
    let rec = get_controller_state(&mut r)?;
    r.finish()?;
    Ok(rec)
}

/// Encodes a `dq_admittance_msgs/msg/FlightRecorder` of `cycles` (oldest first).
pub fn flight_recorder<'r>(
    buf: &mut Vec<u8>,
    stamp_ns: u64,
    fault_cycle: u64,
    fault_flags: u32,
    cycles: impl ExactSizeIterator<Item = &'r CycleRecord>,
) {
    let mut w = CdrWriter::new(buf);
    w.stamp(stamp_ns);
    w.u64(fault_cycle);
    w.u32(fault_flags);
    w.sequence_len(cycles.len());
    for rec in cycles {
        put_controller_state(&mut w, rec);
    }
}

/// A decoded flight-recorder dump.
#[derive(Clone, Debug, PartialEq)]
pub struct FlightRecorderDump {
    /// Epoch ns of the fault event.
    pub stamp_ns: u64,
    /// Cycle in which the fault latched.
    pub fault_cycle: u64,
    /// Fault bits.
    pub fault_flags: u32,
    /// The cycles before it, oldest first.
    pub cycles: Vec<CycleRecord>,
}

/// Decodes a `dq_admittance_msgs/msg/FlightRecorder`.
pub fn decode_flight_recorder(bytes: &[u8]) -> Result<FlightRecorderDump, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::FLIGHT_RECORDER)?;
    let stamp_ns = r.stamp("stamp")?;
    let fault_cycle = r.u64("fault_cycle")?;
    let fault_flags = r.u32("fault_flags")?;
    // A ControllerState is far larger than 64 bytes; the bound only stops absurd counts.
    let n = r.sequence_len("cycles", 64)?;
    let mut cycles = Vec::with_capacity(n);
    for _ in 0..n {
        cycles.push(get_controller_state(&mut r)?);
    }
    r.finish()?;
    Ok(FlightRecorderDump {
        stamp_ns,
        fault_cycle,
        fault_flags,
        cycles,
    })
}

/// Encodes a `dq_admittance_msgs/msg/Event`.
pub fn event(buf: &mut Vec<u8>, ev: &Event) {
    let (mut from, mut to, mut flags, mut lost, mut total) = (0u32, 0u32, 0u32, 0u64, 0u64);
    let mut values = [0.0f64; 6];
    match ev.kind {
        EventKind::FriStateChanged { from: a, to: b }
        | EventKind::FriQualityChanged { from: a, to: b } => {
            (from, to) = (u32::from(a), u32::from(b));
        }
        EventKind::ControllerStateChanged { from: a, to: b } => {
            (from, to) = (u32::from(a), u32::from(b));
        }
        EventKind::Fault { flags: f } | EventKind::FaultCleared { flags: f } => flags = f,
        EventKind::Reload { accepted } => to = u32::from(accepted),
        EventKind::Tare { bias } => values = bias,
        EventKind::RecordsLost { lost: l, total: t }
        | EventKind::EventsLost { lost: l, total: t } => {
            (lost, total) = (l, t);
        }
        EventKind::GainsApplied {
            after_cycles,
            ramp_cycles,
        } => (total, to) = (after_cycles, ramp_cycles),
        EventKind::TareRequested {
            after_cycles,
            samples,
        } => (total, to) = (after_cycles, samples),
        EventKind::ClearFaultRequested { after_cycles }
        | EventKind::ShutdownRequested { after_cycles } => total = after_cycles,
        EventKind::RobotSilent { after_ms } | EventKind::SensorWaiting { after_ms } => {
            to = after_ms;
        }
        EventKind::RobotBack { silent_ms } => total = silent_ms,
        EventKind::CalibrationMismatch {
            after_cycles,
            running,
            found,
        } => {
            total = after_cycles;
            values = [running[0], running[1], found[0], found[1], 0.0, 0.0];
        }
        EventKind::SensorStreaming {
            waited_ms,
            start_requests,
        } => (total, lost) = (waited_ms, start_requests),
        EventKind::ArrivalRate {
            after_cycles,
            mean_period_s,
            announced_s,
        } => {
            total = after_cycles;
            values[..2].copy_from_slice(&[mean_period_s, announced_s]);
        }
        EventKind::Stall {
            gap_ms,
            missed_cycles,
        } => (total, to) = (gap_ms, missed_cycles),
        EventKind::ClockStepped { step_s } => values[0] = step_s,
        EventKind::ForeignSender {
            ip,
            port,
            datagrams,
        } => (from, to, total) = (u32::from_be_bytes(ip), u32::from(port), datagrams),
        EventKind::Motion { change, source, id } => {
            (from, to, total) = (u32::from(change), u32::from(source), u64::from(id));
        }
        // Written on its own channel (`motion_input`); never reaches here.
        EventKind::MotionInput(_) => {}
    }
    let mut w = CdrWriter::new(buf);
    w.stamp(ev.stamp_ns);
    w.u64(ev.cycle);
    w.u8(ev.kind.code());
    w.u32(from);
    w.u32(to);
    w.u32(flags);
    w.u64(lost);
    w.u64(total);
    for v in values {
        w.f64(v);
    }
}

/// Decodes a `dq_admittance_msgs/msg/Event`.
pub fn decode_event(bytes: &[u8]) -> Result<Event, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::EVENT)?;
    let stamp_ns = r.stamp("stamp")?;
    let cycle = r.u64("cycle")?;
    let code = r.u8("kind")?;
    let from = r.u32("from")?;
    let to = r.u32("to")?;
    let flags = r.u32("flags")?;
    let lost = r.u64("lost")?;
    let total = r.u64("total")?;
    let values = <[f64; 6]>::get(&mut r, "values")?;
    r.finish()?;
    let bad = |field| CdrError {
        message: schemas::EVENT,
        field,
        kind: CdrErrorKind::BadValue,
    };
    let u16_of = |v: u32, field| u16::try_from(v).map_err(|_| bad(field));
    let u8_of = |v: u32, field| u8::try_from(v).map_err(|_| bad(field));
    let kind = match code {
        1 => EventKind::FriStateChanged {
            from: u16_of(from, "from")?,
            to: u16_of(to, "to")?,
        },
        2 => EventKind::FriQualityChanged {
            from: u16_of(from, "from")?,
            to: u16_of(to, "to")?,
        },
        3 => EventKind::ControllerStateChanged {
            from: u8_of(from, "from")?,
            to: u8_of(to, "to")?,
        },
        4 => EventKind::Fault { flags },
        5 => EventKind::FaultCleared { flags },
        6 => EventKind::Reload { accepted: to != 0 },
        7 => EventKind::Tare { bias: values },
        8 => EventKind::RecordsLost { lost, total },
        9 => EventKind::GainsApplied {
            after_cycles: total,
            ramp_cycles: to,
        },
        10 => EventKind::TareRequested {
            after_cycles: total,
            samples: to,
        },
        11 => EventKind::ClearFaultRequested {
            after_cycles: total,
        },
        12 => EventKind::ShutdownRequested {
            after_cycles: total,
        },
        13 => EventKind::RobotSilent { after_ms: to },
        14 => EventKind::RobotBack { silent_ms: total },
        15 => EventKind::SensorWaiting { after_ms: to },
        16 => EventKind::SensorStreaming {
            waited_ms: total,
            start_requests: lost,
        },
        17 => EventKind::CalibrationMismatch {
            after_cycles: total,
            running: [values[0], values[1]],
            found: [values[2], values[3]],
        },
        18 => EventKind::ArrivalRate {
            after_cycles: total,
            mean_period_s: values[0],
            announced_s: values[1],
        },
        19 => EventKind::Stall {
            gap_ms: total,
            missed_cycles: to,
        },
        20 => EventKind::ClockStepped { step_s: values[0] },
        21 => EventKind::ForeignSender {
            ip: from.to_be_bytes(),
            port: u16::try_from(to).map_err(|_| bad("to"))?,
            datagrams: total,
        },
        24 => EventKind::EventsLost { lost, total },
        23 => EventKind::Motion {
            change: u8_of(from, "from")?,
            source: u8_of(to, "to")?,
            id: u32::try_from(total).map_err(|_| bad("total"))?,
        },
        _ => return Err(bad("kind")),
    };
    Ok(Event {
        stamp_ns,
        cycle,
        kind,
    })
}

/// Encodes a `dq_admittance_msgs/msg/MotionInput`.
pub fn motion_input(buf: &mut Vec<u8>, stamp_ns: u64, cycle: u64, m: &MotionInput) {
    let mut w = CdrWriter::new(buf);
    w.stamp(stamp_ns);
    w.u64(cycle);
    w.u64(m.after_cycles);
    w.u8(m.kind as u8);
    w.u8(m.source);
    w.bool(m.replace);
    w.u32(m.id);
    w.u16(m.index);
    w.u16(m.count);
    w.f64(m.time_s);
    for v in m.pose {
        w.f64(v);
    }
    w.bool(m.twist.is_some());
    for v in m.twist.unwrap_or([0.0; 6]) {
        w.f64(v);
    }
}

/// Decodes a `dq_admittance_msgs/msg/MotionInput` into the [`Event`] that carried it.
pub fn decode_motion_input(bytes: &[u8]) -> Result<Event, CdrError> {
    let mut r = CdrReader::new(bytes, schemas::MOTION_INPUT)?;
    let stamp_ns = r.stamp("stamp")?;
    let cycle = r.u64("cycle")?;
    let after_cycles = r.u64("after_cycles")?;
    let kind = match r.u8("kind")? {
        1 => MotionInputKind::Waypoint,
        2 => MotionInputKind::Stop,
        3 => MotionInputKind::StreamSample,
        _ => {
            return Err(CdrError {
                message: schemas::MOTION_INPUT,
                field: "kind",
                kind: CdrErrorKind::BadValue,
            });
        }
    };
    let source = r.u8("source")?;
    let replace = r.bool("replace")?;
    let id = r.u32("id")?;
    let index = r.u16("index")?;
    let count = r.u16("count")?;
    let time_s = r.f64("time")?;
    let pose = <[f64; 8]>::get(&mut r, "pose")?;
    let has_twist = r.bool("has_twist")?;
    let twist = <[f64; 6]>::get(&mut r, "twist")?;
    r.finish()?;
    Ok(Event {
        stamp_ns,
        cycle,
        kind: EventKind::MotionInput(MotionInput {
            after_cycles,
            kind,
            source,
            replace,
            id,
            index,
            count,
            time_s,
            pose,
            twist: has_twist.then_some(twist),
        }),
    })
}
