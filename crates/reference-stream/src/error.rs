//! The crate's single error type. Small and `Copy` so a real-time receiver can return it by
//! value without allocating; every variant names what is wrong.

use core::fmt;

use crate::wire::SAMPLE_LEN;

/// A floating-point field of the sample, for [`WireError::NonFinite`]. Displayed as the field
/// is named in the format table (`docs/protocols.md`, part 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Field {
    /// `time`, offset 16, one `f64`, s.
    Time,
    /// `translation`, offset 24, three `f64`, m.
    Translation,
    /// `rotation`, offset 48, four `f64` (w, x, y, z).
    Rotation,
    /// `angular velocity`, offset 80, three `f64`, rad/s.
    AngularVelocity,
    /// `linear velocity`, offset 104, three `f64`, m/s.
    LinearVelocity,
}

impl Field {
    /// The field's name as in the format table.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Time => "time",
            Self::Translation => "translation",
            Self::Rotation => "rotation",
            Self::AngularVelocity => "angular velocity",
            Self::LinearVelocity => "linear velocity",
        }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Four bytes shown as an escaped byte string (`b"DQRS"`, `b"\x00\xff.."`), without heap.
#[derive(Debug, Clone, Copy)]
struct Ascii4([u8; 4]);

impl fmt::Display for Ascii4 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("b\"")?;
        for b in self.0 {
            for c in core::ascii::escape_default(b) {
                fmt::Write::write_char(f, char::from(c))?;
            }
        }
        f.write_str("\"")
    }
}

/// Everything that can go wrong parsing or emitting a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// The datagram is not exactly [`SAMPLE_LEN`] (128) bytes long.
    #[error("reference sample: {len} bytes, exactly {SAMPLE_LEN} expected")]
    Length {
        /// Bytes received.
        len: usize,
    },
    /// Bytes 0..4 are not the magic `DQRS`.
    #[error("reference sample: magic is {}, expected b\"DQRS\"", Ascii4(*found))]
    Magic {
        /// The four bytes found.
        found: [u8; 4],
    },
    /// The version (bytes 4..6) is not the one this crate speaks ([`crate::VERSION`]).
    #[error(
        "reference sample: version {found}, only version {} is understood",
        crate::VERSION
    )]
    Version {
        /// The version found.
        found: u16,
    },
    /// The flags (bytes 6..8) have bits set other than bit 0 (twist present).
    #[error("reference sample: flags {found:#06x} have unknown bits set (only 0x0001 is defined)")]
    Flags {
        /// The whole flags word found.
        found: u16,
    },
    /// The reserved word (bytes 12..16) is not zero.
    #[error("reference sample: reserved word is {found:#010x}, must be 0")]
    Reserved {
        /// The word found.
        found: u32,
    },
    /// A floating-point field holds a NaN or an infinity.
    #[error("reference sample: {field} is not finite")]
    NonFinite {
        /// The field with the first non-finite value (in wire order).
        field: Field,
    },
    /// Flag bit 0 is clear (no twist) but bytes 80..128 are not all zero.
    #[error("reference sample: twist bytes 80..128 are not zero but the twist flag is clear")]
    TwistWithoutFlag,
    /// The output buffer is shorter than [`SAMPLE_LEN`] (128) bytes.
    #[error("reference sample: output buffer of {len} bytes, {SAMPLE_LEN} needed")]
    Buffer {
        /// Bytes available.
        len: usize,
    },
}
