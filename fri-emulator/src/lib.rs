//! `fri-emulator`: a KUKA KRC2lr with an LWR4+ (FRI 1.x over UDP) and an ATI Net F/T with a
//! Mini45 (RDT over UDP, calibration XML over HTTP), so that `dq-admittance` runs and is
//! tested without hardware.
//!
//! The model is pure and deterministic: [`world::World`] (arm, servo, contact, transducer),
//! [`krc::Krc`] (statistics, quality, KRL program, the rules a real KRC enforces),
//! [`netft_box::NetFtBox`] (the RDT state machine) and [`faults`] (seeded datagram faults)
//! take time as an argument and never touch a socket. [`io`] is the thin layer with sockets,
//! threads and clocks: real time with absolute deadlines, or lockstep.

pub mod cli;
pub mod config;
mod error;
pub mod faults;
pub mod io;
pub mod krc;
pub mod netft_box;
pub mod random;
pub mod report;
pub mod scenario;
pub mod world;

pub use config::EmulatorConfig;
pub use error::ConfigError;
pub use scenario::Scenario;
