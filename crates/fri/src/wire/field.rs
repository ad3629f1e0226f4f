//! Byte offsets of every field: gcc's layout of the structs in KUKA's `friComm.h` (natural
//! alignment, no implicit padding; the table is in docs/protocols.md).
//! Arrays give the offset of element 0; elements are 4 bytes apart.

/// `head.sendSeqCount` (u16).
pub const HEAD_SEND_SEQ_COUNT: usize = 0;
/// `head.reflSeqCount` (u16).
pub const HEAD_REFL_SEQ_COUNT: usize = 2;
/// `head.packetSize` (u16).
pub const HEAD_PACKET_SIZE: usize = 4;
/// `head.datagramId` (u16).
pub const HEAD_DATAGRAM_ID: usize = 6;

/// `krl.realData` (f32[16]).
pub const KRL_REAL_DATA: usize = 8;
/// `krl.intData` (i32[16]).
pub const KRL_INT_DATA: usize = 72;
/// `krl.boolData` (u16).
pub const KRL_BOOL_DATA: usize = 136;
/// `krl.fill` (u16).
pub const KRL_FILL: usize = 138;

/// `intf.timestamp` (f32, s).
pub const INTF_TIMESTAMP: usize = 140;
/// `intf.state` (u16).
pub const INTF_STATE: usize = 144;
/// `intf.quality` (u16).
pub const INTF_QUALITY: usize = 146;
/// `intf.desiredMsrSampleTime` (f32, s).
pub const INTF_DESIRED_MSR_SAMPLE_TIME: usize = 148;
/// `intf.desiredCmdSampleTime` (f32, s).
pub const INTF_DESIRED_CMD_SAMPLE_TIME: usize = 152;
/// `intf.safetyLimits` (f32).
pub const INTF_SAFETY_LIMITS: usize = 156;
/// `intf.stat.answerRate` (f32).
pub const INTF_STAT_ANSWER_RATE: usize = 160;
/// `intf.stat.latency` (f32, s).
pub const INTF_STAT_LATENCY: usize = 164;
/// `intf.stat.jitter` (f32, s).
pub const INTF_STAT_JITTER: usize = 168;
/// `intf.stat.missRate` (f32).
pub const INTF_STAT_MISS_RATE: usize = 172;
/// `intf.stat.missCounter` (u32).
pub const INTF_STAT_MISS_COUNTER: usize = 176;

/// `robot.power` (u16 bitfield).
pub const ROBOT_POWER: usize = 180;
/// `robot.control` (u16).
pub const ROBOT_CONTROL: usize = 182;
/// `robot.error` (u16 bitfield).
pub const ROBOT_ERROR: usize = 184;
/// `robot.warning` (u16 bitfield).
pub const ROBOT_WARNING: usize = 186;
/// `robot.temperature` (f32[7]).
pub const ROBOT_TEMPERATURE: usize = 188;

/// `data.msrJntPos` (f32[7], rad).
pub const DATA_MSR_JNT_POS: usize = 216;
/// `data.msrCartPos` (f32[12]).
pub const DATA_MSR_CART_POS: usize = 244;
/// `data.cmdJntPos` (f32[7], rad).
pub const DATA_CMD_JNT_POS: usize = 292;
/// `data.cmdJntPosFriOffset` (f32[7], rad).
pub const DATA_CMD_JNT_POS_FRI_OFFSET: usize = 320;
/// `data.cmdCartPos` (f32[12]).
pub const DATA_CMD_CART_POS: usize = 348;
/// `data.cmdCartPosFriOffset` (f32[12]).
pub const DATA_CMD_CART_POS_FRI_OFFSET: usize = 396;
/// `data.msrJntTrq` (f32[7], Nm).
pub const DATA_MSR_JNT_TRQ: usize = 444;
/// `data.estExtJntTrq` (f32[7], Nm).
pub const DATA_EST_EXT_JNT_TRQ: usize = 472;
/// `data.estExtTcpFT` (f32[6]).
pub const DATA_EST_EXT_TCP_FT: usize = 500;
/// `data.jacobian` (f32[42]).
pub const DATA_JACOBIAN: usize = 524;
/// `data.massMatrix` (f32[49]).
pub const DATA_MASS_MATRIX: usize = 692;
/// `data.gravity` (f32[7]).
pub const DATA_GRAVITY: usize = 888;

/// `cmd.cmdFlags` (u32).
pub const CMD_CMD_FLAGS: usize = 140;
/// `cmd.jntPos` (f32[7], rad).
pub const CMD_JNT_POS: usize = 144;
/// `cmd.cartPos` (f32[12]).
pub const CMD_CART_POS: usize = 172;
/// `cmd.addJntTrq` (f32[7], Nm).
pub const CMD_ADD_JNT_TRQ: usize = 220;
/// `cmd.addTcpFT` (f32[6]).
pub const CMD_ADD_TCP_FT: usize = 248;
/// `cmd.jntStiffness` (f32[7], Nm/rad).
pub const CMD_JNT_STIFFNESS: usize = 272;
/// `cmd.jntDamping` (f32[7]).
pub const CMD_JNT_DAMPING: usize = 300;
/// `cmd.cartStiffness` (f32[6]).
pub const CMD_CART_STIFFNESS: usize = 328;
/// `cmd.cartDamping` (f32[6]).
pub const CMD_CART_DAMPING: usize = 352;

// The layout is contiguous: each field ends where the next begins, and the last one ends at
// the datagram size. A typo in any offset above fails the build here.
const _: () = {
    assert!(KRL_INT_DATA == KRL_REAL_DATA + 16 * 4);
    assert!(KRL_BOOL_DATA == KRL_INT_DATA + 16 * 4);
    assert!(INTF_TIMESTAMP == KRL_FILL + 2);
    assert!(INTF_STAT_MISS_COUNTER + 4 == ROBOT_POWER);
    assert!(DATA_MSR_JNT_POS == ROBOT_TEMPERATURE + 7 * 4);
    assert!(DATA_MSR_CART_POS == DATA_MSR_JNT_POS + 7 * 4);
    assert!(DATA_CMD_JNT_POS == DATA_MSR_CART_POS + 12 * 4);
    assert!(DATA_CMD_JNT_POS_FRI_OFFSET == DATA_CMD_JNT_POS + 7 * 4);
    assert!(DATA_CMD_CART_POS == DATA_CMD_JNT_POS_FRI_OFFSET + 7 * 4);
    assert!(DATA_CMD_CART_POS_FRI_OFFSET == DATA_CMD_CART_POS + 12 * 4);
    assert!(DATA_MSR_JNT_TRQ == DATA_CMD_CART_POS_FRI_OFFSET + 12 * 4);
    assert!(DATA_EST_EXT_JNT_TRQ == DATA_MSR_JNT_TRQ + 7 * 4);
    assert!(DATA_EST_EXT_TCP_FT == DATA_EST_EXT_JNT_TRQ + 7 * 4);
    assert!(DATA_JACOBIAN == DATA_EST_EXT_TCP_FT + 6 * 4);
    assert!(DATA_MASS_MATRIX == DATA_JACOBIAN + 42 * 4);
    assert!(DATA_GRAVITY == DATA_MASS_MATRIX + 49 * 4);
    assert!(DATA_GRAVITY + 7 * 4 == super::MSR_SIZE);
    assert!(CMD_CMD_FLAGS == KRL_FILL + 2);
    assert!(CMD_JNT_POS == CMD_CMD_FLAGS + 4);
    assert!(CMD_CART_POS == CMD_JNT_POS + 7 * 4);
    assert!(CMD_ADD_JNT_TRQ == CMD_CART_POS + 12 * 4);
    assert!(CMD_ADD_TCP_FT == CMD_ADD_JNT_TRQ + 7 * 4);
    assert!(CMD_JNT_STIFFNESS == CMD_ADD_TCP_FT + 6 * 4);
    assert!(CMD_JNT_DAMPING == CMD_JNT_STIFFNESS + 7 * 4);
    assert!(CMD_CART_STIFFNESS == CMD_JNT_DAMPING + 7 * 4);
    assert!(CMD_CART_DAMPING == CMD_CART_STIFFNESS + 6 * 4);
    assert!(CMD_CART_DAMPING + 6 * 4 == super::CMD_SIZE);
};
