//! The loop itself: the sockets, the sensor stream and the hand-over to the side thread
//! around [`CycleCore`]. Built once by [`RtLoop::new`] (every buffer allocated and touched
//! there); [`RtLoop::run`] then runs until a shutdown completes, without heap allocation.

use std::sync::Arc;
use std::sync::atomic::Ordering::Relaxed;

use crossbeam_channel::{Receiver, Sender, TrySendError};
use fri::Measurement;
use netft::{LinkState, RdtClient, RdtPlausibility, SensorLink};
use telemetry::{CycleRecord, Event, EventKind};

use super::arrival::ArrivalPhase;
use super::core::{CycleCore, EventList};
use super::monitor::Monitor;
use super::sources::RobotSources;
use super::watch::{ArrivalWatch, StallWatch};
use super::{RtCommand, RtSettings, RtSockets, RtStartError, sys};
use crate::config::Pacing;
use latency::Histogram;

mod guard;
mod log_clock;
mod sensor;

/// Channels of the loop.
#[derive(Debug)]
pub(crate) struct Channels {
    pub(crate) commands: Receiver<RtCommand>,
    pub(crate) records: Sender<CycleRecord>,
    pub(crate) events: Sender<Event>,
}

/// Cycles between publishing latency percentiles.
const PERCENTILE_EVERY: u64 = 200;
/// Receive timeouts' worth of time without a measurement after a shutdown request before the
/// loop gives up waiting for the KRC (foreign datagrams do not extend it).
const SHUTDOWN_TIMEOUTS: u64 = 50;
/// The rehearsal starts this long before the next measurement is predicted
/// ([`ArrivalPhase`]; at most a quarter of the sample time), ns: long enough for a cold dry
/// run, short enough that little is evicted again before the measurement (the choice is
/// measured in docs/performance.md, "Rehearsal lead").
const REHEARSAL_LEAD_NS: u64 = 250_000;
/// RDT datagrams taken per system call (a cycle of 5 ms at 1 kHz RDT brings 5).
const RDT_BATCH: usize = 16;
/// No measurement from the session's KRC for more than this many sample times is robot
/// silence (a state of its own in status and the log). It is judged on every wake-up: with
/// nothing else arriving the receive times out after 4 sample times, so silence is noticed
/// at the second timeout in a row (40 ms at 5 ms); foreign datagrams wake the loop sooner.
/// Longer than any burst of loss a working link shows, well before the KRC's own fallback.
pub(crate) const ROBOT_SILENT_PERIODS: u64 = 5;

/// State of the RT loop.
#[derive(Debug)]
pub(crate) struct RtLoop {
    core: CycleCore,
    sockets: RtSockets,
    commands: Receiver<RtCommand>,
    records: Sender<CycleRecord>,
    events: Sender<Event>,
    monitor: Arc<Monitor>,
    rx: Box<[u8; 2048]>,
    /// A second receive buffer, swapped with `rx` when a newer measurement is queued.
    rx_newer: Box<[u8; 2048]>,
    tx: Box<[u8; 512]>,
    /// The sensor's socket buffers, client and link.
    sensor: sensor::SensorPort,
    /// The link state last published (events on a change).
    link_published: Option<LinkState>,
    histogram: Histogram,
    /// The session's KRC and the foreign senders.
    sources: RobotSources,
    /// The arrival rate against the announced sample time (`None`: `realtime.pacing =
    /// "lockstep"`).
    pacing: Option<ArrivalWatch>,
    /// Gaps in the loop's own schedule.
    stall: StallWatch,
    /// The receive timeout, ns.
    timeout_ns: u64,
    /// When the sensor was last serviced on a wake-up without a cycle, ns.
    sensor_serviced_ns: u64,
    /// When the loop started, ns (the shutdown's wait counts from it when no measurement came).
    started_ns: u64,
    /// Kernel receive time of the last measurement from the robot, ns (0: none yet).
    last_measurement_ns: u64,
    robot_silent: bool,
    log_drops: u64,
    /// Events lost and not yet reported in the log (an `EventsLost` event), and in all.
    events_lost: (u64, u64),
    /// The log's time (simulated time in lockstep).
    log_clock: log_clock::LogClock,
    deadline_misses: u64,
    /// The last measurement from the robot (for the rehearsal).
    last_msr: Option<Measurement>,
    /// When the next one should arrive (for the rehearsal).
    arrival: ArrivalPhase,
}

impl RtLoop {
    pub(crate) fn new(
        settings: RtSettings,
        sockets: RtSockets,
        channels: Channels,
        monitor: Arc<Monitor>,
    ) -> Result<Self, RtStartError> {
        let period_ns = (settings.config.robot.sample_time_s * 1e9) as u64;
        let link = SensorLink::new(settings.config.sensor.restart_after_s)
            .map_err(|e| RtStartError::Setup(format!("sensor.{e}")))?;
        let window = 2 * settings.config.sensor.rdt_rate_hz.max(1);
        let sources = RobotSources::new(settings.robot);
        let pacing = (settings.config.realtime.pacing == Pacing::SampleTime)
            .then(|| ArrivalWatch::new(settings.config.robot.sample_time_s));
        let timeout_ns =
            super::receive_timeout(settings.config.robot.sample_time_s).as_nanos() as u64;
        let sensor_address = settings.config.network.sensor_address;
        let lockstep = settings.config.realtime.pacing == Pacing::Lockstep;
        let sample_time_s = settings.config.robot.sample_time_s;
        let core = CycleCore::new(settings)?;
        let mut rt_loop = Self {
            core,
            sockets,
            commands: channels.commands,
            records: channels.records,
            events: channels.events,
            monitor,
            rx: Box::new([0; 2048]),
            rx_newer: Box::new([0; 2048]),
            tx: Box::new([0; 512]),
            sensor: sensor::SensorPort {
                netft_rx: sys::RecvBatch::new(),
                rdt: RdtClient::new(),
                link,
                plausibility: RdtPlausibility::new(window),
                address: sensor_address,
            },
            link_published: None,
            histogram: Histogram::new(),
            sources,
            pacing,
            stall: StallWatch::new(period_ns, timeout_ns),
            timeout_ns,
            sensor_serviced_ns: 0,
            started_ns: sys::session_ns(),
            last_measurement_ns: 0,
            robot_silent: false,
            log_drops: 0,
            events_lost: (0, 0),
            log_clock: log_clock::LogClock::new(lockstep, sample_time_s),
            deadline_misses: 0,
            last_msr: None,
            arrival: ArrivalPhase::new(period_ns),
        };
        rt_loop.prefault();
        rt_loop.sensor_link(sys::session_ns());
        Ok(rt_loop)
    }

    /// Touches every buffer and runs the per-cycle code paths once so that pages are mapped
    /// and lazily initialised state exists before the loop.
    fn prefault(&mut self) {
        self.rx.fill(1);
        self.rx_newer.fill(1);
        self.tx.fill(1);
        self.rx.fill(0);
        self.histogram.record(0);
        self.histogram = Histogram::new();
        self.core.warm_up();
        let _ = sys::session_ns();
    }

    /// Logs an event the shell observed (sensor link, robot liveness) at `now_ns`.
    fn raise(&mut self, now_ns: u64, kind: EventKind) {
        self.report_lost_events();
        let event = Event {
            stamp_ns: self.log_clock.event(now_ns),
            cycle: self.core.cycle(),
            kind,
        };
        if self.events.try_send(event).is_err() {
            self.lost_events(1);
        }
    }

    /// Publishes the core's counters, then hands its events to the side thread (so the side
    /// sees a fault's values with its event).
    fn publish(&mut self, events: &EventList) {
        self.monitor.publish_core(&self.core.counters());
        self.send_events(events);
    }

    /// Hands the core's events to the side thread (a full channel drops them).
    /// Hands the events to the side thread. One that does not fit (the channel full, or the
    /// cycle's list full) is counted in `events_dropped` and reported in the log by an
    /// `EventsLost` event as soon as there is room: never silently lost.
    fn send_events(&mut self, events: &EventList) {
        self.report_lost_events();
        let mut dropped = u64::from(events.dropped());
        for event in events.iter() {
            if self.events.try_send(*event).is_err() {
                dropped += 1;
            }
        }
        self.lost_events(dropped);
    }

    fn lost_events(&mut self, n: u64) {
        if n > 0 {
            self.events_lost.0 += n;
            self.events_lost.1 += n;
            self.monitor
                .events_dropped
                .store(self.events_lost.1, Relaxed);
        }
    }

    /// The `EventsLost` report of the events lost so far, once the channel has room.
    fn report_lost_events(&mut self) {
        let (lost, total) = self.events_lost;
        if lost == 0 {
            return;
        }
        let report = Event {
            stamp_ns: self.core.last_stamp_ns(),
            cycle: self.core.cycle(),
            kind: EventKind::EventsLost { lost, total },
        };
        if self.events.try_send(report).is_ok() {
            self.events_lost.0 = 0;
        }
    }

    /// Runs until a shutdown completes.
    pub(crate) fn run(&mut self) {
        loop {
            self.rehearse_before_next();
            let received = sys::recv_timestamped(&self.sockets.fri, &mut self.rx[..]);
            let now = sys::session_ns();
            self.check_schedule(now);
            let mut cycled = false;
            match received {
                Ok((n, source, rx_ns)) => {
                    if self.screen_source(&source, now) {
                        let (n, source, rx_ns) = self.skip_to_newest(n, source, rx_ns);
                        match Measurement::parse(&self.rx[..n]) {
                            Ok(msr) => {
                                self.robot_heard(source, rx_ns);
                                self.cycle(&msr, source, rx_ns);
                                cycled = true;
                            }
                            Err(_) => {
                                self.monitor.malformed_fri.fetch_add(1, Relaxed);
                            }
                        }
                    }
                }
                Err(e) if e.is_timeout() => {
                    self.monitor.receive_timeouts.fetch_add(1, Relaxed);
                }
                Err(_) => {
                    self.monitor.malformed_fri.fetch_add(1, Relaxed);
                }
            }
            if !cycled {
                self.between_cycles(now);
            }
            while let Ok(command) = self.commands.try_recv() {
                let events = self.core.apply(command);
                self.publish(&events);
            }
            if self.core.stop_requested() {
                break;
            }
        }
        let _ = self
            .sockets
            .netft
            .send_to(&self.sensor.rdt.stop(), self.sensor.address);
        let events = self.core.finish();
        self.publish(&events);
    }

    /// A wake-up without a cycle (a timeout, a foreign or malformed datagram): the robot's
    /// silence is judged, the sensor link serviced on its own schedule (at most every half
    /// sample time, so a flood of foreign datagrams does not turn into a flood of drains),
    /// and a shutdown that waits for a KRC no longer there gives up.
    fn between_cycles(&mut self, now: u64) {
        self.robot_liveness(now);
        if now.saturating_sub(self.sensor_serviced_ns) >= self.period_ns() / 2
            && !self.world_paused()
        {
            self.sensor_serviced_ns = now;
            self.drain_sensor(now);
            self.sensor_link(now);
        }
        let heard = self.last_measurement_ns.max(self.started_ns);
        if now.saturating_sub(heard) >= SHUTDOWN_TIMEOUTS * self.timeout_ns {
            self.core.give_up_waiting();
        }
    }

    /// A measurement that waited more than half a sample time was queued behind a stall (or
    /// the start): if newer ones from the robot wait behind it, answer only the newest (the
    /// KRC takes an answer only to its latest measurement; the skipped ones count as lost).
    /// On time, this costs one clock read.
    fn skip_to_newest(
        &mut self,
        mut n: usize,
        mut source: std::net::SocketAddr,
        mut rx_ns: u64,
    ) -> (usize, std::net::SocketAddr, u64) {
        let half_period = self.period_ns() / 2;
        if sys::session_ns().saturating_sub(rx_ns) <= half_period {
            return (n, source, rx_ns);
        }
        while sys::wait_readable(&self.sockets.fri, 0) {
            let Ok((n2, source2, rx2)) =
                sys::recv_timestamped(&self.sockets.fri, &mut self.rx_newer[..])
            else {
                break;
            };
            if source2 != source && !self.screen_source(&source2, rx2) {
                continue;
            }
            std::mem::swap(&mut self.rx, &mut self.rx_newer);
            self.monitor.backlog_skipped.fetch_add(1, Relaxed);
            (n, source, rx_ns) = (n2, source2, rx2);
        }
        (n, source, rx_ns)
    }

    /// Shortly before the next measurement is due: drain the sensor socket and rehearse the
    /// cycle on copies of the state ([`CycleCore::rehearse`]), so that the real cycle finds
    /// its code and data in the caches. The wait for that moment ends early when the
    /// measurement arrives first (then there is no rehearsal: it must not delay the answer).
    fn rehearse_before_next(&mut self) {
        let (Some(msr), Some(next)) = (self.last_msr.take(), self.arrival.next_ns()) else {
            return;
        };
        let period = (self.core.settings().config.robot.sample_time_s * 1e9) as u64;
        let wake = next.saturating_sub(REHEARSAL_LEAD_NS.min(period / 4));
        let now = sys::session_ns();
        if wake <= now || wake - now > period {
            return;
        }
        if sys::wait_readable(&self.sockets.fri, wake - now) {
            return;
        }
        self.drain_sensor(sys::session_ns());
        self.core.rehearse(&msr, &mut self.tx[..]);
        self.monitor.rehearsals.fetch_add(1, Relaxed);
    }

    fn cycle(&mut self, msr: &Measurement, source: std::net::SocketAddr, rx_ns: u64) {
        let mut io = sensor::LoopIo {
            sensor: &mut self.sensor,
            netft: &self.sockets.netft,
            fri: &self.sockets.fri,
            monitor: &self.monitor,
            answer_to: source,
            rx_ns,
        };
        // The core takes the log's time as the measurement's stamp (replay feeds it back).
        let stamp_ns = self.log_clock.measurement(msr.head.send_seq_count, rx_ns);
        let (outcome, times) = self
            .core
            .run_cycle(msr, stamp_ns, &mut io, &mut self.tx[..]);
        let (compute_ns, sent_ns) = (times.compute_ns, times.sent_ns);
        // Off the answer's path from here on. The counters before the events: the side
        // names a fault's joint and values from them when its event arrives.
        self.core.finish_cycle(msr);
        self.monitor.publish_core(&self.core.counters());
        if let Some((x_d, q, wrench)) = self.core.pose_now() {
            self.monitor.pose.store(&x_d, &q, &wrench);
        }
        self.send_events(&outcome.events);
        self.sensor_link(sent_ns);
        self.last_msr = Some(*msr);
        self.arrival.observe(rx_ns);
        self.deadline_misses += u64::from(outcome.lost_measurements);
        if !outcome.recorded {
            return;
        }
        self.check_pacing(
            rx_ns,
            msr.head.send_seq_count,
            f64::from(msr.intf.desired_msr_sample_time),
        );
        let response_ns = sent_ns.saturating_sub(rx_ns);
        self.histogram.record(response_ns);
        if response_ns as f64 > self.core.settings().config.robot.sample_time_s * 1e9 {
            self.deadline_misses += 1;
        }
        self.publish_latency();
        let r = self.core.record_mut();
        r.timing.receive_to_send_ns = u32::try_from(response_ns).unwrap_or(u32::MAX);
        r.timing.compute_ns = u32::try_from(compute_ns).unwrap_or(u32::MAX);
        r.timing.deadline_misses = u32::try_from(self.deadline_misses).unwrap_or(u32::MAX);
        r.timing.log_drops = self.log_drops;
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) =
            self.records.try_send(*self.core.record())
        {
            self.log_drops += 1;
        }
        self.monitor.log_drops.store(self.log_drops, Relaxed);
        self.monitor
            .deadline_misses
            .store(self.deadline_misses, Relaxed);
    }

    fn publish_latency(&self) {
        let m = &self.monitor;
        if self
            .core
            .cycles_processed()
            .is_multiple_of(PERCENTILE_EVERY)
        {
            m.latency_p50_us
                .store(self.histogram.percentile_us(0.5), Relaxed);
            m.latency_p99_us
                .store(self.histogram.percentile_us(0.99), Relaxed);
            m.latency_p999_us
                .store(self.histogram.percentile_us(0.999), Relaxed);
        }
        m.latency_max_ns.store(self.histogram.max_ns(), Relaxed);
    }
}
