//! The few OS calls std does not offer: kernel receive timestamps (`SO_TIMESTAMPNS` with
//! `recvmsg`), batched receives (`recvmmsg`), `CLOCK_REALTIME`, SCHED_FIFO and SCHED_IDLE, CPU affinity and
//! `mlockall`. Each `unsafe`
//! block is a plain libc call on memory owned by the caller.
#![allow(unsafe_code)]

use std::io;
use std::mem::{MaybeUninit, size_of, zeroed};
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, SocketAddrV4, SocketAddrV6, UdpSocket};
use std::os::fd::AsRawFd;

/// `CLOCK_REALTIME` in ns since the epoch (the clock `SO_TIMESTAMPNS` stamps with).
pub fn realtime_ns() -> u64 {
    let mut ts = MaybeUninit::<libc::timespec>::uninit();
    // SAFETY: clock_gettime writes one timespec into the pointer we own.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, ts.as_mut_ptr()) };
    if rc != 0 {
        return 0;
    }
    // SAFETY: rc == 0, so the timespec was written.
    let ts = unsafe { ts.assume_init() };
    timespec_ns(&ts)
}

/// Waits until `socket` has a datagram or `timeout_ns` has passed (`ppoll`); true when a
/// datagram is waiting.
pub fn wait_readable(socket: &UdpSocket, timeout_ns: u64) -> bool {
    let mut fd = libc::pollfd {
        fd: socket.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: (timeout_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (timeout_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: one valid pollfd and a valid timespec, both outliving the call.
    let n = unsafe { libc::ppoll(&raw mut fd, 1, &raw const ts, std::ptr::null()) };
    n > 0
}

fn timespec_ns(ts: &libc::timespec) -> u64 {
    (ts.tv_sec.max(0) as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec.max(0) as u64)
}

/// Asks the kernel to stamp every datagram received on `socket`.
pub fn enable_timestamps(socket: &UdpSocket) -> io::Result<()> {
    let on: libc::c_int = 1;
    // SAFETY: setsockopt reads `size_of::<c_int>()` bytes from `&on`.
    let rc = unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_TIMESTAMPNS,
            (&raw const on).cast(),
            size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// One datagram: its length, source and kernel receive time (ns since the epoch; the time
/// after the call if the kernel gave none). Blocks as the socket is set up to (timeouts
/// come back as `WouldBlock`/`TimedOut`).
pub fn recv_timestamped(
    socket: &UdpSocket,
    buf: &mut [u8],
) -> io::Result<(usize, SocketAddr, u64)> {
    // SAFETY: all-zero is a valid sockaddr_storage / msghdr / iovec.
    let mut addr: libc::sockaddr_storage = unsafe { zeroed() };
    let mut control = [0u64; 16];
    let mut iov = libc::iovec {
        iov_base: buf.as_mut_ptr().cast(),
        iov_len: buf.len(),
    };
    // SAFETY: as above.
    let mut msg: libc::msghdr = unsafe { zeroed() };
    msg.msg_name = (&raw mut addr).cast();
    msg.msg_namelen = size_of::<libc::sockaddr_storage>() as libc::socklen_t;
    msg.msg_iov = &raw mut iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.as_mut_ptr().cast();
    msg.msg_controllen = size_of::<[u64; 16]>() as _;
    // SAFETY: every pointer in `msg` points at live buffers of the stated sizes.
    let n = unsafe { libc::recvmsg(socket.as_raw_fd(), &raw mut msg, 0) };
    if n < 0 {
        return Err(io::Error::last_os_error());
    }
    let mut stamp = None;
    // SAFETY: the CMSG macros walk the control buffer the kernel filled, within
    // msg_controllen.
    unsafe {
        let mut cmsg = libc::CMSG_FIRSTHDR(&raw const msg);
        while !cmsg.is_null() {
            if (*cmsg).cmsg_level == libc::SOL_SOCKET && (*cmsg).cmsg_type == libc::SO_TIMESTAMPNS {
                let ts = std::ptr::read_unaligned(libc::CMSG_DATA(cmsg).cast::<libc::timespec>());
                stamp = Some(timespec_ns(&ts));
            }
            cmsg = libc::CMSG_NXTHDR(&raw const msg, cmsg);
        }
    }
    let source = to_socket_addr(&addr)
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidData, "unknown address family"))?;
    Ok((n as usize, source, stamp.unwrap_or_else(realtime_ns)))
}

/// Datagrams received by one `recvmmsg`: up to `K` of up to `N` bytes each, in buffers
/// allocated once (draining a socket costs one system call instead of one per datagram).
#[derive(Debug)]
pub struct RecvBatch<const K: usize, const N: usize> {
    bufs: Box<[[u8; N]; K]>,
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
    /// Empty, buffers allocated and touched.
    pub fn new() -> Self {
        Self {
            bufs: Box::new([[1; N]; K]),
            lens: [0; K],
            sources: [None; K],
            count: 0,
        }
    }

    /// Receives what is waiting on `socket` without blocking: up to `K` datagrams (0 when
    /// none). Longer datagrams are cut to `N` bytes (and so fail their size check later).
    ///
    /// # Errors
    /// The OS error of `recvmmsg`, except "would block".
    pub fn recv(&mut self, socket: &UdpSocket) -> io::Result<usize> {
        self.count = 0;
        // SAFETY: all-zero is a valid sockaddr_storage / iovec / mmsghdr.
        let mut addrs: [libc::sockaddr_storage; K] = unsafe { zeroed() };
        let mut iovs: [libc::iovec; K] = unsafe { zeroed() };
        let mut msgs: [libc::mmsghdr; K] = unsafe { zeroed() };
        for ((buf, iov), (msg, addr)) in self
            .bufs
            .iter_mut()
            .zip(iovs.iter_mut())
            .zip(msgs.iter_mut().zip(addrs.iter_mut()))
        {
            iov.iov_base = buf.as_mut_ptr().cast();
            iov.iov_len = N;
            msg.msg_hdr.msg_name = (addr as *mut libc::sockaddr_storage).cast();
            msg.msg_hdr.msg_namelen = size_of::<libc::sockaddr_storage>() as libc::socklen_t;
            msg.msg_hdr.msg_iov = iov;
            msg.msg_hdr.msg_iovlen = 1;
        }
        // SAFETY: `msgs` holds K headers whose pointers refer to live buffers of the stated
        // sizes (`addrs`, `iovs`, `self.bufs`), all outliving the call.
        let n = unsafe {
            libc::recvmmsg(
                socket.as_raw_fd(),
                msgs.as_mut_ptr(),
                K as libc::c_uint,
                libc::MSG_DONTWAIT,
                std::ptr::null_mut(),
            )
        };
        if n < 0 {
            let e = io::Error::last_os_error();
            return if e.kind() == io::ErrorKind::WouldBlock {
                Ok(0)
            } else {
                Err(e)
            };
        }
        let n = n as usize;
        for i in 0..n {
            self.lens[i] = (msgs[i].msg_len as usize).min(N);
            self.sources[i] = to_socket_addr(&addrs[i]);
        }
        self.count = n;
        Ok(n)
    }

    /// Datagram `i` of the last receive and its source (`None` for an unknown family).
    pub fn datagram(&self, i: usize) -> Option<(&[u8], Option<SocketAddr>)> {
        (i < self.count).then(|| (&self.bufs[i][..self.lens[i]], self.sources[i]))
    }

    /// The batch size `K`.
    pub const fn capacity(&self) -> usize {
        K
    }
}

fn to_socket_addr(addr: &libc::sockaddr_storage) -> Option<SocketAddr> {
    match i32::from(addr.ss_family) {
        libc::AF_INET => {
            // SAFETY: the family says the storage holds a sockaddr_in.
            let a: libc::sockaddr_in =
                unsafe { std::ptr::read((addr as *const libc::sockaddr_storage).cast()) };
            let ip = Ipv4Addr::from(u32::from_be(a.sin_addr.s_addr));
            Some(SocketAddr::V4(SocketAddrV4::new(
                ip,
                u16::from_be(a.sin_port),
            )))
        }
        libc::AF_INET6 => {
            // SAFETY: the family says the storage holds a sockaddr_in6.
            let a: libc::sockaddr_in6 =
                unsafe { std::ptr::read((addr as *const libc::sockaddr_storage).cast()) };
            let ip = Ipv6Addr::from(a.sin6_addr.s6_addr);
            Some(SocketAddr::V6(SocketAddrV6::new(
                ip,
                u16::from_be(a.sin6_port),
                a.sin6_flowinfo,
                a.sin6_scope_id,
            )))
        }
        _ => None,
    }
}

/// SCHED_FIFO at `priority` for the calling thread.
pub fn set_fifo(priority: i32) -> io::Result<()> {
    set_policy(libc::SCHED_FIFO, priority)
}

/// SCHED_IDLE (below every nice level) for the calling thread.
pub fn set_sched_idle() -> io::Result<()> {
    set_policy(libc::SCHED_IDLE, 0)
}

fn set_policy(policy: libc::c_int, priority: i32) -> io::Result<()> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: pthread_self is the calling thread; param is read only.
    let rc = unsafe { libc::pthread_setschedparam(libc::pthread_self(), policy, &raw const param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::from_raw_os_error(rc))
    }
}

/// Pins the calling thread to `cpu`.
pub fn set_affinity(cpu: usize) -> io::Result<()> {
    if cpu >= libc::CPU_SETSIZE as usize {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "cpu index beyond CPU_SETSIZE",
        ));
    }
    // SAFETY: an all-zero cpu_set_t is the empty set; CPU_SET stays in bounds (checked above);
    // sched_setaffinity(0) applies to the calling thread.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, size_of::<libc::cpu_set_t>(), &raw const set)
    };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// `mlockall(MCL_CURRENT | MCL_FUTURE)`.
pub fn lock_memory() -> io::Result<()> {
    // SAFETY: no pointers involved.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}
