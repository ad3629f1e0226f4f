//! The sensor's side of the loop: the RDT socket drained, records screened and handed to the
//! RDT client, and the link (start requests, streaming or waiting) driven on the loop's clock.

use std::sync::atomic::Ordering::Relaxed;

use netft::{LinkState, RdtRequest};
use telemetry::EventKind;

use super::RtLoop;

impl RtLoop {
    /// Drives the sensor link at `now_ns`: one non-blocking start request when it is time,
    /// the link's state to the monitor, an event when it changes.
    pub(super) fn sensor_link(&mut self, now_ns: u64) {
        if self.link.poll(now_ns) {
            let request = self.rdt.start(RdtRequest::start_realtime(0));
            // The box restarts rdt_sequence on a start: take the new stream at once.
            self.plausibility.reset();
            let _ = self.sockets.netft.send_to(&request, self.sensor_address());
        }
        let state = self.link.state();
        let stats = self.link.stats();
        let m = &self.monitor;
        m.sensor_start_requests.store(stats.start_requests, Relaxed);
        m.sensor_stream_restarts
            .store(stats.stream_restarts, Relaxed);
        m.sensor_last_record_ns
            .store(self.link.last_record_ns().unwrap_or(0), Relaxed);
        if self.link_published == Some(state) {
            return;
        }
        let kind = match state {
            LinkState::Streaming => {
                let since = match self.link_published {
                    Some(LinkState::Waiting { since_ns }) => since_ns,
                    _ => now_ns,
                };
                m.sensor_streaming.store(1, Relaxed);
                EventKind::SensorStreaming {
                    waited_ms: now_ns.saturating_sub(since) / 1_000_000,
                    start_requests: stats.start_requests,
                }
            }
            LinkState::Waiting { since_ns } => {
                m.sensor_waiting_since_ns.store(since_ns, Relaxed);
                m.sensor_streaming.store(0, Relaxed);
                EventKind::SensorWaiting {
                    after_ms: u32::try_from(now_ns.saturating_sub(since_ns) / 1_000_000)
                        .unwrap_or(u32::MAX),
                }
            }
        };
        self.link_published = Some(state);
        self.raise(now_ns, kind);
    }

    /// Takes every RDT datagram waiting, in as few `recvmmsg` calls as it takes; a valid
    /// record tells the sensor link the stream is up (`now_ns`).
    pub(super) fn drain_sensor(&mut self, now_ns: u64) {
        let sensor = self.sensor_address();
        loop {
            let received = self.netft_rx.recv(&self.sockets.netft).unwrap_or(0);
            for i in 0..received {
                let Some((bytes, source)) = self.netft_rx.datagram(i) else {
                    break;
                };
                if source != Some(sensor) {
                    self.monitor.foreign_netft.fetch_add(1, Relaxed);
                    continue;
                }
                if !self.plausibility.check(bytes) {
                    self.monitor.malformed_netft.fetch_add(1, Relaxed);
                    continue;
                }
                match self.rdt.handle_datagram(bytes) {
                    Ok(summary) if summary.accepted > 0 => self.link.on_record(now_ns),
                    Ok(_) => {}
                    Err(_) => {
                        self.monitor.malformed_netft.fetch_add(1, Relaxed);
                    }
                }
            }
            if received < self.netft_rx.capacity() {
                break;
            }
        }
    }

    /// The newest sensor record and the loss count, after taking every RDT datagram waiting
    /// (`now_ns` for the sensor link).
    pub(super) fn newest_sample(&mut self, now_ns: u64) -> (Option<netft::RdtRecord>, u64) {
        self.drain_sensor(now_ns);
        let sample = self.rdt.take_newest();
        let lost = self.rdt.stats().sequence.lost;
        self.monitor.sensor_losses.store(lost, Relaxed);
        (sample, lost)
    }
}
