//! Lockstep's FRI receive, on the cycle thread itself. In lockstep the cycle thread has
//! nothing to do but wait for the answer to the measurement it has just sent, so it waits on
//! the FRI socket (with the wall-clock answer timeout) instead of on the channel: one thread
//! wake-up per answer, not two (the receive thread's and then the cycle thread's). It polls
//! the socket for a few tens of µs first ([`SPIN`]), so that an answer that comes quickly
//! finds the thread still running, then blocks in `recvfrom`. No receive thread reads the
//! FRI socket in lockstep ([`super::run_reporting`] starts none for it), so one thread only
//! ever reads it. Every datagram goes through [`Model::handle_incoming`] as the receive
//! thread's would, stamped as it stamps them (`Instant::now()` on return; the model takes
//! simulated time in lockstep anyway): foreign sources and malformed datagrams are counted
//! there, as in real time.
//!
//! The Net F/T socket (the remote's RDT start and stop requests) is read the same way, without
//! blocking, at the start of every lockstep step ([`LockstepReceiver::drain`]): through a
//! receive thread, a start request sent before an answer could reach the model many cycles
//! after it on a loaded machine (the thread not yet scheduled while the cycle thread and the
//! remote ran on), so the remote would enter command mode without a sensor record.

use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use rt_sys::RecvBatch;

use super::model::{self, Model};
use super::net::{Datagram, Incoming, Port, RX_MAX};

/// Longest a blocked receive goes without looking at the stop flag (wall clock): a run
/// stopped while the remote is silent (e.g. an in-process daemon that has already exited)
/// ends within this instead of waiting out the answer timeout. It costs nothing while
/// answers come, which is well within it.
const STOP_POLL: Duration = Duration::from_millis(1);

/// How long (wall clock) the cycle thread polls the socket for the answer before it blocks.
/// A lockstep answer usually comes within some tens of µs (the remote's whole cycle over
/// loopback), and a vCPU that stays busy meanwhile takes it at once, where one that halts in
/// a blocking receive must first be woken: on the 2-vCPU VM, polling first took
/// `dq-lab experiment --through-stack` from about 20 000 to 29 000 cycles/s on a quiet
/// machine (docs/performance.md). A remote slower than this costs at most this much CPU
/// time per measurement.
const SPIN: Duration = Duration::from_micros(50);

/// Datagrams taken per `recvmmsg` when draining what is waiting (more loop again).
const DRAIN_BATCH: usize = 8;

/// A socket (FRI, or Net F/T) as the lockstep cycle thread reads it.
pub(super) struct LockstepReceiver<'a> {
    socket: &'a UdpSocket,
    /// Which port it is (for the model).
    port: Port,
    /// Receive buffer of the blocking receive.
    buf: [u8; RX_MAX],
    /// What is waiting, taken without blocking in one call.
    batch: RecvBatch<DRAIN_BATCH, RX_MAX>,
    /// The socket's `SO_RCVTIMEO` as last set (set again only when it has to change).
    timeout: Option<Duration>,
}

impl<'a> LockstepReceiver<'a> {
    /// Reads `socket` (the `port` one), which no other thread may read meanwhile.
    pub(super) fn new(socket: &'a UdpSocket, port: Port) -> Self {
        Self {
            socket,
            port,
            buf: [0; RX_MAX],
            batch: RecvBatch::new(),
            timeout: None,
        }
    }

    /// Takes in FRI datagrams until the latest measurement has its answer, `timeout` (wall
    /// clock) has passed (the KRC then counts the miss) or `stop` is set. Each is stamped
    /// `sim_now` (s of simulated time) by the model, as a receive thread's would be.
    pub(super) fn await_answer(
        &mut self,
        model: &mut Model,
        sim_now: f64,
        start: Instant,
        out: &model::Out<'_>,
        timeout: Duration,
        stop: &AtomicBool,
    ) {
        let deadline = Instant::now() + timeout;
        let spin_until = (Instant::now() + SPIN).min(deadline);
        loop {
            self.take_waiting(model, sim_now, start, out);
            if model.answered() || stop.load(Ordering::Relaxed) {
                return;
            }
            if Instant::now() >= spin_until {
                break;
            }
            std::hint::spin_loop();
        }
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() || stop.load(Ordering::Relaxed) {
                return;
            }
            // Most of the time the slice stays STOP_POLL and no call is needed; it is
            // shorter only for the last part of a timeout.
            if self.set_timeout(left.min(STOP_POLL)).is_err() {
                return;
            }
            // An error is a slice that ended, a signal that interrupted the call, or an ICMP
            // error some kernels report on UDP: the deadline and the stop flag decide.
            if let Ok((len, from)) = self.socket.recv_from(&mut self.buf) {
                let at = Instant::now();
                let d = datagram(at, from, &self.buf[..len.min(RX_MAX)], self.port);
                model.handle_incoming(Incoming::Datagram(d), sim_now, start, out);
                if model.answered() {
                    return;
                }
            }
        }
    }

    /// Takes in every datagram already waiting, without blocking, stamped `sim_now`.
    pub(super) fn drain(
        &mut self,
        model: &mut Model,
        sim_now: f64,
        start: Instant,
        out: &model::Out<'_>,
    ) {
        // Bounded: a remote sending faster than this thread drains is cut off after a few
        // hundred datagrams, which the next drain takes.
        for _ in 0..64 {
            if self.take_waiting(model, sim_now, start, out) < self.batch.capacity() {
                return;
            }
        }
    }

    /// One `recvmmsg` without blocking: takes in what it got (up to [`DRAIN_BATCH`]) and
    /// returns how many (0 also after an error).
    fn take_waiting(
        &mut self,
        model: &mut Model,
        sim_now: f64,
        start: Instant,
        out: &model::Out<'_>,
    ) -> usize {
        let n = self.batch.recv(self.socket).unwrap_or(0);
        let at = Instant::now();
        for i in 0..n {
            if let Some((bytes, Some(from))) = self.batch.datagram(i) {
                let d = datagram(at, from, bytes, self.port);
                model.handle_incoming(Incoming::Datagram(d), sim_now, start, out);
            }
        }
        n
    }

    fn set_timeout(&mut self, timeout: Duration) -> std::io::Result<()> {
        if self.timeout != Some(timeout) {
            self.socket.set_read_timeout(Some(timeout))?;
            self.timeout = Some(timeout);
        }
        Ok(())
    }
}

fn datagram(at: Instant, from: std::net::SocketAddr, bytes: &[u8], port: Port) -> Datagram {
    let len = bytes.len().min(RX_MAX);
    let mut data = [0u8; RX_MAX];
    data[..len].copy_from_slice(&bytes[..len]);
    Datagram {
        at,
        from,
        len,
        data,
        port,
    }
}
