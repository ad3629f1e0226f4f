//! UDP receives with kernel timestamps, batched receives and the readiness wait.

use std::io::IoSliceMut;
use std::net::{SocketAddr, UdpSocket};
use std::os::fd::{AsFd, AsRawFd};
use std::time::Duration;

use nix::errno::Errno;
use nix::poll::{PollFd, PollFlags, ppoll};
use nix::sys::socket::{
    ControlMessageOwned, MsgFlags, MultiHeaders, SockaddrStorage, recvmmsg, recvmsg, setsockopt,
    sockopt,
};
use nix::sys::time::TimeSpec;

use crate::{Error, session_ns, session_of_kernel_stamp, timespec_ns};

/// Bytes of control-message space for one receive: a `SO_TIMESTAMPNS` message takes
/// `CMSG_SPACE(16)` = 32 on 64-bit Linux; the rest is slack for a message we did not ask for
/// (which the kernel would otherwise cut, flagging `MSG_CTRUNC`).
const CONTROL_BYTES: usize = 64;

/// Control-message buffer, aligned as a `cmsghdr` must be.
#[repr(C, align(8))]
struct ControlBuf([u8; CONTROL_BYTES]);

/// Asks the kernel to stamp every datagram received on `socket` (`SO_TIMESTAMPNS`,
/// `CLOCK_REALTIME`), for [`recv_timestamped`].
///
/// # Errors
/// [`Error::Os`] if the option is refused.
pub fn enable_timestamps(socket: &UdpSocket) -> Result<(), Error> {
    setsockopt(socket, sockopt::ReceiveTimestampns, &true)
        .map_err(Error::os("setsockopt SO_TIMESTAMPNS"))
}

/// Receives one datagram into `buf`: its length (at most `buf.len()`; a longer datagram is
/// cut), its source and its kernel receive time on the session clock, ns since the epoch
/// ([`crate::session_of_kernel_stamp`]; the time after the call when the kernel gave none,
/// e.g. without [`enable_timestamps`]).
/// Blocks as the socket is set up to; allocates nothing.
///
/// # Errors
/// [`Error::Os`] from `recvmsg` ([`Error::is_timeout`] tells a read timeout or an empty
/// non-blocking socket); [`Error::UnknownFamily`] for a source that is not IP.
pub fn recv_timestamped(
    socket: &UdpSocket,
    buf: &mut [u8],
) -> Result<(usize, SocketAddr, u64), Error> {
    let mut control = ControlBuf([0; CONTROL_BYTES]);
    let mut iov = [IoSliceMut::new(buf)];
    let msg = recvmsg::<SockaddrStorage>(
        socket.as_raw_fd(),
        &mut iov,
        Some(&mut control.0),
        MsgFlags::empty(),
    )
    .map_err(Error::os("recvmsg"))?;
    let mut stamp = None;
    // A cut control buffer (`Err`) just means no stamp: fall back to the clock.
    if let Ok(cmsgs) = msg.cmsgs() {
        for cmsg in cmsgs {
            if let ControlMessageOwned::ScmTimestampns(ts) = cmsg {
                stamp = Some(timespec_ns(ts.tv_sec(), ts.tv_nsec()));
            }
        }
    }
    let source = msg
        .address
        .as_ref()
        .and_then(to_socket_addr)
        .ok_or(Error::UnknownFamily { call: "recvmsg" })?;
    let stamp = stamp.map_or_else(session_ns, session_of_kernel_stamp);
    Ok((msg.bytes, source, stamp))
}

/// Waits until `socket` has a datagram or `timeout_ns` (ns) has passed (`ppoll`, so the
/// timeout is not rounded to milliseconds); true when a datagram is waiting. An interrupted
/// or failed wait is false, as a timeout.
pub fn wait_readable(socket: &UdpSocket, timeout_ns: u64) -> bool {
    let mut fds = [PollFd::new(socket.as_fd(), PollFlags::POLLIN)];
    let timeout = TimeSpec::from(Duration::from_nanos(timeout_ns));
    ppoll(&mut fds, Some(timeout), None).is_ok_and(|n| n > 0)
}

/// The `recvmmsg` headers; see the `Send` impl.
#[derive(Debug)]
struct Headers(MultiHeaders<SockaddrStorage>);

// SAFETY: `MultiHeaders` is not `Send` only because its `mmsghdr`s hold raw pointers. Those
// point into its own boxed address storage (which moves with it, the heap memory staying put)
// and, during a `RecvBatch::recv` call only, into the batch's own boxed buffers; nothing is
// shared with another thread, so moving the whole to another thread is sound.
#[allow(unsafe_code)]
unsafe impl Send for Headers {}

/// Datagrams received by one `recvmmsg`: up to `K` of up to `N` bytes each, into buffers
/// allocated once by [`RecvBatch::new`] (draining a socket costs one system call instead of
/// one per datagram, and no allocation).
#[derive(Debug)]
pub struct RecvBatch<const K: usize, const N: usize> {
    bufs: Box<[[u8; N]; K]>,
    headers: Headers,
    lens: [usize; K],
    sources: [Option<SocketAddr>; K],
    count: usize,
}

impl<const K: usize, const N: usize> Default for RecvBatch<K, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const K: usize, const N: usize> RecvBatch<K, N> {
    /// Empty; buffers allocated and touched (so no page fault waits in the first receive).
    pub fn new() -> Self {
        Self {
            bufs: Box::new([[1; N]; K]),
            headers: Headers(MultiHeaders::preallocate(K, None)),
            lens: [0; K],
            sources: [None; K],
            count: 0,
        }
    }

    /// Receives what is waiting on `socket` without blocking: up to `K` datagrams (0 when
    /// none). Longer datagrams are cut to `N` bytes (and so fail their size check later).
    ///
    /// # Errors
    /// [`Error::Os`] from `recvmmsg`, except "nothing waiting".
    pub fn recv(&mut self, socket: &UdpSocket) -> Result<usize, Error> {
        self.count = 0;
        let mut iovs: [[IoSliceMut<'_>; 1]; K] =
            self.bufs.each_mut().map(|buf| [IoSliceMut::new(buf)]);
        let received = match recvmmsg(
            socket.as_raw_fd(),
            &mut self.headers.0,
            iovs.iter_mut(),
            MsgFlags::MSG_DONTWAIT,
            None,
        ) {
            Ok(received) => received,
            Err(Errno::EAGAIN) => return Ok(0),
            Err(errno) => {
                return Err(Error::Os {
                    call: "recvmmsg",
                    errno,
                });
            }
        };
        let mut n = 0;
        for ((msg, len), source) in received
            .zip(self.lens.iter_mut())
            .zip(self.sources.iter_mut())
        {
            *len = msg.bytes.min(N);
            *source = msg.address.as_ref().and_then(to_socket_addr);
            n += 1;
        }
        self.count = n;
        Ok(n)
    }

    /// Datagram `i` of the last receive and its source (`None` for a family that is not IP).
    pub fn datagram(&self, i: usize) -> Option<(&[u8], Option<SocketAddr>)> {
        (i < self.count).then(|| (&self.bufs[i][..self.lens[i]], self.sources[i]))
    }

    /// The batch size `K`.
    pub const fn capacity(&self) -> usize {
        K
    }
}

/// An IPv4 or IPv6 socket address as `std`'s (`None` for another family).
fn to_socket_addr(addr: &SockaddrStorage) -> Option<SocketAddr> {
    addr.as_sockaddr_in()
        .map(|a| SocketAddr::from(*a))
        .or_else(|| addr.as_sockaddr_in6().map(|a| SocketAddr::from(*a)))
}

#[cfg(test)]
mod tests {
    use std::net::Ipv4Addr;
    use std::time::Instant;

    use super::*;

    const WAIT: Duration = Duration::from_secs(2);

    fn pair() -> (UdpSocket, UdpSocket) {
        let rx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind rx");
        let tx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind tx");
        rx.set_read_timeout(Some(WAIT)).expect("timeout");
        (rx, tx)
    }

    #[test]
    fn the_stamp_is_the_kernels_arrival_time() {
        let (rx, tx) = pair();
        enable_timestamps(&rx).expect("SO_TIMESTAMPNS");
        let before = session_ns();
        tx.send_to(b"hello", rx.local_addr().expect("addr"))
            .expect("send");
        // Received 20 ms after it arrived: a kernel stamp is that much older than the
        // receive, a stamp taken at the receive would not be.
        let hold = Duration::from_millis(20);
        std::thread::sleep(hold);
        let mut buf = [0u8; 64];
        let (n, source, stamp) = recv_timestamped(&rx, &mut buf).expect("receive");
        let after = session_ns();
        assert_eq!(&buf[..n], b"hello");
        assert_eq!(source, tx.local_addr().expect("addr"));
        assert!(stamp >= before, "stamp {stamp} before the send {before}");
        assert!(
            after - stamp >= hold.as_nanos() as u64,
            "stamp {stamp} is not the arrival ({} ns before the receive ended)",
            after - stamp
        );
    }

    #[test]
    fn without_timestamps_the_stamp_is_the_time_of_the_receive() {
        let (rx, tx) = pair();
        tx.send_to(b"x", rx.local_addr().expect("addr"))
            .expect("send");
        std::thread::sleep(Duration::from_millis(20));
        let before_receive = session_ns();
        let mut buf = [0u8; 8];
        let (n, _, stamp) = recv_timestamped(&rx, &mut buf).expect("receive");
        assert_eq!(n, 1);
        assert!(stamp >= before_receive);
    }

    #[test]
    fn a_long_datagram_is_cut_to_the_buffer() {
        let (rx, tx) = pair();
        enable_timestamps(&rx).expect("SO_TIMESTAMPNS");
        tx.send_to(&[7u8; 100], rx.local_addr().expect("addr"))
            .expect("send");
        let mut buf = [0u8; 10];
        let (n, _, _) = recv_timestamped(&rx, &mut buf).expect("receive");
        assert_eq!(n, 10);
        assert_eq!(buf, [7u8; 10]);
    }

    #[test]
    fn a_read_timeout_is_a_timeout() {
        let (rx, _tx) = pair();
        rx.set_read_timeout(Some(Duration::from_millis(5)))
            .expect("timeout");
        let e = recv_timestamped(&rx, &mut [0u8; 8]).expect_err("nothing was sent");
        assert!(e.is_timeout(), "{e}");
        rx.set_nonblocking(true).expect("non-blocking");
        let e = recv_timestamped(&rx, &mut [0u8; 8]).expect_err("nothing was sent");
        assert!(e.is_timeout(), "{e}");
    }

    #[test]
    fn wait_readable_sees_a_datagram_and_times_out_without() {
        let (rx, tx) = pair();
        let start = Instant::now();
        assert!(!wait_readable(&rx, 5_000_000));
        assert!(start.elapsed() >= Duration::from_millis(5));
        tx.send_to(b"x", rx.local_addr().expect("addr"))
            .expect("send");
        assert!(wait_readable(&rx, WAIT.as_nanos() as u64));
    }

    /// A received datagram and its source.
    type Got = (Vec<u8>, Option<SocketAddr>);

    /// Receives batches until `want` datagrams came or [`WAIT`] passed; the datagrams and
    /// the largest batch seen.
    fn drain<const K: usize, const N: usize>(
        batch: &mut RecvBatch<K, N>,
        rx: &UdpSocket,
        want: usize,
    ) -> (Vec<Got>, usize) {
        let deadline = Instant::now() + WAIT;
        let mut got = Vec::new();
        let mut largest = 0;
        while got.len() < want && Instant::now() < deadline {
            if !wait_readable(rx, 10_000_000) {
                continue;
            }
            let n = batch.recv(rx).expect("recvmmsg");
            largest = largest.max(n);
            for i in 0..n {
                let (bytes, source) = batch.datagram(i).expect("received");
                got.push((bytes.to_vec(), source));
            }
            assert!(batch.datagram(n).is_none());
        }
        (got, largest)
    }

    #[test]
    fn a_batch_takes_what_waits_up_to_its_capacity() {
        let (rx, tx) = pair();
        let mut batch = RecvBatch::<4, 8>::new();
        assert_eq!(batch.capacity(), 4);
        assert_eq!(batch.recv(&rx), Ok(0), "nothing waits");
        let to = rx.local_addr().expect("addr");
        let sent: Vec<Vec<u8>> = (0..6u8).map(|i| vec![i; usize::from(i) + 1]).collect();
        for d in &sent {
            tx.send_to(d, to).expect("send");
        }
        // One longer than a buffer: cut to N bytes.
        tx.send_to(&[9u8; 20], to).expect("send");
        let (got, largest) = drain(&mut batch, &rx, 7);
        assert_eq!(largest, 4, "one call takes at most K");
        let from = Some(tx.local_addr().expect("addr"));
        let mut expected: Vec<_> = sent.into_iter().map(|d| (d, from)).collect();
        expected.push((vec![9u8; 8], from));
        assert_eq!(got, expected);
    }

    #[test]
    fn a_batch_moves_to_another_thread() {
        let (rx, tx) = pair();
        let mut batch = RecvBatch::<2, 4>::new();
        tx.send_to(b"ab", rx.local_addr().expect("addr"))
            .expect("send");
        let got = std::thread::spawn(move || drain(&mut batch, &rx, 1).0)
            .join()
            .expect("thread");
        assert_eq!(got[0].0, b"ab");
    }
}
