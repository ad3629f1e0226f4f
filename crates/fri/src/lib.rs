//! KUKA Fast Research Interface 1.x (LWR4 / LWR4+ on a KRC2lr), without sockets or clocks.
//!
//! - [`wire`]: the measurement datagram ([`Measurement`], 916 bytes, id 0x2006, KRC -> remote)
//!   and the command datagram ([`Command`], 376 bytes, id 0x1005, remote -> KRC), every field
//!   of `friComm.h`; `parse(&[u8])` checks size, id and enums and returns a typed [`FriError`];
//!   `emit(&mut [u8])` writes into the caller's buffer. Both directions exist so the emulator
//!   can use the same code from the KRC side.
//! - [`types`]: `FRI_STATE`, `FRI_QUALITY`, `FRI_CTRL`, KRL strategy codes and [`CmdFlags`].
//! - [`geometry`]: 3x4 frames, the Z-Y-X order of wrench and Jacobian rows, mass matrix.
//! - [`session`]: [`RemoteSession`], the remote side's state machine (sequence counters,
//!   mirroring outside command mode, frozen cmdFlags, entry/fallback detection, KRL
//!   handshake), and [`KrcSequencer`] for the KRC side.
//!
//! RT contract: nothing here allocates, blocks, reads a clock or panics on input; all state
//! is `Copy`. Wire values stay `f32` as sent (bit-exact round trips); accessors give `f64`.
//! Units: rad, Nm, N, m, s. Joint order A1, A2, E1, A3, A4, A5, A6.
//! See `docs/protocols.md` (FRI section) for the protocol as implemented.

mod error;
pub mod geometry;
pub mod session;
pub mod types;
pub mod wire;

pub use error::{DatagramKind, FriError};
pub use session::{
    CycleStatus, HandshakeEvent, HandshakePhase, HandshakeRequest, KrcSequencer, KrlConvention,
    MAX_COUNTED_GAP, Mode, ModeExit, RemoteSession, SequenceCounters, SessionConfig,
    StanfordConfig,
};
pub use types::{CmdFlags, ControlStrategy, FriControl, FriQuality, FriState, INVALID_NAME};
pub use wire::{
    CMD_DATAGRAM_ID, CMD_SIZE, Command, Header, InterfaceState, InterfaceStatistics, KrlData,
    MSR_DATAGRAM_ID, MSR_SIZE, Measurement, RobotCommand, RobotData, RobotState,
};
