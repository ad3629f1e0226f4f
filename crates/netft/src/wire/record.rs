//! RDT record (box -> host), 36 bytes, big-endian; buffered datagrams carry N x 36 bytes:
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | u32 | `rdt_sequence` |
//! | 4 | u32 | `ft_sequence` |
//! | 8 | u32 | `status` |
//! | 12..36 | 6 x i32 | Fx, Fy, Fz, Tx, Ty, Tz in counts |

use crate::error::{Error, Result};
use crate::status::Status;

/// Byte ranges of the record fields.
pub mod field {
    use core::ops::Range;
    /// `rdt_sequence` (u32 BE).
    pub const RDT_SEQUENCE: Range<usize> = 0..4;
    /// `ft_sequence` (u32 BE).
    pub const FT_SEQUENCE: Range<usize> = 4..8;
    /// `status` (u32 BE).
    pub const STATUS: Range<usize> = 8..12;
    /// Offset of the first count (Fx); counts follow every 4 bytes in the order Fx..Tz.
    pub const COUNTS_START: usize = 12;
}

/// UDP port the box listens on for RDT requests.
pub const RDT_PORT: u16 = 49152;
/// Length of one RDT record in bytes.
pub const RECORD_LEN: usize = 36;
/// Largest RDT buffer size (`comrdtbsiz`) the box accepts.
pub const MAX_RECORDS_PER_DATAGRAM: usize = 40;
/// Largest valid datagram. Receive into at least `MAX_DATAGRAM_LEN + 1` bytes so that an
/// oversize datagram is seen as oversize instead of silently truncated by the kernel.
pub const MAX_DATAGRAM_LEN: usize = RECORD_LEN * MAX_RECORDS_PER_DATAGRAM;

/// One decoded RDT record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct RdtRecord {
    /// +1 per record sent in the current stream; wraps at 2^32.
    pub rdt_sequence: u32,
    /// The box's internal sample counter (device timestamp at the internal rate); wraps at 2^32.
    pub ft_sequence: u32,
    /// System status word.
    pub status: Status,
    /// Raw counts `[Fx, Fy, Fz, Tx, Ty, Tz]`, in the sensor frame; divide by counts-per-unit.
    pub counts: [i32; 6],
}

fn read_u32(bytes: &[u8; RECORD_LEN], at: usize) -> u32 {
    u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

impl RdtRecord {
    /// Decodes one record from exactly 36 bytes.
    #[must_use]
    pub fn from_bytes(bytes: &[u8; RECORD_LEN]) -> Self {
        let mut counts = [0i32; 6];
        for (axis, count) in counts.iter_mut().enumerate() {
            *count = read_u32(bytes, field::COUNTS_START + 4 * axis) as i32;
        }
        Self {
            rdt_sequence: read_u32(bytes, field::RDT_SEQUENCE.start),
            ft_sequence: read_u32(bytes, field::FT_SEQUENCE.start),
            status: Status(read_u32(bytes, field::STATUS.start)),
            counts,
        }
    }

    /// Decodes a datagram that must hold exactly one record.
    ///
    /// # Errors
    /// [`Error::Truncated`] if shorter than 36 bytes, [`Error::Oversize`] if longer.
    pub fn parse(bytes: &[u8]) -> Result<Self> {
        const PACKET: &str = "RDT record";
        match <&[u8; RECORD_LEN]>::try_from(bytes) {
            Ok(exact) => Ok(Self::from_bytes(exact)),
            Err(_) if bytes.len() < RECORD_LEN => Err(Error::Truncated {
                packet: PACKET,
                len: bytes.len(),
                needed: RECORD_LEN,
            }),
            Err(_) => Err(Error::Oversize {
                packet: PACKET,
                len: bytes.len(),
                expected: RECORD_LEN,
            }),
        }
    }

    /// Encodes the record.
    #[must_use]
    pub fn to_bytes(&self) -> [u8; RECORD_LEN] {
        let mut out = [0u8; RECORD_LEN];
        out[field::RDT_SEQUENCE].copy_from_slice(&self.rdt_sequence.to_be_bytes());
        out[field::FT_SEQUENCE].copy_from_slice(&self.ft_sequence.to_be_bytes());
        out[field::STATUS].copy_from_slice(&self.status.0.to_be_bytes());
        for (axis, count) in self.counts.iter().enumerate() {
            let at = field::COUNTS_START + 4 * axis;
            out[at..at + 4].copy_from_slice(&count.to_be_bytes());
        }
        out
    }
}

/// Validated view of one RDT datagram (1 to 40 records back to back).
#[derive(Debug, Clone, Copy)]
pub struct RdtDatagram<'a> {
    bytes: &'a [u8],
}

impl<'a> RdtDatagram<'a> {
    /// Checks the length of a received datagram.
    ///
    /// # Errors
    /// [`Error::BadDatagramLength`] if empty or not a multiple of 36, [`Error::TooManyRecords`]
    /// if it holds more than 40 records.
    pub fn new_checked(bytes: &'a [u8]) -> Result<Self> {
        if bytes.is_empty() || !bytes.len().is_multiple_of(RECORD_LEN) {
            return Err(Error::BadDatagramLength { len: bytes.len() });
        }
        let records = bytes.len() / RECORD_LEN;
        if records > MAX_RECORDS_PER_DATAGRAM {
            return Err(Error::TooManyRecords {
                records,
                max: MAX_RECORDS_PER_DATAGRAM,
            });
        }
        Ok(Self { bytes })
    }

    /// Number of records in the datagram (1..=40).
    #[must_use]
    pub fn len(&self) -> usize {
        self.bytes.len() / RECORD_LEN
    }

    /// Always false for a checked datagram; present for clippy's `len_without_is_empty`.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// The records in wire order.
    pub fn records(&self) -> impl ExactSizeIterator<Item = RdtRecord> + 'a {
        self.bytes.chunks_exact(RECORD_LEN).map(|chunk| {
            // chunks_exact yields exactly RECORD_LEN bytes, so the conversion cannot fail.
            let exact: &[u8; RECORD_LEN] = chunk.try_into().unwrap_or(&[0; RECORD_LEN]);
            RdtRecord::from_bytes(exact)
        })
    }
}

/// Packs `records` back to back into `out` (the emulator's buffered mode).
///
/// # Errors
/// [`Error::TooManyRecords`] for more than 40 records, [`Error::BufferTooSmall`] if `out` cannot
/// hold them. Returns the number of bytes written.
pub fn emit_datagram(records: &[RdtRecord], out: &mut [u8]) -> Result<usize> {
    if records.len() > MAX_RECORDS_PER_DATAGRAM {
        return Err(Error::TooManyRecords {
            records: records.len(),
            max: MAX_RECORDS_PER_DATAGRAM,
        });
    }
    let needed = records.len() * RECORD_LEN;
    if out.len() < needed {
        return Err(Error::BufferTooSmall {
            packet: "RDT datagram",
            len: out.len(),
            needed,
        });
    }
    for (record, chunk) in records.iter().zip(out.chunks_exact_mut(RECORD_LEN)) {
        chunk.copy_from_slice(&record.to_bytes());
    }
    Ok(needed)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// rdt 0x01020304, ft 0xA0B0C0D0, status 0x80020000, counts 1, -1, 1_000_000,
    /// -2_147_483_648, 2_147_483_647, -1_000 — built field by field from the record table.
    const GOLDEN: [u8; 36] = [
        0x01, 0x02, 0x03, 0x04, // rdt_sequence
        0xA0, 0xB0, 0xC0, 0xD0, // ft_sequence
        0x80, 0x02, 0x00, 0x00, // status
        0x00, 0x00, 0x00, 0x01, // Fx = 1
        0xFF, 0xFF, 0xFF, 0xFF, // Fy = -1
        0x00, 0x0F, 0x42, 0x40, // Fz = 1_000_000
        0x80, 0x00, 0x00, 0x00, // Tx = i32::MIN
        0x7F, 0xFF, 0xFF, 0xFF, // Ty = i32::MAX
        0xFF, 0xFF, 0xFC, 0x18, // Tz = -1000
    ];

    fn golden_record() -> RdtRecord {
        RdtRecord {
            rdt_sequence: 0x0102_0304,
            ft_sequence: 0xA0B0_C0D0,
            status: Status(0x8002_0000),
            counts: [1, -1, 1_000_000, i32::MIN, i32::MAX, -1000],
        }
    }

    #[test]
    fn golden_decode_and_encode() {
        assert_eq!(RdtRecord::parse(&GOLDEN), Ok(golden_record()));
        assert_eq!(golden_record().to_bytes(), GOLDEN);
    }

    #[test]
    fn truncated_and_oversize_single_record() {
        assert!(matches!(
            RdtRecord::parse(&GOLDEN[..35]),
            Err(Error::Truncated {
                len: 35,
                needed: 36,
                ..
            })
        ));
        let long = [0u8; 37];
        assert!(matches!(
            RdtRecord::parse(&long),
            Err(Error::Oversize { len: 37, .. })
        ));
    }

    #[test]
    fn buffered_datagram_splits_into_records() {
        let mut second = golden_record();
        second.rdt_sequence += 1;
        let mut buf = [0u8; 72];
        assert_eq!(emit_datagram(&[golden_record(), second], &mut buf), Ok(72));
        assert_eq!(buf[..36], GOLDEN);
        let datagram = RdtDatagram::new_checked(&buf).expect("valid");
        assert_eq!(datagram.len(), 2);
        let records: Vec<_> = datagram.records().collect();
        assert_eq!(records, vec![golden_record(), second]);
    }

    #[test]
    fn datagram_lengths_are_checked() {
        let buf = [0u8; MAX_DATAGRAM_LEN + RECORD_LEN];
        assert_eq!(
            RdtDatagram::new_checked(&[]).err(),
            Some(Error::BadDatagramLength { len: 0 })
        );
        assert_eq!(
            RdtDatagram::new_checked(&buf[..37]).err(),
            Some(Error::BadDatagramLength { len: 37 })
        );
        assert_eq!(
            RdtDatagram::new_checked(&buf).err(),
            Some(Error::TooManyRecords {
                records: 41,
                max: 40
            })
        );
        assert!(RdtDatagram::new_checked(&buf[..MAX_DATAGRAM_LEN]).is_ok());
        let mut small = [0u8; 35];
        assert!(matches!(
            emit_datagram(&[golden_record()], &mut small),
            Err(Error::BufferTooSmall { needed: 36, .. })
        ));
    }
}
