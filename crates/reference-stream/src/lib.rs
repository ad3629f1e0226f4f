//! The streamed reference: a program sends desired poses of the tool point to the daemon,
//! one UDP datagram per sample, without sockets or clocks here.
//!
//! - [`Sample`]: one 128-byte datagram (magic `DQRS`, version 1, little-endian): sequence,
//!   the sender's time stamp, translation and rotation in the robot base frame, and an
//!   optional [`Twist`]. [`Sample::parse`] checks length, magic, version, flags, the reserved
//!   word and that every value is finite, and returns a typed [`WireError`] naming what is
//!   wrong; [`Sample::emit`] writes into the caller's buffer.
//! - [`sequence_newer`]: the wrapping order of sequence numbers.
//!
//! RT contract: nothing here allocates, blocks, reads a clock or panics on input; every type
//! is `Copy`. Units: m, s, rad/s, m/s; every vector is in the robot base frame.
//! See `docs/protocols.md` (part 3) for the protocol.

mod error;
pub mod wire;

pub use error::{Field, WireError};
pub use wire::{FLAG_TWIST, MAGIC, MAX_ROTATION_NORM_ERROR, SAMPLE_LEN, Sample, Twist, VERSION};

/// True when sequence `a` comes after `b` in wrapping order: `(a - b) as i32 > 0`, so
/// `sequence_newer(0, u32::MAX)` holds. Equal sequences are not newer, and two sequences
/// exactly 2^31 apart are newer neither way.
#[must_use]
pub const fn sequence_newer(a: u32, b: u32) -> bool {
    (a.wrapping_sub(b) as i32) > 0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequence_order_wraps() {
        assert!(sequence_newer(1, 0));
        assert!(!sequence_newer(0, 1));
        assert!(!sequence_newer(7, 7));
        assert!(sequence_newer(0, u32::MAX));
        assert!(sequence_newer(3, u32::MAX - 2));
        assert!(!sequence_newer(u32::MAX, 0));
        assert!(sequence_newer(0x7FFF_FFFF, 0));
        assert!(!sequence_newer(0x8000_0000, 0));
        assert!(!sequence_newer(0, 0x8000_0000));
    }

    #[test]
    fn field_names_are_those_of_the_table() {
        let names = [
            Field::Time,
            Field::Translation,
            Field::Rotation,
            Field::AngularVelocity,
            Field::LinearVelocity,
        ]
        .map(|f| f.to_string());
        assert_eq!(
            names,
            [
                "time",
                "translation",
                "rotation",
                "angular velocity",
                "linear velocity"
            ]
        );
    }
}
