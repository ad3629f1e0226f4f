//! RDT wire format (UDP port 49152), all fields big-endian, packed.
//!
//! Decoders take untrusted bytes and return typed [`Error`](crate::Error)s; encoders write
//! into caller-owned buffers. Nothing here allocates.

pub mod record;
pub mod request;

pub use record::{
    MAX_DATAGRAM_LEN, MAX_RECORDS_PER_DATAGRAM, RDT_PORT, RECORD_LEN, RdtDatagram, RdtRecord,
    emit_datagram,
};
pub use request::{Command, REQUEST_HEADER, REQUEST_LEN, RdtRequest};
