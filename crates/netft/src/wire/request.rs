//! RDT request (host -> box), 8 bytes, big-endian:
//!
//! | offset | type | field |
//! |---|---|---|
//! | 0 | u16 | `command_header`, always `0x1234` |
//! | 2 | u16 | `command` ([`Command`]) |
//! | 4 | u32 | `sample_count` (0 = stream until stopped) |

use crate::error::{Error, Result};

/// Byte ranges of the request fields.
pub mod field {
    /// `command_header` (u16 BE).
    pub const HEADER: core::ops::Range<usize> = 0..2;
    /// `command` (u16 BE).
    pub const COMMAND: core::ops::Range<usize> = 2..4;
    /// `sample_count` (u32 BE).
    pub const SAMPLE_COUNT: core::ops::Range<usize> = 4..8;
}

/// Length of an RDT request in bytes.
pub const REQUEST_LEN: usize = 8;
/// The fixed `command_header` value.
pub const REQUEST_HEADER: u16 = 0x1234;

/// RDT command codes (the Net F/T manual's table, docs/protocols.md part 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    /// `0x0000`: stop streaming.
    Stop,
    /// `0x0001`: main-loop driven / single block (ATI Java, Axia). Treated like [`Command::RealTime`]
    /// by the emulator.
    SingleBlock,
    /// `0x0002`: high-speed real-time streaming, one record per datagram.
    RealTime,
    /// `0x0003`: high-speed buffered streaming, `comrdtbsiz` records per datagram.
    Buffered,
    /// `0x0004`: multi-unit (synchronised) streaming.
    MultiUnit,
    /// `0x0041`: reset the latched monitor-condition (threshold) bit.
    ResetThresholdLatch,
    /// `0x0042`: set the device-side software bias (tare at the current load).
    SetSoftwareBias,
}

impl Command {
    /// The wire code of this command.
    #[must_use]
    pub const fn code(self) -> u16 {
        match self {
            Self::Stop => 0x0000,
            Self::SingleBlock => 0x0001,
            Self::RealTime => 0x0002,
            Self::Buffered => 0x0003,
            Self::MultiUnit => 0x0004,
            Self::ResetThresholdLatch => 0x0041,
            Self::SetSoftwareBias => 0x0042,
        }
    }

    /// Decodes a wire code.
    ///
    /// # Errors
    /// [`Error::UnknownCommand`] for any other code.
    pub const fn from_code(code: u16) -> Result<Self> {
        Ok(match code {
            0x0000 => Self::Stop,
            0x0001 => Self::SingleBlock,
            0x0002 => Self::RealTime,
            0x0003 => Self::Buffered,
            0x0004 => Self::MultiUnit,
            0x0041 => Self::ResetThresholdLatch,
            0x0042 => Self::SetSoftwareBias,
            _ => return Err(Error::UnknownCommand { code }),
        })
    }

    /// Whether this command starts a stream of records.
    #[must_use]
    pub const fn starts_stream(self) -> bool {
        matches!(
            self,
            Self::SingleBlock | Self::RealTime | Self::Buffered | Self::MultiUnit
        )
    }
}

/// A decoded RDT request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RdtRequest {
    /// What the box should do.
    pub command: Command,
    /// Records to send, `0` = stream until a stop command. Ignored by stop/latch/bias.
    pub sample_count: u32,
}

impl RdtRequest {
    /// Start real-time streaming (`0x0002`) of `sample_count` records (0 = until stopped).
    #[must_use]
    pub const fn start_realtime(sample_count: u32) -> Self {
        Self {
            command: Command::RealTime,
            sample_count,
        }
    }

    /// Start buffered streaming (`0x0003`) of `sample_count` records (0 = until stopped).
    #[must_use]
    pub const fn start_buffered(sample_count: u32) -> Self {
        Self {
            command: Command::Buffered,
            sample_count,
        }
    }

    /// Stop streaming (`0x0000`).
    #[must_use]
    pub const fn stop() -> Self {
        Self {
            command: Command::Stop,
            sample_count: 0,
        }
    }

    /// Device-side software bias (`0x0042`); the count is irrelevant, 0 is sent.
    #[must_use]
    pub const fn set_software_bias() -> Self {
        Self {
            command: Command::SetSoftwareBias,
            sample_count: 0,
        }
    }

    /// Reset the threshold latch (`0x0041`).
    #[must_use]
    pub const fn reset_threshold_latch() -> Self {
        Self {
            command: Command::ResetThresholdLatch,
            sample_count: 0,
        }
    }

    /// Decodes exactly 8 bytes.
    ///
    /// # Errors
    /// [`Error::Truncated`] if shorter, [`Error::Oversize`] if longer, [`Error::BadHeader`] if the
    /// header is not `0x1234`, [`Error::UnknownCommand`] for an unknown code.
    pub fn parse(bytes: &[u8]) -> Result<Self> {
        const PACKET: &str = "RDT request";
        if bytes.len() < REQUEST_LEN {
            return Err(Error::Truncated {
                packet: PACKET,
                len: bytes.len(),
                needed: REQUEST_LEN,
            });
        }
        if bytes.len() > REQUEST_LEN {
            return Err(Error::Oversize {
                packet: PACKET,
                len: bytes.len(),
                expected: REQUEST_LEN,
            });
        }
        let header = u16::from_be_bytes([bytes[0], bytes[1]]);
        if header != REQUEST_HEADER {
            return Err(Error::BadHeader { found: header });
        }
        let command = Command::from_code(u16::from_be_bytes([bytes[2], bytes[3]]))?;
        let sample_count = u32::from_be_bytes([bytes[4], bytes[5], bytes[6], bytes[7]]);
        Ok(Self {
            command,
            sample_count,
        })
    }

    /// Encodes the request (the full 32-bit count, unlike the Willow Garage driver's bug).
    #[must_use]
    pub fn to_bytes(&self) -> [u8; REQUEST_LEN] {
        let mut out = [0u8; REQUEST_LEN];
        out[field::HEADER].copy_from_slice(&REQUEST_HEADER.to_be_bytes());
        out[field::COMMAND].copy_from_slice(&self.command.code().to_be_bytes());
        out[field::SAMPLE_COUNT].copy_from_slice(&self.sample_count.to_be_bytes());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Start buffered, count 0x01020304, built field by field from the request table.
    const GOLDEN: [u8; 8] = [
        0x12, 0x34, // command_header
        0x00, 0x03, // command: buffered
        0x01, 0x02, 0x03, 0x04, // sample_count
    ];

    #[test]
    fn golden_encode_and_decode() {
        let request = RdtRequest::start_buffered(0x0102_0304);
        assert_eq!(request.to_bytes(), GOLDEN);
        assert_eq!(RdtRequest::parse(&GOLDEN), Ok(request));
    }

    #[test]
    fn sample_count_high_half_is_not_a_copy_of_the_low_half() {
        let bytes = RdtRequest::start_realtime(0x0001_0000).to_bytes();
        assert_eq!(bytes[4..8], [0x00, 0x01, 0x00, 0x00]);
    }

    #[test]
    fn every_command_round_trips() {
        for command in [
            Command::Stop,
            Command::SingleBlock,
            Command::RealTime,
            Command::Buffered,
            Command::MultiUnit,
            Command::ResetThresholdLatch,
            Command::SetSoftwareBias,
        ] {
            let request = RdtRequest {
                command,
                sample_count: 7,
            };
            assert_eq!(RdtRequest::parse(&request.to_bytes()), Ok(request));
        }
    }

    #[test]
    fn truncated_oversize_header_and_command_are_typed_errors() {
        for len in 0..REQUEST_LEN {
            assert_eq!(
                RdtRequest::parse(&GOLDEN[..len]),
                Err(Error::Truncated {
                    packet: "RDT request",
                    len,
                    needed: 8
                })
            );
        }
        let mut long = [0u8; 9];
        long[..8].copy_from_slice(&GOLDEN);
        assert!(matches!(
            RdtRequest::parse(&long),
            Err(Error::Oversize { len: 9, .. })
        ));
        let mut bad = GOLDEN;
        bad[0] = 0x43;
        assert_eq!(
            RdtRequest::parse(&bad),
            Err(Error::BadHeader { found: 0x4334 })
        );
        let mut unknown = GOLDEN;
        unknown[3] = 0x99;
        assert_eq!(
            RdtRequest::parse(&unknown),
            Err(Error::UnknownCommand { code: 0x0099 })
        );
    }
}
