//! Shared builders for the session tests.
#![allow(dead_code)]

use fri::{Command, FriControl, FriQuality, FriState, Measurement, geometry::IDENTITY_FRAME};

/// Joint positions the KRC "commands" before FRI, rad.
pub(crate) const Q_KRL: [f32; 7] = [0.10, -0.20, 0.30, 1.20, -0.50, 0.60, -0.70];
/// FRI offset, rad.
pub(crate) const Q_OFFSET: [f32; 7] = [0.001, 0.002, -0.003, 0.004, 0.0, -0.001, 0.0005];

/// A measurement as a KRC would send it.
pub(crate) fn msr(
    seq: u16,
    refl: u16,
    state: FriState,
    quality: FriQuality,
    power: u16,
) -> Measurement {
    let mut m = Measurement::default();
    m.head.send_seq_count = seq;
    m.head.refl_seq_count = refl;
    m.intf.state = state;
    m.intf.quality = quality;
    m.intf.desired_msr_sample_time = 0.002;
    m.intf.desired_cmd_sample_time = 0.002;
    m.intf.safety_limits = 1.0;
    m.robot.power = power;
    m.robot.control = FriControl::Position;
    m.data.cmd_jnt_pos = Q_KRL;
    m.data.cmd_jnt_pos_fri_offset = Q_OFFSET;
    m.data.msr_jnt_pos = Q_KRL;
    m.data.msr_cart_pos = IDENTITY_FRAME;
    m.data.cmd_cart_pos = IDENTITY_FRAME;
    m
}

/// The mirrored command `cmdJntPos + cmdJntPosFriOffset`.
pub(crate) fn mirror() -> [f32; 7] {
    core::array::from_fn(|i| Q_KRL[i] + Q_OFFSET[i])
}

/// Parses what the session sent, checking length.
pub(crate) fn sent(buf: &[u8], len: usize) -> Command {
    assert_eq!(len, 376);
    Command::parse(&buf[..len]).expect("the session emits valid commands")
}
