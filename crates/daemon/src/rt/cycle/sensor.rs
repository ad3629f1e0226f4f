//! The sensor's side of the loop: the RDT socket drained, records screened and handed to the
//! RDT client, and the link (start requests, streaming or waiting) driven on the loop's clock.

use std::sync::atomic::Ordering::Relaxed;

use std::net::{SocketAddr, UdpSocket};

use netft::{LinkState, RdtClient, RdtRequest};
use telemetry::EventKind;

use super::{RDT_BATCH, RtLoop};
use crate::rt::core::CycleIo;
use crate::rt::monitor::Monitor;
use crate::rt::sys;
use crate::rt::sys::RecvBatch;

/// The sensor's side of the loop's state: the receive buffers, the RDT client, the link and
/// the plausibility screen, and the box's address.
#[derive(Debug)]
pub(super) struct SensorPort {
    pub(super) netft_rx: RecvBatch<RDT_BATCH, 2048>,
    pub(super) rdt: RdtClient,
    /// When to (re)send the RDT start request.
    pub(super) link: netft::SensorLink,
    pub(super) plausibility: netft::RdtPlausibility,
    /// The box's RDT address (records from any other are foreign).
    pub(super) address: SocketAddr,
}

impl SensorPort {
    /// Takes every RDT datagram waiting on `socket`, in as few `recvmmsg` calls as it takes;
    /// a valid record tells the sensor link the stream is up (`now_ns`).
    fn drain(&mut self, socket: &UdpSocket, monitor: &Monitor, now_ns: u64) {
        loop {
            let received = self.netft_rx.recv(socket).unwrap_or(0);
            for i in 0..received {
                let Some((bytes, source)) = self.netft_rx.datagram(i) else {
                    break;
                };
                if source != Some(self.address) {
                    monitor.foreign_netft.fetch_add(1, Relaxed);
                    continue;
                }
                if !self.plausibility.check(bytes) {
                    monitor.malformed_netft.fetch_add(1, Relaxed);
                    continue;
                }
                match self.rdt.handle_datagram(bytes) {
                    Ok(summary) if summary.accepted > 0 => self.link.on_record(now_ns),
                    Ok(_) => {}
                    Err(_) => {
                        monitor.malformed_netft.fetch_add(1, Relaxed);
                    }
                }
            }
            if received < self.netft_rx.capacity() {
                break;
            }
        }
    }

    /// The newest record and the loss count, after taking every RDT datagram waiting.
    fn newest_sample(
        &mut self,
        socket: &UdpSocket,
        monitor: &Monitor,
        now_ns: u64,
    ) -> (Option<netft::RdtRecord>, u64) {
        self.drain(socket, monitor, now_ns);
        let sample = self.rdt.take_newest();
        let lost = self.rdt.stats().sequence.lost;
        monitor.sensor_losses.store(lost, Relaxed);
        (sample, lost)
    }
}

/// The RT thread's world for one cycle ([`CycleIo`]): the RDT socket, the FRI socket the
/// answer goes out on, the session clock.
pub(super) struct LoopIo<'a> {
    pub(super) sensor: &'a mut SensorPort,
    pub(super) netft: &'a UdpSocket,
    pub(super) fri: &'a UdpSocket,
    pub(super) monitor: &'a Monitor,
    /// Where the measurement came from: the answer goes there.
    pub(super) answer_to: SocketAddr,
    /// The kernel's receive time of the measurement, ns (session clock).
    pub(super) rx_ns: u64,
}

impl CycleIo for LoopIo<'_> {
    fn newest_sample(&mut self, after_send_ns: Option<u64>) -> (Option<netft::RdtRecord>, u64) {
        let now_ns = after_send_ns.unwrap_or(self.rx_ns);
        self.sensor.newest_sample(self.netft, self.monitor, now_ns)
    }

    fn sensor_lost_total(&mut self) -> u64 {
        self.sensor.rdt.stats().sequence.lost
    }

    fn send(&mut self, answer: &[u8]) {
        let _ = self.fri.send_to(answer, self.answer_to);
    }

    fn now_ns(&mut self) -> u64 {
        sys::session_ns()
    }
}

impl RtLoop {
    /// Drives the sensor link at `now_ns`: one non-blocking start request when it is time,
    /// the link's state to the monitor, an event when it changes.
    pub(super) fn sensor_link(&mut self, now_ns: u64) {
        let port = &mut self.sensor;
        if port.link.poll(now_ns) {
            let request = port.rdt.start(RdtRequest::start_realtime(0));
            // The box restarts rdt_sequence on a start: take the new stream at once.
            port.plausibility.reset();
            let _ = self.sockets.netft.send_to(&request, port.address);
        }
        let state = self.sensor.link.state();
        let stats = self.sensor.link.stats();
        let m = &self.monitor;
        m.sensor_start_requests.store(stats.start_requests, Relaxed);
        m.sensor_stream_restarts
            .store(stats.stream_restarts, Relaxed);
        m.sensor_last_record_ns
            .store(self.sensor.link.last_record_ns().unwrap_or(0), Relaxed);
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

    /// Takes every RDT datagram waiting (`now_ns` for the sensor link).
    pub(super) fn drain_sensor(&mut self, now_ns: u64) {
        self.sensor
            .drain(&self.sockets.netft, &self.monitor, now_ns);
    }
}
