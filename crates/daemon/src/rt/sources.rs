//! Who may speak for the robot: the session's KRC is one address, and everything else on the
//! FRI socket is a foreign sender, counted by address.
//!
//! With `network.robot_address` as IP:PORT that address is the KRC. With an IP alone (the
//! shipped form: the KRC picks its source port) the session locks to the port of the first
//! measurement and treats other ports of that IP as foreign; the lock is released when the
//! robot goes silent, so a KRC restarted on a new port is a new session once the old one has
//! gone quiet, never a second voice beside it.

use std::net::{IpAddr, SocketAddr};

use super::RobotFilter;

/// Foreign senders tracked by address; more are counted together.
pub(crate) const FOREIGN_SLOTS: usize = 8;
/// A foreign sender is reported (an event, a journal warning) at its first datagram and then
/// at most this often, ns.
pub(crate) const FOREIGN_REPORT_EVERY_NS: u64 = 10_000_000_000;

/// What a datagram's source is to the session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Source {
    /// The session's KRC (or the first measurement of a session, which locks it).
    Robot,
    /// Someone else; `report` carries the datagrams from it so far when it is time to say so.
    Foreign {
        /// `Some(datagrams so far)` when this datagram should be reported.
        report: Option<u64>,
    },
}

#[derive(Debug, Clone, Copy)]
struct Foreign {
    addr: SocketAddr,
    datagrams: u64,
    reported_ns: u64,
}

/// The robot's address (configured, then locked) and the foreign senders seen.
#[derive(Debug, Clone)]
pub(crate) struct RobotSources {
    configured: RobotFilter,
    locked: Option<SocketAddr>,
    foreign: [Option<Foreign>; FOREIGN_SLOTS],
    /// Foreign datagrams from senders beyond the table's slots.
    pub(crate) others: u64,
}

impl RobotSources {
    pub(crate) fn new(configured: RobotFilter) -> Self {
        Self {
            configured,
            locked: None,
            foreign: [None; FOREIGN_SLOTS],
            others: 0,
        }
    }

    /// The address the session is locked to (`None`: not yet, or released).
    pub(crate) fn locked(&self) -> Option<SocketAddr> {
        self.locked
    }

    /// Whether `source` is the session's KRC, without changing anything.
    pub(crate) fn is_robot(&self, source: &SocketAddr) -> bool {
        self.configured.accepts(source) && self.locked.is_none_or(|l| l == *source)
    }

    /// Classifies a datagram from `source` received at `now_ns`: the robot, or a foreign
    /// sender (counted, and reported when due). A measurement from the configured address
    /// while unlocked does not lock yet: [`Self::lock`] does, once it parsed.
    pub(crate) fn classify(&mut self, source: &SocketAddr, now_ns: u64) -> Source {
        if self.is_robot(source) {
            return Source::Robot;
        }
        let slot = self
            .foreign
            .iter()
            .position(|f| f.is_some_and(|f| f.addr == *source))
            .or_else(|| self.foreign.iter().position(Option::is_none));
        let Some(i) = slot else {
            self.others += 1;
            return Source::Foreign { report: None };
        };
        let entry = self.foreign[i].get_or_insert(Foreign {
            addr: *source,
            datagrams: 0,
            reported_ns: 0,
        });
        entry.datagrams += 1;
        let due = entry.datagrams == 1
            || now_ns.saturating_sub(entry.reported_ns) >= FOREIGN_REPORT_EVERY_NS;
        if due {
            entry.reported_ns = now_ns;
        }
        Source::Foreign {
            report: due.then_some(entry.datagrams),
        }
    }

    /// A valid measurement came from `source` (which [`Self::classify`] took for the robot):
    /// the session is its from now on.
    pub(crate) fn lock(&mut self, source: SocketAddr) {
        self.locked = Some(source);
    }

    /// The robot went silent: the next KRC to speak from the configured address starts a new
    /// session (a restarted KRC picks a new source port).
    pub(crate) fn release(&mut self) {
        self.locked = None;
    }
}

/// The IPv4 octets of `addr` for an event (`0.0.0.0` for IPv6).
pub(crate) fn ipv4_octets(addr: &SocketAddr) -> [u8; 4] {
    match addr.ip() {
        IpAddr::V4(v4) => v4.octets(),
        IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or([0; 4], |v4| v4.octets()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(s: &str) -> SocketAddr {
        s.parse().unwrap()
    }

    fn ip_only() -> RobotFilter {
        RobotFilter {
            ip: "127.0.0.1".parse().unwrap(),
            port: None,
        }
    }

    #[test]
    fn an_ip_only_address_locks_to_the_first_port_and_treats_others_as_foreign() {
        let mut s = RobotSources::new(ip_only());
        let krc = addr("127.0.0.1:49152");
        let intruder = addr("127.0.0.1:40000");
        assert_eq!(s.classify(&krc, 0), Source::Robot);
        s.lock(krc);
        assert_eq!(
            s.classify(&intruder, 1),
            Source::Foreign { report: Some(1) }
        );
        assert_eq!(s.classify(&intruder, 2), Source::Foreign { report: None });
        assert_eq!(s.classify(&krc, 3), Source::Robot);
        // Reported again after the interval, with the count.
        assert_eq!(
            s.classify(&intruder, 2 + FOREIGN_REPORT_EVERY_NS),
            Source::Foreign { report: Some(3) }
        );
        // Silent: the next KRC may come from another port.
        s.release();
        assert_eq!(s.classify(&intruder, 0), Source::Robot);
    }

    #[test]
    fn another_ip_is_foreign_and_the_table_overflows_into_one_count() {
        let mut s = RobotSources::new(ip_only());
        for port in 0..FOREIGN_SLOTS as u16 + 3 {
            let a = SocketAddr::from(([10, 0, 0, 1], 1000 + port));
            assert!(matches!(s.classify(&a, 0), Source::Foreign { .. }));
        }
        assert_eq!(s.others, 3);
        assert_eq!(ipv4_octets(&addr("10.0.0.1:5")), [10, 0, 0, 1]);
        assert_eq!(ipv4_octets(&addr("[::1]:5")), [0; 4]);
    }
}
