//! The crate's single error type. Small and `Copy` so the RT thread can return it by value
//! without allocating; every variant names the field or datagram it is about.

use core::fmt;

/// Which of the two FRI datagrams an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DatagramKind {
    /// Measurement datagram `tFriMsrData` (KRC -> remote, 916 bytes, id 0x2006).
    Measurement,
    /// Command datagram `tFriCmdData` (remote -> KRC, 376 bytes, id 0x1005).
    Command,
}

impl fmt::Display for DatagramKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Measurement => "measurement (MSR)",
            Self::Command => "command (CMD)",
        })
    }
}

/// Everything that can go wrong in this crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FriError {
    /// The input is shorter than the datagram (or than its 8-byte header).
    #[error("{datagram} datagram truncated: got {actual} bytes, expected {expected}")]
    Truncated {
        /// Datagram being parsed.
        datagram: DatagramKind,
        /// Size the datagram must have, bytes.
        expected: usize,
        /// Size received, bytes.
        actual: usize,
    },
    /// The input is longer than the datagram.
    #[error("{datagram} datagram oversize: got {actual} bytes, expected {expected}")]
    Oversize {
        /// Datagram being parsed.
        datagram: DatagramKind,
        /// Size the datagram must have, bytes.
        expected: usize,
        /// Size received, bytes.
        actual: usize,
    },
    /// `head.datagramId` is not the id of the datagram being parsed.
    #[error(
        "head.datagramId is 0x{actual:04x}, expected 0x{expected:04x} for a {datagram} datagram"
    )]
    WrongDatagramId {
        /// Datagram being parsed.
        datagram: DatagramKind,
        /// Id required.
        expected: u16,
        /// Id found.
        actual: u16,
    },
    /// `head.packetSize` disagrees with the datagram's fixed size.
    #[error("head.packetSize is {actual}, expected {expected} for a {datagram} datagram")]
    WrongPacketSize {
        /// Datagram being parsed.
        datagram: DatagramKind,
        /// Size required, bytes.
        expected: u16,
        /// Size field found.
        actual: u16,
    },
    /// An enumerated field holds a value outside its enumeration.
    #[error("field {field} holds {value}, which is not a valid value")]
    InvalidEnum {
        /// Field name as in `friComm.h` (e.g. `intf.state`).
        field: &'static str,
        /// Raw value found on the wire.
        value: u16,
    },
    /// The caller's output buffer cannot hold the datagram.
    #[error("output buffer holds {actual} bytes, the datagram needs {needed}")]
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        actual: usize,
    },
    /// A value handed to the session for sending is NaN or infinite (or out of range).
    #[error("{field}[{index}] is not a finite value in range")]
    InvalidValue {
        /// Which input (e.g. `joint_command`).
        field: &'static str,
        /// Index within that input.
        index: usize,
    },
    /// cmdFlags outside what the session fills (joint position and joint impedance).
    #[error("cmdFlags bits 0x{bits:04x} are not supported by the remote session")]
    UnsupportedFlags {
        /// The offending bits.
        bits: u32,
    },
    /// `answer` was called without a measurement to answer (twice for one MSR, or before any).
    #[error("no measurement to answer: call on_measurement once before each answer")]
    NoPendingMeasurement,
    /// A cmdFlags change was requested while the KRC is in command mode.
    #[error("cmdFlags may only change in monitor mode")]
    FlagsFrozen,
    /// The configured KRL convention cannot do this request (the "auto" program has no requests).
    #[error("the configured KRL convention does not take {request} requests")]
    HandshakeUnsupported {
        /// Request refused (`start`, `stop`, `close`).
        request: &'static str,
    },
}
