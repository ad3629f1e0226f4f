//! Sans-IO client side of the RDT stream: requests to send, datagrams in, newest sample out.
//!
//! The daemon owns the socket (connected UDP, box:49152); each cycle it drains every pending
//! datagram into [`RdtClient::handle_datagram`] and then takes [`RdtClient::take_newest`] for the
//! conditioner. Draining and keeping the newest avoids the lag of a filling socket queue when
//! the box sends faster than the loop reads (docs/protocols.md, part 2).

use crate::error::Result;
use crate::sequence::{SequenceStats, SequenceTracker};
use crate::wire::{RdtDatagram, RdtRecord, RdtRequest};

/// Counters of the client.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ClientStats {
    /// Sequence counters over all records.
    pub sequence: SequenceStats,
    /// Datagrams accepted as well formed.
    pub datagrams: u64,
    /// Datagrams rejected (bad length or too many records).
    pub rejected_datagrams: u64,
    /// Starts requested.
    pub starts: u64,
}

/// What one datagram contributed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DatagramSummary {
    /// Records in the datagram.
    pub records: usize,
    /// Records accepted by the sequence tracker.
    pub accepted: usize,
}

/// Client state: sequence tracking and the newest accepted record. `Copy`, no heap.
#[derive(Debug, Clone, Copy, Default)]
pub struct RdtClient {
    tracker: SequenceTracker,
    newest: Option<RdtRecord>,
    stats: ClientStats,
}

impl RdtClient {
    /// A client that has sent nothing.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            tracker: SequenceTracker::new(),
            newest: None,
            stats: ClientStats {
                sequence: SequenceTracker::new().stats(),
                datagrams: 0,
                rejected_datagrams: 0,
                starts: 0,
            },
        }
    }

    /// Bytes of a start request (`request` should be a streaming command, e.g.
    /// [`RdtRequest::start_realtime`]`(0)`). Resets the sequence tracker because the box
    /// restarts `rdt_sequence`; resend it until the first record arrives.
    pub fn start(&mut self, request: RdtRequest) -> [u8; 8] {
        self.tracker.reset();
        self.newest = None;
        self.stats.starts += 1;
        request.to_bytes()
    }

    /// Bytes of the stop request; send it on shutdown (the box streams on otherwise).
    #[must_use]
    pub fn stop(&self) -> [u8; 8] {
        RdtRequest::stop().to_bytes()
    }

    /// Feeds one received datagram; records are checked against the sequence and the newest
    /// accepted one is kept.
    ///
    /// # Errors
    /// The datagram's length error (it is then ignored and counted).
    pub fn handle_datagram(&mut self, bytes: &[u8]) -> Result<DatagramSummary> {
        let datagram = match RdtDatagram::new_checked(bytes) {
            Ok(datagram) => datagram,
            Err(error) => {
                self.stats.rejected_datagrams += 1;
                return Err(error);
            }
        };
        self.stats.datagrams += 1;
        let mut accepted = 0;
        for record in datagram.records() {
            if self.tracker.observe(&record).is_accepted() {
                self.newest = Some(record);
                accepted += 1;
            }
        }
        self.stats.sequence = self.tracker.stats();
        Ok(DatagramSummary {
            records: datagram.len(),
            accepted,
        })
    }

    /// The newest accepted record since the last call, if any.
    pub fn take_newest(&mut self) -> Option<RdtRecord> {
        self.newest.take()
    }

    /// Counters.
    #[must_use]
    pub const fn stats(&self) -> ClientStats {
        self.stats
    }
}
