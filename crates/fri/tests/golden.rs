//! Golden bytes: packets built field by field at the offsets of `friComm.h` (docs/protocols.md;
//! written out literally here, independent of the crate's `field` module), then parsed and
//! emitted.

use fri::{
    CmdFlags, Command, DatagramKind, FriControl, FriError, FriQuality, FriState, Header, KrlData,
    Measurement, RobotCommand,
};

fn put_u16(b: &mut [u8], off: usize, v: u16) {
    b[off..off + 2].copy_from_slice(&v.to_le_bytes());
}
fn put_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}
fn put_f32(b: &mut [u8], off: usize, v: f32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}
/// Distinct value for array element `i` of the field starting at `off`.
fn val(off: usize, i: usize) -> f32 {
    off as f32 + i as f32 / 100.0
}
fn put_arr(b: &mut [u8], off: usize, n: usize) {
    for i in 0..n {
        put_f32(b, off + 4 * i, val(off, i));
    }
}
fn arr<const N: usize>(off: usize) -> [f32; N] {
    core::array::from_fn(|i| val(off, i))
}

fn krl_fields(b: &mut [u8]) {
    put_arr(b, 8, 16); // krl.realData
    for i in 0..16 {
        put_u32(b, 72 + 4 * i, (-(i as i32) * 1000 - 7) as u32); // krl.intData
    }
    put_u16(b, 136, 0xA5C3); // krl.boolData
    put_u16(b, 138, 0x0102); // krl.fill
}

fn expected_krl() -> KrlData {
    KrlData {
        real: arr(8),
        int: core::array::from_fn(|i| -(i as i32) * 1000 - 7),
        bools: 0xA5C3,
        fill: 0x0102,
    }
}

fn golden_msr() -> [u8; 916] {
    let mut b = [0u8; 916];
    put_u16(&mut b, 0, 0x1234); // head.sendSeqCount
    put_u16(&mut b, 2, 0xFFFE); // head.reflSeqCount
    put_u16(&mut b, 4, 916); // head.packetSize
    put_u16(&mut b, 6, 0x2006); // head.datagramId
    krl_fields(&mut b);
    put_f32(&mut b, 140, 1234.5); // intf.timestamp
    put_u16(&mut b, 144, 2); // intf.state = CMD
    put_u16(&mut b, 146, 3); // intf.quality = PERFECT
    put_f32(&mut b, 148, 0.002); // desiredMsrSampleTime
    put_f32(&mut b, 152, 0.004); // desiredCmdSampleTime
    put_f32(&mut b, 156, 1.0); // safetyLimits
    put_f32(&mut b, 160, 0.99); // stat.answerRate
    put_f32(&mut b, 164, 0.0003); // stat.latency
    put_f32(&mut b, 168, 0.00001); // stat.jitter
    put_f32(&mut b, 172, 0.01); // stat.missRate
    put_u32(&mut b, 176, 0xDEAD_BEEF); // stat.missCounter
    put_u16(&mut b, 180, 0x007F); // robot.power
    put_u16(&mut b, 182, 3); // robot.control = JNT_IMP
    put_u16(&mut b, 184, 0x0005); // robot.error
    put_u16(&mut b, 186, 0x0040); // robot.warning
    put_arr(&mut b, 188, 7); // robot.temperature
    for (off, n) in [
        (216, 7),  // msrJntPos
        (244, 12), // msrCartPos
        (292, 7),  // cmdJntPos
        (320, 7),  // cmdJntPosFriOffset
        (348, 12), // cmdCartPos
        (396, 12), // cmdCartPosFriOffset
        (444, 7),  // msrJntTrq
        (472, 7),  // estExtJntTrq
        (500, 6),  // estExtTcpFT
        (524, 42), // jacobian
        (692, 49), // massMatrix
        (888, 7),  // gravity
    ] {
        put_arr(&mut b, off, n);
    }
    b
}

fn golden_cmd() -> [u8; 376] {
    let mut b = [0u8; 376];
    put_u16(&mut b, 0, 0xFFFF); // head.sendSeqCount
    put_u16(&mut b, 2, 0x1234); // head.reflSeqCount
    put_u16(&mut b, 4, 376); // head.packetSize
    put_u16(&mut b, 6, 0x1005); // head.datagramId
    krl_fields(&mut b);
    put_u32(&mut b, 140, 0x0035); // cmd.cmdFlags
    for (off, n) in [
        (144, 7),  // jntPos
        (172, 12), // cartPos
        (220, 7),  // addJntTrq
        (248, 6),  // addTcpFT
        (272, 7),  // jntStiffness
        (300, 7),  // jntDamping
        (328, 6),  // cartStiffness
        (352, 6),  // cartDamping
    ] {
        put_arr(&mut b, off, n);
    }
    b
}

fn expected_cmd() -> Command {
    Command {
        head: Header {
            send_seq_count: 0xFFFF,
            refl_seq_count: 0x1234,
        },
        krl: expected_krl(),
        cmd: RobotCommand {
            flags: CmdFlags::from_bits_retain(0x0035),
            jnt_pos: arr(144),
            cart_pos: arr(172),
            add_jnt_trq: arr(220),
            add_tcp_ft: arr(248),
            jnt_stiffness: arr(272),
            jnt_damping: arr(300),
            cart_stiffness: arr(328),
            cart_damping: arr(352),
        },
    }
}

#[test]
fn byte_order_self_test() {
    // friComm.h: u32 0x40490FDB is DB 0F 49 40 and reads as ~pi.
    let mut b = golden_msr();
    b[216..220].copy_from_slice(&[0xDB, 0x0F, 0x49, 0x40]);
    let m = Measurement::parse(&b).expect("valid");
    assert_eq!(m.data.msr_jnt_pos[0].to_bits(), 0x4049_0FDB);
    assert!((m.data.msr_jnt_pos[0] - core::f32::consts::PI).abs() < 1e-6);
}

#[test]
fn parse_golden_measurement() {
    let m = Measurement::parse(&golden_msr()).expect("golden MSR parses");
    assert_eq!(m.head.send_seq_count, 0x1234);
    assert_eq!(m.head.refl_seq_count, 0xFFFE);
    assert_eq!(m.krl, expected_krl());
    assert!(m.krl.bool(0) && m.krl.bool(1) && !m.krl.bool(2) && m.krl.bool(15));
    assert_eq!(m.intf.timestamp, 1234.5);
    assert_eq!(m.intf.state, FriState::Command);
    assert_eq!(m.intf.quality, FriQuality::Perfect);
    assert_eq!(m.intf.desired_msr_sample_time, 0.002);
    assert_eq!(m.intf.desired_cmd_sample_time, 0.004);
    assert_eq!(m.intf.safety_limits, 1.0);
    assert_eq!(m.intf.stat.answer_rate, 0.99);
    assert_eq!(m.intf.stat.latency, 0.0003);
    assert_eq!(m.intf.stat.jitter, 0.00001);
    assert_eq!(m.intf.stat.miss_rate, 0.01);
    assert_eq!(m.intf.stat.miss_counter, 0xDEAD_BEEF);
    assert_eq!(m.robot.power, 0x007F);
    assert_eq!(m.robot.control, FriControl::JointImpedance);
    assert_eq!(m.robot.error, 0x0005);
    assert_eq!(m.robot.warning, 0x0040);
    assert_eq!(m.robot.temperature, arr::<7>(188));
    let d = &m.data;
    assert_eq!(d.msr_jnt_pos, arr::<7>(216));
    assert_eq!(d.msr_cart_pos, arr::<12>(244));
    assert_eq!(d.cmd_jnt_pos, arr::<7>(292));
    assert_eq!(d.cmd_jnt_pos_fri_offset, arr::<7>(320));
    assert_eq!(d.cmd_cart_pos, arr::<12>(348));
    assert_eq!(d.cmd_cart_pos_fri_offset, arr::<12>(396));
    assert_eq!(d.msr_jnt_trq, arr::<7>(444));
    assert_eq!(d.est_ext_jnt_trq, arr::<7>(472));
    assert_eq!(d.est_ext_tcp_ft, arr::<6>(500));
    assert_eq!(d.jacobian, arr::<42>(524));
    assert_eq!(d.mass_matrix, arr::<49>(692));
    assert_eq!(d.gravity, arr::<7>(888));

    // Controller-facing accessors.
    assert_eq!(m.sample_time_s(), f64::from(0.004f32));
    assert!(m.is_commanding());
    assert!(!m.is_machine_ok()); // robot.error != 0
    let q_cmd = m.commanded_joint_positions();
    assert_eq!(q_cmd[2], f64::from(val(292, 2) + val(320, 2)));
    let w = m.estimated_tcp_wrench_xyz(); // wire: Fx Fy Fz Tz Ty Tx
    assert_eq!(w[3], f64::from(val(500, 5)));
    assert_eq!(w[5], f64::from(val(500, 3)));
    let pose = m.measured_pose();
    assert_eq!(pose[(0, 3)], f64::from(val(244, 3)));
    assert_eq!(pose[(2, 0)], f64::from(val(244, 8)));
    assert_eq!(m.jacobian_xyz()[(3, 0)], f64::from(val(524, 35))); // RX row (5) -> wx
    assert_eq!(m.mass_matrix()[(6, 6)], f64::from(val(692, 48)));
}

#[test]
fn emit_golden_measurement() {
    let golden = golden_msr();
    let m = Measurement::parse(&golden).expect("valid");
    let mut out = [0u8; 1000];
    assert_eq!(m.emit(&mut out), Ok(916));
    assert_eq!(&out[..916], &golden[..]);
    assert!(
        out[916..].iter().all(|&b| b == 0),
        "emit writes only 916 bytes"
    );
}

#[test]
fn parse_and_emit_golden_command() {
    let golden = golden_cmd();
    assert_eq!(Command::parse(&golden), Ok(expected_cmd()));
    let mut out = [0u8; 376];
    assert_eq!(expected_cmd().emit(&mut out), Ok(376));
    assert_eq!(out, golden);
}

#[test]
fn truncated_and_oversize_input() {
    let msr = golden_msr();
    for len in [0, 1, 7] {
        assert_eq!(
            Measurement::parse(&msr[..len]),
            Err(FriError::Truncated {
                datagram: DatagramKind::Measurement,
                expected: 916,
                actual: len
            })
        );
    }
    for len in [8, 375, 376, 915] {
        assert!(matches!(
            Measurement::parse(&msr[..len]),
            Err(FriError::Truncated { actual, .. }) if actual == len
        ));
    }
    let mut long = [0u8; 1200];
    long[..916].copy_from_slice(&msr);
    assert_eq!(
        Measurement::parse(&long[..917]),
        Err(FriError::Oversize {
            datagram: DatagramKind::Measurement,
            expected: 916,
            actual: 917
        })
    );
    let cmd = golden_cmd();
    assert!(matches!(
        Command::parse(&cmd[..375]),
        Err(FriError::Truncated {
            datagram: DatagramKind::Command,
            expected: 376,
            actual: 375
        })
    ));
    let mut long_cmd = [0u8; 377];
    long_cmd[..376].copy_from_slice(&cmd);
    assert!(matches!(
        Command::parse(&long_cmd),
        Err(FriError::Oversize {
            expected: 376,
            actual: 377,
            ..
        })
    ));
}

#[test]
fn wrong_id_and_size_field() {
    // A command given to the measurement parser is named by its id.
    assert_eq!(
        Measurement::parse(&golden_cmd()),
        Err(FriError::WrongDatagramId {
            datagram: DatagramKind::Measurement,
            expected: 0x2006,
            actual: 0x1005
        })
    );
    assert!(matches!(
        Command::parse(&golden_msr()),
        Err(FriError::WrongDatagramId {
            expected: 0x1005,
            actual: 0x2006,
            ..
        })
    ));
    let mut b = golden_msr();
    put_u16(&mut b, 4, 915);
    assert_eq!(
        Measurement::parse(&b),
        Err(FriError::WrongPacketSize {
            datagram: DatagramKind::Measurement,
            expected: 916,
            actual: 915
        })
    );
    let mut c = golden_cmd();
    put_u16(&mut c, 4, 916);
    assert!(matches!(
        Command::parse(&c),
        Err(FriError::WrongPacketSize { actual: 916, .. })
    ));
}

#[test]
fn invalid_enums_name_the_field() {
    for (off, value, field) in [
        (144, 3u16, "intf.state"),
        (144, 0xFFFF, "intf.state"), // FRI_STATE_INVALID = -1
        (146, 4, "intf.quality"),
        (182, 9, "robot.control"),
    ] {
        let mut b = golden_msr();
        put_u16(&mut b, off, value);
        assert_eq!(
            Measurement::parse(&b),
            Err(FriError::InvalidEnum { field, value })
        );
    }
}

#[test]
fn emit_into_small_buffer_fails_typed() {
    let m = Measurement::parse(&golden_msr()).expect("valid");
    let mut small = [0u8; 915];
    assert_eq!(
        m.emit(&mut small),
        Err(FriError::BufferTooSmall {
            needed: 916,
            actual: 915
        })
    );
    assert!(small.iter().all(|&b| b == 0), "nothing written on error");
    let mut small_cmd = [0u8; 100];
    assert!(matches!(
        expected_cmd().emit(&mut small_cmd),
        Err(FriError::BufferTooSmall {
            needed: 376,
            actual: 100
        })
    ));
}

#[test]
fn garbage_never_panics() {
    // Deterministic xorshift garbage of many lengths, with and without a valid header.
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut buf = [0u8; 1024];
    for round in 0..4000 {
        for byte in buf.iter_mut() {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            *byte = state as u8;
        }
        let len = (state as usize) % buf.len();
        if round % 2 == 0 && len >= 8 {
            put_u16(&mut buf, 4, len as u16);
            put_u16(&mut buf, 6, if round % 4 == 0 { 0x2006 } else { 0x1005 });
        }
        let _ = Measurement::parse(&buf[..len]);
        let _ = Command::parse(&buf[..len]);
        // Full-size garbage with a valid header: command always parses (no enums).
        put_u16(&mut buf, 4, 376);
        put_u16(&mut buf, 6, 0x1005);
        assert!(Command::parse(&buf[..376]).is_ok());
    }
}
