//! Seeded datagram faults on one outgoing link (measurements or RDT records): loss, a fixed
//! delay plus uniform jitter, duplication, reordering (held back until after the next one),
//! detectable corruption and a blackout window. Pure: datagrams go in with a time and an
//! index, come out when their release time has passed. Same seed, same indices, same faults.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use serde::Serialize;

use crate::random::{Draw, Stream};

/// Largest datagram a link carries (an RDT datagram of 40 records plus corruption slack).
pub const MAX_DATAGRAM: usize = 1536;

/// Datagrams a link can hold at once (delayed, duplicated); more are dropped and counted.
pub const LINK_CAPACITY: usize = 512;

/// How corruption is made detectable for the protocol on the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Protocol {
    /// FRI measurement: truncated, oversized, wrong `datagramId` or wrong `packetSize`.
    Fri,
    /// RDT: a length that is not a multiple of 36.
    Rdt,
}

/// Fault settings of one link (from the scenario's `[faults]`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkFaults {
    /// Drop probability.
    pub loss: f64,
    /// Fixed delay, s.
    pub delay_s: f64,
    /// Extra delay uniform in [0, jitter_s], s.
    pub jitter_s: f64,
    /// Duplicate probability.
    pub duplicate: f64,
    /// Reorder probability.
    pub reorder: f64,
    /// Corruption probability.
    pub corrupt: f64,
    /// Nothing passes in `[t0, t1)`.
    pub blackout: Option<[f64; 2]>,
}

impl LinkFaults {
    /// True when no fault can happen (datagrams pass straight through).
    pub fn is_clean(&self) -> bool {
        *self == Self::default()
    }
}

/// What the link did, for the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct FaultCounters {
    /// Datagrams offered.
    pub offered: u64,
    /// Dropped by the loss rate.
    pub lost: u64,
    /// Dropped in the blackout window.
    pub blackout: u64,
    /// Given a nonzero delay.
    pub delayed: u64,
    /// Sent twice.
    pub duplicated: u64,
    /// Held back behind the next one.
    pub reordered: u64,
    /// Mangled.
    pub corrupted: u64,
    /// Dropped because the link was full.
    pub overflow: u64,
}

#[derive(Debug, Clone)]
struct Slot {
    release: f64,
    order: u64,
    len: usize,
    data: Box<[u8; MAX_DATAGRAM]>,
}

/// One direction of a faulty wire.
#[derive(Debug, Clone)]
pub struct FaultyLink {
    faults: LinkFaults,
    protocol: Protocol,
    seed: u64,
    stream: Stream,
    queue: Vec<Slot>,
    // Boxed so a buffer moves between the free list and the queue without copying.
    #[allow(clippy::vec_box)]
    free: Vec<Box<[u8; MAX_DATAGRAM]>>,
    held: Option<Slot>,
    order: u64,
    counters: FaultCounters,
}

impl FaultyLink {
    /// A link with its buffers allocated up front.
    pub fn new(faults: LinkFaults, protocol: Protocol, seed: u64, stream: Stream) -> Self {
        let free = (0..LINK_CAPACITY + 1)
            .map(|_| Box::new([0u8; MAX_DATAGRAM]))
            .collect();
        Self {
            faults,
            protocol,
            seed,
            stream,
            queue: Vec::with_capacity(LINK_CAPACITY),
            free,
            held: None,
            order: 0,
            counters: FaultCounters::default(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> FaultCounters {
        self.counters
    }

    fn slot(&mut self, release: f64, bytes: &[u8]) -> Option<Slot> {
        let Some(mut data) = self.free.pop() else {
            self.counters.overflow += 1;
            return None;
        };
        let len = bytes.len().min(MAX_DATAGRAM);
        data[..len].copy_from_slice(&bytes[..len]);
        self.order += 1;
        Some(Slot {
            release,
            order: self.order,
            len,
            data,
        })
    }

    fn enqueue(&mut self, slot: Slot) {
        if self.queue.len() >= LINK_CAPACITY {
            self.counters.overflow += 1;
            self.free.push(slot.data);
            return;
        }
        self.queue.push(slot);
    }

    /// Offers a datagram created at `now` s; `index` numbers it for the fault draws.
    pub fn offer(&mut self, now: f64, index: u64, bytes: &[u8]) {
        self.counters.offered += 1;
        if self
            .faults
            .blackout
            .is_some_and(|[a, b]| now >= a && now < b)
        {
            self.counters.blackout += 1;
            return;
        }
        let mut draw = Draw::at(self.seed, self.stream, index);
        let (lose, jitter, dup, reorder, corrupt) = (
            draw.uniform(),
            draw.uniform(),
            draw.uniform(),
            draw.uniform(),
            draw.uniform(),
        );
        let f = self.faults;
        if lose < f.loss {
            self.counters.lost += 1;
            return;
        }
        let delay = f.delay_s + jitter * f.jitter_s;
        if delay > 0.0 {
            self.counters.delayed += 1;
        }
        let Some(mut slot) = self.slot(now + delay, bytes) else {
            return;
        };
        if corrupt < f.corrupt {
            self.counters.corrupted += 1;
            slot.len = mangle(self.protocol, &mut slot.data[..], slot.len, draw.next_u64());
        }
        let copy = if dup < f.duplicate {
            self.counters.duplicated += 1;
            let (release, len) = (slot.release, slot.len);
            let mut data = [0u8; MAX_DATAGRAM];
            data[..len].copy_from_slice(&slot.data[..len]);
            self.slot(release, &data[..len])
        } else {
            None
        };
        // A datagram held for reordering goes out right after this one.
        let previously_held = self.held.take();
        if reorder < f.reorder && previously_held.is_none() {
            self.counters.reordered += 1;
            self.held = Some(slot);
            if let Some(c) = copy {
                self.enqueue(c);
            }
            return;
        }
        let release = slot.release;
        self.enqueue(slot);
        if let Some(c) = copy {
            self.enqueue(c);
        }
        if let Some(mut h) = previously_held {
            h.release = h.release.max(release);
            self.order += 1;
            h.order = self.order;
            self.enqueue(h);
        }
    }

    /// Release time of the next datagram due, s.
    pub fn next_release(&self) -> Option<f64> {
        self.queue.iter().map(|s| s.release).reduce(f64::min)
    }

    /// Copies the next datagram due at `now` into `out` and returns its length.
    pub fn poll(&mut self, now: f64, out: &mut [u8]) -> Option<usize> {
        let (i, _) = self
            .queue
            .iter()
            .enumerate()
            .filter(|(_, s)| s.release <= now)
            .min_by(|(_, a), (_, b)| a.release.total_cmp(&b.release).then(a.order.cmp(&b.order)))?;
        let slot = self.queue.swap_remove(i);
        let len = slot.len.min(out.len());
        out[..len].copy_from_slice(&slot.data[..len]);
        self.free.push(slot.data);
        Some(len)
    }
}

/// Makes a datagram detectably wrong; returns its new length.
fn mangle(protocol: Protocol, data: &mut [u8], len: usize, r: u64) -> usize {
    let mode = r % 4;
    let param = (r >> 8) as usize;
    match protocol {
        Protocol::Fri => match mode {
            0 => 1 + param % len.saturating_sub(1).max(1),
            1 => {
                let extra = 1 + param % 16;
                let new_len = (len + extra).min(data.len());
                data[len..new_len].fill(0xA5);
                new_len
            }
            2 => {
                // head.datagramId
                data[6] ^= 0xFF;
                data[7] ^= 0xFF;
                len
            }
            _ => {
                // head.packetSize
                data[4] ^= 0x5A;
                len
            }
        },
        Protocol::Rdt => {
            let cut = 1 + param % 35;
            if mode < 2 && len > cut {
                len - cut
            } else {
                let new_len = (len + cut).min(data.len());
                data[len..new_len].fill(0xA5);
                new_len
            }
        }
    }
}

/// Random bytes of random length (1..=1000) for the garbage fault, from draw `index`.
pub fn garbage(seed: u64, index: u64, out: &mut [u8]) -> usize {
    let mut draw = Draw::at(seed, Stream::Garbage, index);
    let len = (1 + (draw.next_u64() % 1000) as usize).min(out.len());
    let mut rng = ChaCha8Rng::seed_from_u64(draw.next_u64());
    rng.fill_bytes(&mut out[..len]);
    len
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain(link: &mut FaultyLink, now: f64) -> Vec<Vec<u8>> {
        let mut out = Vec::new();
        let mut buf = [0u8; MAX_DATAGRAM];
        while let Some(n) = link.poll(now, &mut buf) {
            out.push(buf[..n].to_vec());
        }
        out
    }

    #[test]
    fn clean_link_passes_everything_in_order() {
        let mut link = FaultyLink::new(LinkFaults::default(), Protocol::Fri, 1, Stream::FriFaults);
        for k in 0..10u8 {
            link.offer(f64::from(k), u64::from(k), &[k; 8]);
        }
        let got = drain(&mut link, 100.0);
        assert_eq!(got.len(), 10);
        assert!(got.iter().enumerate().all(|(k, d)| d[0] == k as u8));
    }

    #[test]
    fn loss_rate_is_the_configured_one_and_repeats_with_the_seed() {
        let faults = LinkFaults {
            loss: 0.2,
            ..LinkFaults::default()
        };
        let run = |seed| {
            let mut link = FaultyLink::new(faults, Protocol::Fri, seed, Stream::FriFaults);
            let mut kept = Vec::new();
            for k in 0..5000u64 {
                link.offer(k as f64, k, &k.to_le_bytes());
                kept.extend(drain(&mut link, k as f64));
            }
            (kept, link.counters())
        };
        let (a, ca) = run(3);
        let (b, _) = run(3);
        let (c, _) = run(4);
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!((900..1100).contains(&ca.lost), "{}", ca.lost);
    }

    #[test]
    fn delay_duplicate_reorder_corrupt() {
        let faults = LinkFaults {
            delay_s: 0.002,
            jitter_s: 0.001,
            ..LinkFaults::default()
        };
        let mut link = FaultyLink::new(faults, Protocol::Fri, 1, Stream::FriFaults);
        link.offer(0.0, 0, &[1; 916]);
        assert!(drain(&mut link, 0.0019).is_empty());
        assert_eq!(drain(&mut link, 0.0031).len(), 1);

        let dup = LinkFaults {
            duplicate: 1.0,
            ..LinkFaults::default()
        };
        let mut link = FaultyLink::new(dup, Protocol::Fri, 1, Stream::FriFaults);
        link.offer(0.0, 0, &[1; 916]);
        assert_eq!(drain(&mut link, 0.0).len(), 2);

        let re = LinkFaults {
            reorder: 1.0,
            ..LinkFaults::default()
        };
        let mut link = FaultyLink::new(re, Protocol::Fri, 1, Stream::FriFaults);
        link.offer(0.0, 0, &[1; 4]);
        assert!(drain(&mut link, 0.0).is_empty(), "held back");
        link.offer(1.0, 1, &[2; 4]);
        let got = drain(&mut link, 1.0);
        assert_eq!(got, vec![vec![2; 4], vec![1; 4]]);

        let bad = LinkFaults {
            corrupt: 1.0,
            ..LinkFaults::default()
        };
        let mut link = FaultyLink::new(bad, Protocol::Fri, 1, Stream::FriFaults);
        let mut msr = [0u8; 916];
        msr[4..6].copy_from_slice(&916u16.to_le_bytes());
        msr[6..8].copy_from_slice(&0x2006u16.to_le_bytes());
        for k in 0..50 {
            link.offer(0.0, k, &msr);
        }
        for d in drain(&mut link, 0.0) {
            assert!(
                fri::Measurement::parse(&d).is_err(),
                "corruption must be detectable"
            );
        }
        let mut link = FaultyLink::new(bad, Protocol::Rdt, 1, Stream::NetftFaults);
        for k in 0..50 {
            link.offer(0.0, k, &[0u8; 72]);
        }
        assert!(drain(&mut link, 0.0).iter().all(|d| d.len() % 36 != 0));
    }

    #[test]
    fn blackout_drops_everything_in_the_window() {
        let faults = LinkFaults {
            blackout: Some([1.0, 2.0]),
            ..LinkFaults::default()
        };
        let mut link = FaultyLink::new(faults, Protocol::Fri, 1, Stream::FriFaults);
        for k in 0..30u64 {
            link.offer(k as f64 * 0.1, k, &[0; 8]);
        }
        assert_eq!(drain(&mut link, 10.0).len(), 20);
        assert_eq!(link.counters().blackout, 10);
    }

    #[test]
    fn garbage_is_seeded() {
        let mut a = [0u8; 1000];
        let mut b = [0u8; 1000];
        let la = garbage(5, 17, &mut a);
        let lb = garbage(5, 17, &mut b);
        assert_eq!(a[..la], b[..lb]);
        assert!(la >= 1);
    }
}
