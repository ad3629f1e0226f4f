//! The sample datagram, version 1: 128 bytes, little-endian, IEEE-754 `f64`, no padding.
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | 4 x u8 | magic `DQRS` |
//! | 4 | u16 | version, 1 |
//! | 6 | u16 | flags: bit 0 twist present, every other bit 0 |
//! | 8 | u32 | sequence (wrapping, +1 per sample) |
//! | 12 | u32 | reserved, 0 |
//! | 16 | f64 | time, s, the sender's monotonic clock |
//! | 24 | 3 x f64 | translation x, y, z, m, tool point in the base frame |
//! | 48 | 4 x f64 | rotation w, x, y, z, unit quaternion, base frame |
//! | 80 | 3 x f64 | angular velocity x, y, z, rad/s, base frame |
//! | 104 | 3 x f64 | linear velocity x, y, z, m/s, base frame, of the tool point |

use crate::error::{Field, WireError};

/// Bytes 0..4 of every sample.
pub const MAGIC: [u8; 4] = *b"DQRS";
/// The only version this crate parses and emits. A new field means a new version.
pub const VERSION: u16 = 1;
/// Length of a sample datagram, bytes. Receive into at least `SAMPLE_LEN + 1` bytes so that
/// an oversize datagram is seen as oversize instead of silently truncated by the kernel.
pub const SAMPLE_LEN: usize = 128;
/// Flag bit 0: the angular and linear velocities are present.
pub const FLAG_TWIST: u16 = 0x0001;
/// Largest `| |q| - 1 |` of the rotation a receiver accepts (see
/// [`Sample::rotation_norm_error`]); beyond it the sample is refused, never normalised.
pub const MAX_ROTATION_NORM_ERROR: f64 = 1e-6;

/// Byte ranges of the fields.
pub mod field {
    use core::ops::Range;
    /// Magic `DQRS`.
    pub const MAGIC: Range<usize> = 0..4;
    /// Version (u16 LE).
    pub const VERSION: Range<usize> = 4..6;
    /// Flags (u16 LE).
    pub const FLAGS: Range<usize> = 6..8;
    /// Sequence (u32 LE).
    pub const SEQUENCE: Range<usize> = 8..12;
    /// Reserved (u32 LE, 0).
    pub const RESERVED: Range<usize> = 12..16;
    /// Time (f64 LE, s).
    pub const TIME: Range<usize> = 16..24;
    /// Translation x, y, z (3 x f64 LE, m).
    pub const TRANSLATION: Range<usize> = 24..48;
    /// Rotation w, x, y, z (4 x f64 LE).
    pub const ROTATION: Range<usize> = 48..80;
    /// Angular velocity x, y, z (3 x f64 LE, rad/s).
    pub const ANGULAR_VELOCITY: Range<usize> = 80..104;
    /// Linear velocity x, y, z (3 x f64 LE, m/s).
    pub const LINEAR_VELOCITY: Range<usize> = 104..128;
    /// The whole twist: all zero bytes when flag bit 0 is clear.
    pub const TWIST: Range<usize> = 80..128;
}

// The fields are contiguous and end at SAMPLE_LEN.
const _: () = {
    assert!(field::MAGIC.end == field::VERSION.start);
    assert!(field::VERSION.end == field::FLAGS.start);
    assert!(field::FLAGS.end == field::SEQUENCE.start);
    assert!(field::SEQUENCE.end == field::RESERVED.start);
    assert!(field::RESERVED.end == field::TIME.start);
    assert!(field::TIME.end == field::TRANSLATION.start);
    assert!(field::TRANSLATION.end - field::TRANSLATION.start == 3 * 8);
    assert!(field::TRANSLATION.end == field::ROTATION.start);
    assert!(field::ROTATION.end - field::ROTATION.start == 4 * 8);
    assert!(field::ROTATION.end == field::ANGULAR_VELOCITY.start);
    assert!(field::ANGULAR_VELOCITY.end == field::LINEAR_VELOCITY.start);
    assert!(field::LINEAR_VELOCITY.end == SAMPLE_LEN);
    assert!(field::TWIST.start == field::ANGULAR_VELOCITY.start);
    assert!(field::TWIST.end == SAMPLE_LEN);
};

/// Velocity of the desired pose, all in the robot base frame.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Twist {
    /// Angular velocity x, y, z, rad/s, base frame.
    pub angular_rad_s: [f64; 3],
    /// Linear velocity x, y, z of the tool point, m/s, base frame.
    pub linear_m_s: [f64; 3],
}

/// One desired pose of the tool point, as streamed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// +1 per sample, wrapping at 2^32; compare with [`crate::sequence_newer`].
    pub sequence: u32,
    /// Stamp on the sender's own monotonic clock, s (any epoch; finite).
    pub time_s: f64,
    /// Translation x, y, z of the tool point in the robot base frame, m.
    pub translation_m: [f64; 3],
    /// Rotation of the tool in the base frame, quaternion w, x, y, z. Either sign is the same
    /// rotation; it must be unit, and the parser does not normalise it (see
    /// [`Sample::rotation_norm_error`]).
    pub rotation: [f64; 4],
    /// The velocity of the pose, when the sender gives it (flag bit 0).
    pub twist: Option<Twist>,
}

fn f64_at(b: &[u8; SAMPLE_LEN], at: usize) -> f64 {
    let mut raw = [0u8; 8];
    raw.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(raw)
}

fn finite<const N: usize>(
    b: &[u8; SAMPLE_LEN],
    at: usize,
    field: Field,
) -> Result<[f64; N], WireError> {
    let v: [f64; N] = core::array::from_fn(|i| f64_at(b, at + 8 * i));
    check(&v, field)?;
    Ok(v)
}

fn check(values: &[f64], field: Field) -> Result<(), WireError> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(WireError::NonFinite { field })
    }
}

fn put(out: &mut [u8; SAMPLE_LEN], at: usize, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        out[at + 8 * i..at + 8 * i + 8].copy_from_slice(&v.to_le_bytes());
    }
}

impl Sample {
    /// Decodes one datagram of exactly [`SAMPLE_LEN`] bytes, checking in wire order.
    ///
    /// # Errors
    /// [`WireError::Length`], [`WireError::Magic`], [`WireError::Version`],
    /// [`WireError::Flags`] (unknown bits), [`WireError::Reserved`] (not 0),
    /// [`WireError::NonFinite`] (time, translation, rotation, and the twist when present),
    /// [`WireError::TwistWithoutFlag`] (twist bytes not all zero without flag bit 0).
    pub fn parse(bytes: &[u8]) -> Result<Self, WireError> {
        let Ok(b) = <&[u8; SAMPLE_LEN]>::try_from(bytes) else {
            return Err(WireError::Length { len: bytes.len() });
        };
        let magic = [b[0], b[1], b[2], b[3]];
        if magic != MAGIC {
            return Err(WireError::Magic { found: magic });
        }
        let version = u16::from_le_bytes([b[4], b[5]]);
        if version != VERSION {
            return Err(WireError::Version { found: version });
        }
        let flags = u16::from_le_bytes([b[6], b[7]]);
        if flags & !FLAG_TWIST != 0 {
            return Err(WireError::Flags { found: flags });
        }
        let sequence = u32::from_le_bytes([b[8], b[9], b[10], b[11]]);
        let reserved = u32::from_le_bytes([b[12], b[13], b[14], b[15]]);
        if reserved != 0 {
            return Err(WireError::Reserved { found: reserved });
        }
        let [time_s] = finite::<1>(b, field::TIME.start, Field::Time)?;
        let translation_m = finite(b, field::TRANSLATION.start, Field::Translation)?;
        let rotation = finite(b, field::ROTATION.start, Field::Rotation)?;
        let twist = if flags & FLAG_TWIST != 0 {
            Some(Twist {
                angular_rad_s: finite(b, field::ANGULAR_VELOCITY.start, Field::AngularVelocity)?,
                linear_m_s: finite(b, field::LINEAR_VELOCITY.start, Field::LinearVelocity)?,
            })
        } else if b[field::TWIST].iter().any(|&x| x != 0) {
            return Err(WireError::TwistWithoutFlag);
        } else {
            None
        };
        Ok(Self {
            sequence,
            time_s,
            translation_m,
            rotation,
            twist,
        })
    }

    /// Encodes the sample into the first [`SAMPLE_LEN`] bytes of `out` (bytes beyond are left
    /// alone) and returns [`SAMPLE_LEN`]. Without a twist the twist bytes are zero. Values are
    /// written bit for bit (a `-0.0` stays `-0.0`); the rotation is not normalised.
    ///
    /// # Errors
    /// [`WireError::Buffer`] if `out` is shorter than [`SAMPLE_LEN`];
    /// [`WireError::NonFinite`] if a value the receiver would refuse is NaN or infinite.
    /// Nothing is written on error.
    pub fn emit(&self, out: &mut [u8]) -> Result<usize, WireError> {
        let len = out.len();
        let Some(out) = out.first_chunk_mut::<SAMPLE_LEN>() else {
            return Err(WireError::Buffer { len });
        };
        check(&[self.time_s], Field::Time)?;
        check(&self.translation_m, Field::Translation)?;
        check(&self.rotation, Field::Rotation)?;
        if let Some(t) = &self.twist {
            check(&t.angular_rad_s, Field::AngularVelocity)?;
            check(&t.linear_m_s, Field::LinearVelocity)?;
        }
        let flags = if self.twist.is_some() { FLAG_TWIST } else { 0 };
        out[field::MAGIC].copy_from_slice(&MAGIC);
        out[field::VERSION].copy_from_slice(&VERSION.to_le_bytes());
        out[field::FLAGS].copy_from_slice(&flags.to_le_bytes());
        out[field::SEQUENCE].copy_from_slice(&self.sequence.to_le_bytes());
        out[field::RESERVED].fill(0);
        put(out, field::TIME.start, &[self.time_s]);
        put(out, field::TRANSLATION.start, &self.translation_m);
        put(out, field::ROTATION.start, &self.rotation);
        match &self.twist {
            Some(t) => {
                put(out, field::ANGULAR_VELOCITY.start, &t.angular_rad_s);
                put(out, field::LINEAR_VELOCITY.start, &t.linear_m_s);
            }
            None => out[field::TWIST].fill(0),
        }
        Ok(SAMPLE_LEN)
    }

    /// `| sqrt(w² + x² + y² + z²) - 1 |` of the rotation: 0 for a unit quaternion. Receivers
    /// refuse a sample above [`MAX_ROTATION_NORM_ERROR`]; nothing here normalises.
    #[must_use]
    pub fn rotation_norm_error(&self) -> f64 {
        let [w, x, y, z] = self.rotation;
        ((w * w + x * x + y * y + z * z).sqrt() - 1.0).abs()
    }
}
