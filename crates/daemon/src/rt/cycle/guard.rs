//! What the loop checks on every wake-up, whatever arrived: the robot's liveness (from its
//! own measurements only), the loop's own schedule (stalls), foreign senders, and the rate
//! at which the robot's measurements arrive.

use std::net::SocketAddr;
use std::sync::atomic::Ordering::Relaxed;

use telemetry::EventKind;

use super::{ROBOT_SILENT_PERIODS, RtLoop};
use crate::rt::RtCommand;
use crate::rt::sources::{Source, ipv4_octets};

impl RtLoop {
    /// Sample time, ns.
    pub(super) fn period_ns(&self) -> u64 {
        (self.core.settings().config.robot.sample_time_s * 1e9) as u64
    }

    /// A simulator in lockstep advances (measurements, the box's records) only for an
    /// answer: while the loop answers none on purpose (the auto KRL stop), its world stands
    /// still, and neither the robot's silence nor a waiting sensor is judged.
    pub(super) fn world_paused(&self) -> bool {
        self.pacing.is_none() && self.core.deliberately_silent()
    }

    /// Robot liveness at `now_ns`: silence is the time since the last measurement from the
    /// session's KRC, whatever else arrives on the socket.
    pub(super) fn robot_liveness(&mut self, now_ns: u64) {
        if self.robot_silent || self.last_measurement_ns == 0 || self.world_paused() {
            return;
        }
        let since = now_ns.saturating_sub(self.last_measurement_ns);
        if since <= ROBOT_SILENT_PERIODS * self.period_ns() {
            return;
        }
        self.robot_silent = true;
        // A KRC that comes back may be a restarted one on a new port: a new session.
        self.sources.release();
        self.monitor.robot_source_port.store(0, Relaxed);
        if let Some(watch) = self.pacing.as_mut() {
            watch.restart();
        }
        self.monitor.robot_silent.store(1, Relaxed);
        self.monitor.robot_silences.fetch_add(1, Relaxed);
        let after_ms = u32::try_from(since / 1_000_000).unwrap_or(u32::MAX);
        self.raise(now_ns, EventKind::RobotSilent { after_ms });
    }

    /// A measurement from the robot arrived from `source` (received at `rx_ns`).
    pub(super) fn robot_heard(&mut self, source: SocketAddr, rx_ns: u64) {
        if self.sources.locked().is_none() {
            self.sources.lock(source);
            self.monitor
                .robot_source_port
                .store(u64::from(source.port()), Relaxed);
        }
        if self.robot_silent {
            self.robot_silent = false;
            self.monitor.robot_silent.store(0, Relaxed);
            let silent_ms = rx_ns.saturating_sub(self.last_measurement_ns) / 1_000_000;
            self.raise(rx_ns, EventKind::RobotBack { silent_ms });
        }
        self.last_measurement_ns = rx_ns;
        self.monitor.last_measurement_ns.store(rx_ns, Relaxed);
    }

    /// Whether a datagram from `source` (at `now_ns`) is the robot's; a foreign one is
    /// counted, and reported when due (its first datagram, then every 10 s).
    pub(super) fn screen_source(&mut self, source: &SocketAddr, now_ns: u64) -> bool {
        match self.sources.classify(source, now_ns) {
            Source::Robot => true,
            Source::Foreign { report } => {
                self.monitor.foreign_fri.fetch_add(1, Relaxed);
                self.monitor
                    .foreign_fri_unlisted
                    .store(self.sources.others, Relaxed);
                if let Some(datagrams) = report {
                    self.raise(
                        now_ns,
                        EventKind::ForeignSender {
                            ip: ipv4_octets(source),
                            port: source.port(),
                            datagrams,
                        },
                    );
                }
                false
            }
        }
    }

    /// The loop woke up at `now_ns`: a gap since the wake-up before longer than any wait of
    /// the loop is a stall. The cycles it missed count as deadline misses when the robot was
    /// there to miss them.
    pub(super) fn check_schedule(&mut self, now_ns: u64) {
        let Some(stall) = self.stall.wake(now_ns) else {
            return;
        };
        let gap_ms = stall.gap_ns / 1_000_000;
        let robot_was_there = !self.robot_silent && self.last_measurement_ns != 0;
        let m = &self.monitor;
        m.stalls.fetch_add(1, Relaxed);
        m.last_stall_ms.store(gap_ms, Relaxed);
        m.last_stall_cycle.store(self.core.cycle(), Relaxed);
        if robot_was_there {
            self.deadline_misses += u64::from(stall.missed_cycles);
            m.deadline_misses.store(self.deadline_misses, Relaxed);
        }
        // What follows the stall is a backlog, not the robot's pace.
        if let Some(watch) = self.pacing.as_mut() {
            watch.restart();
        }
        self.raise(
            now_ns,
            EventKind::Stall {
                gap_ms,
                missed_cycles: if robot_was_there {
                    stall.missed_cycles
                } else {
                    0
                },
            },
        );
    }

    /// A fresh measurement received at `rx_ns` with `sendSeqCount` `seq`, announcing
    /// `announced_s`: its arrival rate, and an `arrival_rate` fault when a window of them
    /// arrived faster or slower than announced (`realtime.pacing = "sample_time"`).
    pub(super) fn check_pacing(&mut self, rx_ns: u64, seq: u16, announced_s: f64) {
        let Some(watch) = self.pacing.as_mut() else {
            return;
        };
        let violation = watch.observe(rx_ns, seq, announced_s);
        self.monitor.early_arrivals.store(watch.early, Relaxed);
        self.monitor.late_arrivals.store(watch.late, Relaxed);
        if let Some(v) = violation {
            let events = self.core.apply(RtCommand::ArrivalRate {
                mean_period_s: v.mean_period_s,
                announced_s: v.announced_s,
            });
            self.publish(&events);
        }
    }
}
