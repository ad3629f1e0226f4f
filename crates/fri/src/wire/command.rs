//! The command datagram `tFriCmdData` (376 bytes, remote -> KRC).

use super::{
    CMD_DATAGRAM_ID, CMD_SIZE, Header, KrlData, as_array, check_header, field, get_f32s, get_krl,
    get_u32, out_slice, put_f32s, put_header, put_krl, put_u32,
};
use crate::geometry::IDENTITY_FRAME;
use crate::{CmdFlags, DatagramKind, FriError};

/// `tFriRobotCommand`. Each array is used by the KRC only when its flag is set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotCommand {
    /// `cmdFlags`.
    pub flags: CmdFlags,
    /// `jntPos` (JNTPOS): absolute joint positions, rad, A1 A2 E1 A3 A4 A5 A6.
    pub jnt_pos: [f32; 7],
    /// `cartPos` (CARTPOS): 3x4 row-major frame, m.
    pub cart_pos: [f32; 12],
    /// `addJntTrq` (JNTTRQ): superposed joint torques, Nm.
    pub add_jnt_trq: [f32; 7],
    /// `addTcpFT` (TCPFT): superposed wrench `[Fx, Fy, Fz, Tz, Ty, Tx]`, N / Nm, task frame.
    pub add_tcp_ft: [f32; 6],
    /// `jntStiffness` (JNTSTIFF), Nm/rad.
    pub jnt_stiffness: [f32; 7],
    /// `jntDamping` (JNTDAMP), normalised (typ. 0.7).
    pub jnt_damping: [f32; 7],
    /// `cartStiffness` (CARTSTIFF) `[Cx, Cy, Cz, Ca(Rz), Cb(Ry), Cc(Rx)]`, N/m and Nm/rad.
    pub cart_stiffness: [f32; 6],
    /// `cartDamping` (CARTDAMP) `[Dx, Dy, Dz, Da, Db, Dc]`, normalised.
    pub cart_damping: [f32; 6],
}

impl Default for RobotCommand {
    /// Joint-position flags, zero positions and torques, identity frame, zero impedance.
    fn default() -> Self {
        Self {
            flags: CmdFlags::JNTPOS,
            jnt_pos: [0.0; 7],
            cart_pos: IDENTITY_FRAME,
            add_jnt_trq: [0.0; 7],
            add_tcp_ft: [0.0; 6],
            jnt_stiffness: [0.0; 7],
            jnt_damping: [0.0; 7],
            cart_stiffness: [0.0; 6],
            cart_damping: [0.0; 6],
        }
    }
}

/// A command datagram, every field of `tFriCmdData`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Sequence counters (`packetSize` and `datagramId` are implied).
    pub head: Header,
    /// `$FRI_FRM_*` values for the KRL program.
    pub krl: KrlData,
    /// The robot command.
    pub cmd: RobotCommand,
}

impl Command {
    /// Size on the wire, bytes.
    pub const SIZE: usize = CMD_SIZE;

    /// Parses one UDP payload (KRC side, emulator). The length must be exactly 376 bytes,
    /// `datagramId` 0x1005 and `packetSize` 376. cmdFlags are kept as received.
    pub fn parse(bytes: &[u8]) -> Result<Self, FriError> {
        let head = check_header(bytes, DatagramKind::Command, CMD_SIZE, CMD_DATAGRAM_ID)?;
        let b: &[u8] = as_array::<CMD_SIZE>(bytes, DatagramKind::Command)?;
        Ok(Self {
            head,
            krl: get_krl(b),
            cmd: RobotCommand {
                flags: CmdFlags::from_bits_retain(get_u32(b, field::CMD_CMD_FLAGS)),
                jnt_pos: get_f32s(b, field::CMD_JNT_POS),
                cart_pos: get_f32s(b, field::CMD_CART_POS),
                add_jnt_trq: get_f32s(b, field::CMD_ADD_JNT_TRQ),
                add_tcp_ft: get_f32s(b, field::CMD_ADD_TCP_FT),
                jnt_stiffness: get_f32s(b, field::CMD_JNT_STIFFNESS),
                jnt_damping: get_f32s(b, field::CMD_JNT_DAMPING),
                cart_stiffness: get_f32s(b, field::CMD_CART_STIFFNESS),
                cart_damping: get_f32s(b, field::CMD_CART_DAMPING),
            },
        })
    }

    /// Writes the datagram into the first 376 bytes of `out` and returns 376.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, FriError> {
        let b = out_slice(out, CMD_SIZE)?;
        put_header(b, &self.head, CMD_SIZE, CMD_DATAGRAM_ID);
        put_krl(b, &self.krl);
        let c = &self.cmd;
        put_u32(b, field::CMD_CMD_FLAGS, c.flags.bits());
        put_f32s(b, field::CMD_JNT_POS, &c.jnt_pos);
        put_f32s(b, field::CMD_CART_POS, &c.cart_pos);
        put_f32s(b, field::CMD_ADD_JNT_TRQ, &c.add_jnt_trq);
        put_f32s(b, field::CMD_ADD_TCP_FT, &c.add_tcp_ft);
        put_f32s(b, field::CMD_JNT_STIFFNESS, &c.jnt_stiffness);
        put_f32s(b, field::CMD_JNT_DAMPING, &c.jnt_damping);
        put_f32s(b, field::CMD_CART_STIFFNESS, &c.cart_stiffness);
        put_f32s(b, field::CMD_CART_DAMPING, &c.cart_damping);
        Ok(CMD_SIZE)
    }
}
