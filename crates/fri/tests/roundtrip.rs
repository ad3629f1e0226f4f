//! Property tests: emit -> parse -> emit is the identity (bit for bit, NaNs included), and any
//! byte pattern with a valid header and enums parses and re-emits unchanged.

use fri::{
    CmdFlags, Command, FriControl, FriQuality, FriState, Header, KrlData, Measurement, RobotCommand,
};
use proptest::prelude::*;

fn f32_bits() -> impl Strategy<Value = f32> {
    any::<u32>().prop_map(f32::from_bits)
}

fn f32s<const N: usize>() -> impl Strategy<Value = [f32; N]> {
    proptest::collection::vec(f32_bits(), N).prop_map(|v| core::array::from_fn(|i| v[i]))
}

fn krl() -> impl Strategy<Value = KrlData> {
    (f32s::<16>(), any::<[i32; 16]>(), any::<u16>(), any::<u16>()).prop_map(
        |(real, int, bools, fill)| KrlData {
            real,
            int,
            bools,
            fill,
        },
    )
}

fn header() -> impl Strategy<Value = Header> {
    (any::<u16>(), any::<u16>()).prop_map(|(s, r)| Header {
        send_seq_count: s,
        refl_seq_count: r,
    })
}

fn measurement() -> impl Strategy<Value = Measurement> {
    (
        (
            header(),
            krl(),
            0u16..3,
            0u16..4,
            0u16..4,
            any::<[u16; 3]>(),
            any::<u32>(),
        ),
        (
            f32s::<6>(),
            f32s::<4>(),
            f32s::<7>(),
            f32s::<7>(),
            f32s::<12>(),
            f32s::<12>(),
        ),
        (
            f32s::<42>(),
            f32s::<49>(),
            f32s::<7>(),
            f32s::<6>(),
            f32s::<12>(),
        ),
    )
        .prop_map(
            |(
                (head, krl, st, q, c, bits, miss),
                (i6, s4, t7, j7, f12a, f12b),
                (jac, mass, g, ft, f12c),
            )| {
                let mut m = Measurement {
                    head,
                    krl,
                    ..Measurement::default()
                };
                m.intf.timestamp = i6[0];
                m.intf.state = FriState::from_wire(st).expect("0..3");
                m.intf.quality = FriQuality::from_wire(q).expect("0..4");
                m.intf.desired_msr_sample_time = i6[1];
                m.intf.desired_cmd_sample_time = i6[2];
                m.intf.safety_limits = i6[3];
                m.intf.stat.answer_rate = s4[0];
                m.intf.stat.latency = s4[1];
                m.intf.stat.jitter = s4[2];
                m.intf.stat.miss_rate = s4[3];
                m.intf.stat.miss_counter = miss;
                m.robot.power = bits[0];
                m.robot.control = FriControl::from_wire(c).expect("0..4");
                m.robot.error = bits[1];
                m.robot.warning = bits[2];
                m.robot.temperature = t7;
                let d = &mut m.data;
                d.msr_jnt_pos = j7;
                d.msr_cart_pos = f12a;
                d.cmd_jnt_pos = t7;
                d.cmd_jnt_pos_fri_offset = g;
                d.cmd_cart_pos = f12b;
                d.cmd_cart_pos_fri_offset = f12c;
                d.msr_jnt_trq = j7;
                d.est_ext_jnt_trq = g;
                d.est_ext_tcp_ft = ft;
                d.jacobian = jac;
                d.mass_matrix = mass;
                d.gravity = t7;
                m
            },
        )
}

fn command() -> impl Strategy<Value = Command> {
    (
        header(),
        krl(),
        any::<u32>(),
        (f32s::<7>(), f32s::<12>(), f32s::<7>(), f32s::<6>()),
        (f32s::<7>(), f32s::<7>(), f32s::<6>(), f32s::<6>()),
    )
        .prop_map(
            |(head, krl, flags, (jp, cp, trq, ft), (ks, kd, cs, cd))| Command {
                head,
                krl,
                cmd: RobotCommand {
                    flags: CmdFlags::from_bits_retain(flags),
                    jnt_pos: jp,
                    cart_pos: cp,
                    add_jnt_trq: trq,
                    add_tcp_ft: ft,
                    jnt_stiffness: ks,
                    jnt_damping: kd,
                    cart_stiffness: cs,
                    cart_damping: cd,
                },
            },
        )
}

proptest! {
    #[test]
    fn measurement_round_trip(m in measurement()) {
        let mut a = [0u8; 916];
        prop_assert_eq!(m.emit(&mut a), Ok(916));
        let parsed = Measurement::parse(&a).expect("emitted MSR parses");
        let mut b = [0u8; 916];
        prop_assert_eq!(parsed.emit(&mut b), Ok(916));
        prop_assert_eq!(&a[..], &b[..]);
        prop_assert_eq!(parsed.head, m.head);
        prop_assert_eq!(parsed.intf.state, m.intf.state);
        prop_assert_eq!(parsed.data.jacobian.map(f32::to_bits), m.data.jacobian.map(f32::to_bits));
    }

    #[test]
    fn command_round_trip(c in command()) {
        let mut a = [0u8; 376];
        prop_assert_eq!(c.emit(&mut a), Ok(376));
        let parsed = Command::parse(&a).expect("emitted CMD parses");
        let mut b = [0u8; 376];
        prop_assert_eq!(parsed.emit(&mut b), Ok(376));
        prop_assert_eq!(&a[..], &b[..]);
        prop_assert_eq!(parsed.cmd.flags, c.cmd.flags);
        prop_assert_eq!(parsed.krl.int, c.krl.int);
    }

    #[test]
    fn valid_measurement_bytes_reemit_unchanged(
        body in proptest::collection::vec(any::<u8>(), 916),
        st in 0u16..3, q in 0u16..4, c in 0u16..4,
    ) {
        let mut b = body;
        b[4..6].copy_from_slice(&916u16.to_le_bytes());
        b[6..8].copy_from_slice(&0x2006u16.to_le_bytes());
        b[144..146].copy_from_slice(&st.to_le_bytes());
        b[146..148].copy_from_slice(&q.to_le_bytes());
        b[182..184].copy_from_slice(&c.to_le_bytes());
        let m = Measurement::parse(&b).expect("valid header and enums");
        let mut out = [0u8; 916];
        prop_assert_eq!(m.emit(&mut out), Ok(916));
        prop_assert_eq!(&out[..], &b[..]);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..1200)) {
        let _ = Measurement::parse(&bytes);
        let _ = Command::parse(&bytes);
    }
}
