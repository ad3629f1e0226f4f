//! Wire format of the two FRI 1.x datagrams of `friComm.h` (docs/protocols.md), as explicit
//! little-endian codecs: no `repr(C)` transmutes, no padding assumptions. Parsing checks the
//! header (size, `datagramId`, `packetSize`) and the enumerated fields; every float is kept bit
//! for bit, so `emit(parse(bytes)) == bytes` for every valid datagram.

mod command;
pub mod field;
mod measurement;

pub use command::{Command, RobotCommand};
pub use measurement::{InterfaceState, InterfaceStatistics, Measurement, RobotData, RobotState};

use crate::{DatagramKind, FriError};

/// Size of the measurement datagram `tFriMsrData`, bytes.
pub const MSR_SIZE: usize = 916;
/// Size of the command datagram `tFriCmdData`, bytes.
pub const CMD_SIZE: usize = 376;
/// `FRI_DATAGRAM_ID_MSR`.
pub const MSR_DATAGRAM_ID: u16 = 0x2006;
/// `FRI_DATAGRAM_ID_CMD`.
pub const CMD_DATAGRAM_ID: u16 = 0x1005;
/// Size of `tFriHeader`, bytes.
pub const HEADER_SIZE: usize = 8;

/// The two sequence counters of `tFriHeader`. `packetSize` and `datagramId` are not stored:
/// they are fixed per datagram, checked on parse and written on emit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Header {
    /// `head.sendSeqCount`: the sender's own counter, +1 (wrapping) per packet sent.
    pub send_seq_count: u16,
    /// `head.reflSeqCount`: the other side's `sendSeqCount` from the last packet received.
    pub refl_seq_count: u16,
}

/// `tFriKrlData`: the 16 reals, 16 ints and 16 bools exchanged with the KRL program.
///
/// Index `i` here is KRL index `i + 1` (`$FRI_TO_*[i+1]` in a measurement, `$FRI_FRM_*[i+1]` in
/// a command).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KrlData {
    /// `krl.realData` (`$FRI_TO_REA` / `$FRI_FRM_REA`).
    pub real: [f32; 16],
    /// `krl.intData` (`$FRI_TO_INT` / `$FRI_FRM_INT`).
    pub int: [i32; 16],
    /// `krl.boolData`: bit `i` is `$FRI_TO_BOOL[i+1]` / `$FRI_FRM_BOOL[i+1]`.
    pub bools: u16,
    /// `krl.fill`: padding, kept so that round trips are exact.
    pub fill: u16,
}

impl KrlData {
    /// Bool `i` (0-based, KRL index `i + 1`); false for `i >= 16`.
    pub fn bool(&self, i: usize) -> bool {
        i < 16 && self.bools & (1 << i) != 0
    }

    /// Sets bool `i` (0-based); ignored for `i >= 16`.
    pub fn set_bool(&mut self, i: usize, value: bool) {
        if i < 16 {
            let bit = 1u16 << i;
            if value {
                self.bools |= bit;
            } else {
                self.bools &= !bit;
            }
        }
    }
}

// Offsets are compile-time constants and every caller has checked the buffer length first, so
// the indexing below cannot fail (and the optimiser drops the bounds checks).
#[inline(always)]
fn get_u16(b: &[u8], off: usize) -> u16 {
    u16::from_le_bytes([b[off], b[off + 1]])
}

#[inline(always)]
fn get_u32(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes([b[off], b[off + 1], b[off + 2], b[off + 3]])
}

#[inline(always)]
fn get_f32(b: &[u8], off: usize) -> f32 {
    f32::from_bits(get_u32(b, off))
}

#[inline(always)]
fn get_words<const N: usize>(b: &[u8], off: usize) -> [u32; N] {
    // One range check, then a straight copy (a memcpy on little-endian targets).
    let mut out = [0u32; N];
    if let Some(src) = b.get(off..off + 4 * N) {
        for (dst, c) in out.iter_mut().zip(src.chunks_exact(4)) {
            *dst = u32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
    }
    out
}

#[inline(always)]
fn get_f32s<const N: usize>(b: &[u8], off: usize) -> [f32; N] {
    let mut out = [0.0f32; N];
    if let Some(src) = b.get(off..off + 4 * N) {
        for (dst, c) in out.iter_mut().zip(src.chunks_exact(4)) {
            *dst = f32::from_bits(u32::from_le_bytes([c[0], c[1], c[2], c[3]]));
        }
    }
    out
}

#[inline(always)]
fn put_u16(b: &mut [u8], off: usize, v: u16) {
    b[off..off + 2].copy_from_slice(&v.to_le_bytes());
}

#[inline(always)]
fn put_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

#[inline(always)]
fn put_words(b: &mut [u8], off: usize, v: impl ExactSizeIterator<Item = u32>) {
    if let Some(dst) = b.get_mut(off..off + 4 * v.len()) {
        for (d, x) in dst.chunks_exact_mut(4).zip(v) {
            d.copy_from_slice(&x.to_le_bytes());
        }
    }
}

#[inline(always)]
fn put_f32s(b: &mut [u8], off: usize, v: &[f32]) {
    put_words(b, off, v.iter().map(|x| x.to_bits()));
}

/// Checks length, `datagramId` and `packetSize`, and reads the sequence counters.
fn check_header(
    b: &[u8],
    datagram: DatagramKind,
    size: usize,
    id: u16,
) -> Result<Header, FriError> {
    if b.len() < HEADER_SIZE {
        return Err(FriError::Truncated {
            datagram,
            expected: size,
            actual: b.len(),
        });
    }
    // The id first: a datagram of the other kind is reported as such, not as a bad length.
    let actual_id = get_u16(b, field::HEAD_DATAGRAM_ID);
    if actual_id != id {
        return Err(FriError::WrongDatagramId {
            datagram,
            expected: id,
            actual: actual_id,
        });
    }
    if b.len() < size {
        return Err(FriError::Truncated {
            datagram,
            expected: size,
            actual: b.len(),
        });
    }
    if b.len() > size {
        return Err(FriError::Oversize {
            datagram,
            expected: size,
            actual: b.len(),
        });
    }
    let packet_size = get_u16(b, field::HEAD_PACKET_SIZE);
    if usize::from(packet_size) != size {
        return Err(FriError::WrongPacketSize {
            datagram,
            expected: size as u16,
            actual: packet_size,
        });
    }
    Ok(Header {
        send_seq_count: get_u16(b, field::HEAD_SEND_SEQ_COUNT),
        refl_seq_count: get_u16(b, field::HEAD_REFL_SEQ_COUNT),
    })
}

fn put_header(b: &mut [u8], head: &Header, size: usize, id: u16) {
    put_u16(b, field::HEAD_SEND_SEQ_COUNT, head.send_seq_count);
    put_u16(b, field::HEAD_REFL_SEQ_COUNT, head.refl_seq_count);
    put_u16(b, field::HEAD_PACKET_SIZE, size as u16);
    put_u16(b, field::HEAD_DATAGRAM_ID, id);
}

fn get_krl(b: &[u8]) -> KrlData {
    KrlData {
        real: get_f32s(b, field::KRL_REAL_DATA),
        int: get_words::<16>(b, field::KRL_INT_DATA).map(|x| x as i32),
        bools: get_u16(b, field::KRL_BOOL_DATA),
        fill: get_u16(b, field::KRL_FILL),
    }
}

fn put_krl(b: &mut [u8], krl: &KrlData) {
    put_f32s(b, field::KRL_REAL_DATA, &krl.real);
    put_words(b, field::KRL_INT_DATA, krl.int.iter().map(|&x| x as u32));
    put_u16(b, field::KRL_BOOL_DATA, krl.bools);
    put_u16(b, field::KRL_FILL, krl.fill);
}

/// The checked input as a fixed-size array, so the optimiser knows every offset is in range.
fn as_array<const N: usize>(b: &[u8], datagram: DatagramKind) -> Result<&[u8; N], FriError> {
    b.try_into().map_err(|_| FriError::Truncated {
        datagram,
        expected: N,
        actual: b.len(),
    })
}

/// Returns the first `size` bytes of `out`, or the error naming the shortfall.
fn out_slice(out: &mut [u8], size: usize) -> Result<&mut [u8], FriError> {
    let actual = out.len();
    out.get_mut(..size).ok_or(FriError::BufferTooSmall {
        needed: size,
        actual,
    })
}
