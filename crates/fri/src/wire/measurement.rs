//! The measurement datagram `tFriMsrData` (916 bytes, KRC -> remote).

use nalgebra::{Matrix4, SMatrix};

use super::{
    Header, KrlData, MSR_DATAGRAM_ID, MSR_SIZE, as_array, check_header, field, get_f32, get_f32s,
    get_krl, get_u16, get_u32, out_slice, put_f32s, put_header, put_krl, put_u16, put_u32,
};
use crate::geometry::{frame_to_matrix4, jacobian_xyz, mass_matrix, zyx_to_xyz};
use crate::{DatagramKind, FriControl, FriError, FriQuality, FriState};

/// `tFriIntfStatistics`: averages over the last 100 packets, as computed by the KRC.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InterfaceStatistics {
    /// `answerRate`, in [0, 1], should be ~1.
    pub answer_rate: f32,
    /// `latency`, s.
    pub latency: f32,
    /// `jitter`, s.
    pub jitter: f32,
    /// `missRate`, in [0, 1], should be ~0.
    pub miss_rate: f32,
    /// `missCounter`: absolute number of missing answers.
    pub miss_counter: u32,
}

/// `tFriIntfState`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct InterfaceState {
    /// `timestamp`: KRC system time, s (epoch unknown; float32, so coarse after hours).
    pub timestamp: f32,
    /// `state`.
    pub state: FriState,
    /// `quality`.
    pub quality: FriQuality,
    /// `desiredMsrSampleTime`: period of measurement packets, s.
    pub desired_msr_sample_time: f32,
    /// `desiredCmdSampleTime`: period of command packets, s (the controller's `dt`).
    pub desired_cmd_sample_time: f32,
    /// `safetyLimits`: presumably the factor given to `friStart(x)`.
    pub safety_limits: f32,
    /// `stat`.
    pub stat: InterfaceStatistics,
}

/// `tFriRobotState`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    /// `power`: one bit per drive; non-zero means drives powered.
    pub power: u16,
    /// `control`: active control strategy.
    pub control: FriControl,
    /// `error`: drive error bits (an error powers the drives off).
    pub error: u16,
    /// `warning`: drive warning bits.
    pub warning: u16,
    /// `temperature`: drive temperatures (°C assumed; unit not documented).
    pub temperature: [f32; 7],
}

/// `tFriRobotData`. Joint arrays are ordered A1, A2, E1, A3, A4, A5, A6. Frames are 3x4
/// row-major (see [`crate::geometry`]); rotational rows/components are ordered Z, Y, X.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotData {
    /// `msrJntPos`: measured joint angles, rad.
    pub msr_jnt_pos: [f32; 7],
    /// `msrCartPos`: measured TCP frame (m) in `$stiffness.base`, tool `$stiffness.tool`.
    pub msr_cart_pos: [f32; 12],
    /// `cmdJntPos`: commanded joint angles before FRI, rad.
    pub cmd_jnt_pos: [f32; 7],
    /// `cmdJntPosFriOffset`: commanded joint offset due to FRI, rad.
    pub cmd_jnt_pos_fri_offset: [f32; 7],
    /// `cmdCartPos`: commanded frame before FRI.
    pub cmd_cart_pos: [f32; 12],
    /// `cmdCartPosFriOffset`: commanded frame offset due to FRI (composition undocumented).
    pub cmd_cart_pos_fri_offset: [f32; 12],
    /// `msrJntTrq`: measured joint torques, Nm.
    pub msr_jnt_trq: [f32; 7],
    /// `estExtJntTrq`: estimated external joint torques, Nm.
    pub est_ext_jnt_trq: [f32; 7],
    /// `estExtTcpFT`: estimated external TCP wrench `[Fx, Fy, Fz, Tz, Ty, Tx]`, N / Nm, task frame.
    pub est_ext_tcp_ft: [f32; 6],
    /// `jacobian`: 6x7 row-major, rows X, Y, Z, RZ, RY, RX, task frame.
    pub jacobian: [f32; 42],
    /// `massMatrix`: 7x7 joint-space mass matrix, row-major.
    pub mass_matrix: [f32; 49],
    /// `gravity`: gravity joint torques, Nm (the header's "m/s^2" is taken as a slip).
    pub gravity: [f32; 7],
}

impl Default for RobotData {
    fn default() -> Self {
        Self {
            msr_jnt_pos: [0.0; 7],
            msr_cart_pos: [0.0; 12],
            cmd_jnt_pos: [0.0; 7],
            cmd_jnt_pos_fri_offset: [0.0; 7],
            cmd_cart_pos: [0.0; 12],
            cmd_cart_pos_fri_offset: [0.0; 12],
            msr_jnt_trq: [0.0; 7],
            est_ext_jnt_trq: [0.0; 7],
            est_ext_tcp_ft: [0.0; 6],
            jacobian: [0.0; 42],
            mass_matrix: [0.0; 49],
            gravity: [0.0; 7],
        }
    }
}

/// A parsed measurement datagram, every field of `tFriMsrData`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Sequence counters (`packetSize` and `datagramId` are implied).
    pub head: Header,
    /// `$FRI_TO_*` values written by the KRL program.
    pub krl: KrlData,
    /// Interface state and statistics.
    pub intf: InterfaceState,
    /// Drive state.
    pub robot: RobotState,
    /// Measured and commanded data.
    pub data: RobotData,
}

impl Measurement {
    /// Size on the wire, bytes.
    pub const SIZE: usize = MSR_SIZE;

    /// Parses one UDP payload. The length must be exactly 916 bytes, `datagramId` 0x2006,
    /// `packetSize` 916, and `intf.state`, `intf.quality`, `robot.control` known values.
    pub fn parse(bytes: &[u8]) -> Result<Self, FriError> {
        let head = check_header(bytes, DatagramKind::Measurement, MSR_SIZE, MSR_DATAGRAM_ID)?;
        let b: &[u8] = as_array::<MSR_SIZE>(bytes, DatagramKind::Measurement)?;
        let intf = InterfaceState {
            timestamp: get_f32(b, field::INTF_TIMESTAMP),
            state: FriState::from_wire(get_u16(b, field::INTF_STATE))?,
            quality: FriQuality::from_wire(get_u16(b, field::INTF_QUALITY))?,
            desired_msr_sample_time: get_f32(b, field::INTF_DESIRED_MSR_SAMPLE_TIME),
            desired_cmd_sample_time: get_f32(b, field::INTF_DESIRED_CMD_SAMPLE_TIME),
            safety_limits: get_f32(b, field::INTF_SAFETY_LIMITS),
            stat: InterfaceStatistics {
                answer_rate: get_f32(b, field::INTF_STAT_ANSWER_RATE),
                latency: get_f32(b, field::INTF_STAT_LATENCY),
                jitter: get_f32(b, field::INTF_STAT_JITTER),
                miss_rate: get_f32(b, field::INTF_STAT_MISS_RATE),
                miss_counter: get_u32(b, field::INTF_STAT_MISS_COUNTER),
            },
        };
        let robot = RobotState {
            power: get_u16(b, field::ROBOT_POWER),
            control: FriControl::from_wire(get_u16(b, field::ROBOT_CONTROL))?,
            error: get_u16(b, field::ROBOT_ERROR),
            warning: get_u16(b, field::ROBOT_WARNING),
            temperature: get_f32s(b, field::ROBOT_TEMPERATURE),
        };
        let data = RobotData {
            msr_jnt_pos: get_f32s(b, field::DATA_MSR_JNT_POS),
            msr_cart_pos: get_f32s(b, field::DATA_MSR_CART_POS),
            cmd_jnt_pos: get_f32s(b, field::DATA_CMD_JNT_POS),
            cmd_jnt_pos_fri_offset: get_f32s(b, field::DATA_CMD_JNT_POS_FRI_OFFSET),
            cmd_cart_pos: get_f32s(b, field::DATA_CMD_CART_POS),
            cmd_cart_pos_fri_offset: get_f32s(b, field::DATA_CMD_CART_POS_FRI_OFFSET),
            msr_jnt_trq: get_f32s(b, field::DATA_MSR_JNT_TRQ),
            est_ext_jnt_trq: get_f32s(b, field::DATA_EST_EXT_JNT_TRQ),
            est_ext_tcp_ft: get_f32s(b, field::DATA_EST_EXT_TCP_FT),
            jacobian: get_f32s(b, field::DATA_JACOBIAN),
            mass_matrix: get_f32s(b, field::DATA_MASS_MATRIX),
            gravity: get_f32s(b, field::DATA_GRAVITY),
        };
        Ok(Self {
            head,
            krl: get_krl(b),
            intf,
            robot,
            data,
        })
    }

    /// Writes the datagram into the first 916 bytes of `out` (KRC side, emulator) and returns 916.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, FriError> {
        let b = out_slice(out, MSR_SIZE)?;
        put_header(b, &self.head, MSR_SIZE, MSR_DATAGRAM_ID);
        put_krl(b, &self.krl);
        let intf = &self.intf;
        put_u32(b, field::INTF_TIMESTAMP, intf.timestamp.to_bits());
        put_u16(b, field::INTF_STATE, intf.state.to_wire());
        put_u16(b, field::INTF_QUALITY, intf.quality.to_wire());
        put_u32(
            b,
            field::INTF_DESIRED_MSR_SAMPLE_TIME,
            intf.desired_msr_sample_time.to_bits(),
        );
        put_u32(
            b,
            field::INTF_DESIRED_CMD_SAMPLE_TIME,
            intf.desired_cmd_sample_time.to_bits(),
        );
        put_u32(b, field::INTF_SAFETY_LIMITS, intf.safety_limits.to_bits());
        put_u32(
            b,
            field::INTF_STAT_ANSWER_RATE,
            intf.stat.answer_rate.to_bits(),
        );
        put_u32(b, field::INTF_STAT_LATENCY, intf.stat.latency.to_bits());
        put_u32(b, field::INTF_STAT_JITTER, intf.stat.jitter.to_bits());
        put_u32(b, field::INTF_STAT_MISS_RATE, intf.stat.miss_rate.to_bits());
        put_u32(b, field::INTF_STAT_MISS_COUNTER, intf.stat.miss_counter);
        let robot = &self.robot;
        put_u16(b, field::ROBOT_POWER, robot.power);
        put_u16(b, field::ROBOT_CONTROL, robot.control.to_wire());
        put_u16(b, field::ROBOT_ERROR, robot.error);
        put_u16(b, field::ROBOT_WARNING, robot.warning);
        put_f32s(b, field::ROBOT_TEMPERATURE, &robot.temperature);
        let d = &self.data;
        put_f32s(b, field::DATA_MSR_JNT_POS, &d.msr_jnt_pos);
        put_f32s(b, field::DATA_MSR_CART_POS, &d.msr_cart_pos);
        put_f32s(b, field::DATA_CMD_JNT_POS, &d.cmd_jnt_pos);
        put_f32s(
            b,
            field::DATA_CMD_JNT_POS_FRI_OFFSET,
            &d.cmd_jnt_pos_fri_offset,
        );
        put_f32s(b, field::DATA_CMD_CART_POS, &d.cmd_cart_pos);
        put_f32s(
            b,
            field::DATA_CMD_CART_POS_FRI_OFFSET,
            &d.cmd_cart_pos_fri_offset,
        );
        put_f32s(b, field::DATA_MSR_JNT_TRQ, &d.msr_jnt_trq);
        put_f32s(b, field::DATA_EST_EXT_JNT_TRQ, &d.est_ext_jnt_trq);
        put_f32s(b, field::DATA_EST_EXT_TCP_FT, &d.est_ext_tcp_ft);
        put_f32s(b, field::DATA_JACOBIAN, &d.jacobian);
        put_f32s(b, field::DATA_MASS_MATRIX, &d.mass_matrix);
        put_f32s(b, field::DATA_GRAVITY, &d.gravity);
        Ok(MSR_SIZE)
    }

    /// True when the KRC follows commands: command mode with drives powered. Outside this the
    /// remote must mirror (docs/protocols.md, "Modes, mirroring, entry and fallback").
    pub fn is_commanding(&self) -> bool {
        self.intf.state == FriState::Command && self.robot.power != 0
    }

    /// Stanford's "machine OK": commanding and no drive error.
    pub fn is_machine_ok(&self) -> bool {
        self.is_commanding() && self.robot.error == 0
    }

    /// `desiredCmdSampleTime`, s: the controller's time step.
    pub fn sample_time_s(&self) -> f64 {
        f64::from(self.intf.desired_cmd_sample_time)
    }

    /// `msrJntPos`, rad.
    pub fn measured_joint_positions(&self) -> [f64; 7] {
        self.data.msr_jnt_pos.map(f64::from)
    }

    /// The position the KRC currently commands: `cmdJntPos + cmdJntPosFriOffset`, rad, summed
    /// in f32 as sent back when mirroring.
    pub fn commanded_joint_positions_f32(&self) -> [f32; 7] {
        let d = &self.data;
        core::array::from_fn(|i| d.cmd_jnt_pos[i] + d.cmd_jnt_pos_fri_offset[i])
    }

    /// [`Self::commanded_joint_positions_f32`] as f64, rad.
    pub fn commanded_joint_positions(&self) -> [f64; 7] {
        self.commanded_joint_positions_f32().map(f64::from)
    }

    /// `msrJntTrq`, Nm.
    pub fn measured_joint_torques(&self) -> [f64; 7] {
        self.data.msr_jnt_trq.map(f64::from)
    }

    /// `estExtJntTrq`, Nm.
    pub fn estimated_external_joint_torques(&self) -> [f64; 7] {
        self.data.est_ext_jnt_trq.map(f64::from)
    }

    /// `estExtTcpFT` reordered to `[Fx, Fy, Fz, Tx, Ty, Tz]`, N / Nm, task frame.
    pub fn estimated_tcp_wrench_xyz(&self) -> [f64; 6] {
        zyx_to_xyz(&self.data.est_ext_tcp_ft)
    }

    /// `msrCartPos` as a homogeneous 4x4 matrix (m).
    pub fn measured_pose(&self) -> Matrix4<f64> {
        frame_to_matrix4(&self.data.msr_cart_pos)
    }

    /// `cmdCartPos` as a homogeneous 4x4 matrix (m).
    pub fn commanded_pose(&self) -> Matrix4<f64> {
        frame_to_matrix4(&self.data.cmd_cart_pos)
    }

    /// `jacobian` with rows reordered to `[vx, vy, vz, wx, wy, wz]`.
    pub fn jacobian_xyz(&self) -> SMatrix<f64, 6, 7> {
        jacobian_xyz(&self.data.jacobian)
    }

    /// `massMatrix` as a 7x7 matrix.
    pub fn mass_matrix(&self) -> SMatrix<f64, 7, 7> {
        mass_matrix(&self.data.mass_matrix)
    }
}
