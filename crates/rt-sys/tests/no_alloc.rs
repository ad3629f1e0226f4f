//! The receive calls allocate nothing once set up (they run on the RT thread every cycle).

use std::net::{Ipv4Addr, UdpSocket};
use std::time::Duration;

use rt_sys::{
    RecvBatch, enable_timestamps, realtime_ns, recv_timestamped, session_ns, wait_readable,
};

#[global_allocator]
static GLOBAL: alloc_count::CountingAllocator = alloc_count::CountingAllocator;

#[test]
fn receiving_allocates_nothing() {
    let rx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind rx");
    let tx = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).expect("bind tx");
    rx.set_read_timeout(Some(Duration::from_secs(2)))
        .expect("timeout");
    enable_timestamps(&rx).expect("SO_TIMESTAMPNS");
    let to = rx.local_addr().expect("addr");
    let mut batch = RecvBatch::<4, 64>::new();
    let mut buf = [0u8; 64];
    for d in [&b"one"[..], b"two", b"three"] {
        tx.send_to(d, to).expect("send");
    }
    let mut stamped = None;
    let mut batched = 0;
    let n = alloc_count::allocations_during(|| {
        let _ = realtime_ns();
        let _ = session_ns();
        stamped = recv_timestamped(&rx, &mut buf).ok().map(|(n, _, _)| n);
        if wait_readable(&rx, 1_000_000_000) {
            batched = batch.recv(&rx).unwrap_or(0);
        }
        // Nothing left: the "would block" path.
        let _ = batch.recv(&rx);
        let _ = wait_readable(&rx, 0);
    });
    assert_eq!(stamped, Some(3));
    assert_eq!(batched, 2);
    assert_eq!(n, 0, "allocations on the receive path");
}
