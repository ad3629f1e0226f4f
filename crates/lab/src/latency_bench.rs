//! The two halves of the end-to-end latency benchmark (`tools/bench/end_to_end.sh`, method in
//! docs/performance.md "End-to-end latency"):
//!
//! - [`echo_floor`]: a bare UDP echo with the shape of FRI, the floor the daemon is judged
//!   against. A sender thread (the KRC's role) sends a 916-byte datagram every sample time
//!   on absolute deadlines; a responder thread (the daemon's role) answers each with 376
//!   bytes. The responder's "response" is exactly what the daemon's RT loop measures (kernel
//!   receive timestamp, `SO_TIMESTAMPNS`, to just after `send_to`, through the same
//!   [`sys`] calls); the sender's round trip is exactly what the emulator measures (just
//!   before `send_to` to the return of the receive, `Instant`).
//! - [`log_timing`]: the daemon's response time of every cycle, read back from its MCAP log.

use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use latency::{Histogram, Summary};
use serde::Serialize;
use telemetry::LogItem;

use rt_sys as sys;

/// Size of an FRI measurement (KRC to remote), bytes.
pub const MEASUREMENT_BYTES: usize = 916;
/// Size of an FRI command (remote to KRC), bytes.
pub const COMMAND_BYTES: usize = 376;
/// How often the responder looks at the stop flag while no datagram comes.
const RESPONDER_POLL: Duration = Duration::from_millis(100);

/// Placement and scheduling of one thread of the echo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct ThreadPlacement {
    /// CPU the thread is pinned to (none: the scheduler's choice).
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (0: the default policy).
    pub priority: i32,
}

/// What the echo runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorOptions {
    /// Period of the sender, s.
    pub sample_time_s: f64,
    /// Run length, s.
    pub seconds: f64,
    /// The sender (the emulator's role).
    pub sender: ThreadPlacement,
    /// The responder (the daemon's role).
    pub responder: ThreadPlacement,
    /// `mlockall` before the threads start (the daemon does).
    pub lock_memory: bool,
    /// Run the daemon's idle poller ([`dq_admittance::rt::idle_poll`]) on the responder's CPU, as
    /// the daemon does with `realtime.idle_poll = true`.
    pub idle_poll: bool,
}

/// Which real-time settings took effect.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RealtimeApplied {
    /// Both threads run under SCHED_FIFO (false if either was not asked to or was refused).
    pub sched_fifo: bool,
    /// Both threads are pinned to their CPU (false if either has none or was refused).
    pub affinity: bool,
    /// `mlockall` succeeded (false when not asked for).
    pub mlockall: bool,
    /// The idle poller ran on the responder's CPU (false when not asked for).
    pub idle_poll: bool,
    /// What failed, one line each.
    pub warnings: Vec<String>,
}

/// The echo's result (`--json FILE`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FloorReport {
    /// Period, s.
    pub sample_time_s: f64,
    /// Run length asked for, s.
    pub seconds: f64,
    /// Sender thread.
    pub sender: ThreadPlacement,
    /// Responder thread.
    pub responder: ThreadPlacement,
    /// Datagrams sent.
    pub sent: u64,
    /// Sent datagrams without their answer before the next deadline.
    pub lost: u64,
    /// Sender wake-ups more than one period late (re-phased, as the emulator does).
    pub overruns: u64,
    /// Responder: kernel receive timestamp to just after `send_to`.
    pub response_us: Summary,
    /// Sender: just before `send_to` to the return of the receive of the answer.
    pub round_trip_us: Summary,
    /// Real-time settings in effect.
    pub realtime: RealtimeApplied,
}

struct ThreadOutcome {
    histogram: Histogram,
    warnings: Vec<String>,
    fifo: bool,
    affinity: bool,
    sent: u64,
    lost: u64,
    overruns: u64,
}

impl ThreadOutcome {
    /// Applies `placement` to the calling thread, noting what took effect.
    fn start(who: &str, placement: ThreadPlacement) -> Self {
        let mut out = Self {
            histogram: Histogram::new(),
            warnings: Vec::new(),
            fifo: false,
            affinity: false,
            sent: 0,
            lost: 0,
            overruns: 0,
        };
        if placement.priority > 0 {
            match sys::set_fifo(placement.priority) {
                Ok(()) => out.fifo = true,
                Err(e) => out.warnings.push(format!(
                    "{who}: SCHED_FIFO priority {} failed: {e}",
                    placement.priority
                )),
            }
        }
        if let Some(cpu) = placement.cpu {
            match sys::set_affinity(cpu) {
                Ok(()) => out.affinity = true,
                Err(e) => out
                    .warnings
                    .push(format!("{who}: CPU affinity {cpu} failed: {e}")),
            }
        }
        out
    }
}

fn responder(
    socket: &UdpSocket,
    placement: ThreadPlacement,
    stop: &AtomicBool,
) -> std::io::Result<ThreadOutcome> {
    let mut out = ThreadOutcome::start("responder", placement);
    let mut rx = [0u8; 2048];
    let mut tx = [0u8; COMMAND_BYTES];
    while !stop.load(Ordering::Relaxed) {
        match sys::recv_timestamped(socket, &mut rx) {
            Ok((n, source, rx_ns)) => {
                // Reflect the sequence counter, as an FRI answer does.
                let k = n.min(4);
                tx[..k].copy_from_slice(&rx[..k]);
                let _ = socket.send_to(&tx, source);
                out.histogram
                    .record(sys::session_ns().saturating_sub(rx_ns));
                out.sent += 1;
            }
            Err(e) if e.is_timeout() => {}
            // ICMP errors some kernels report on UDP: keep listening.
            Err(e) if e.errno() == Some(sys::Errno::ECONNREFUSED) => {}
            Err(e) => return Err(e.into()),
        }
    }
    Ok(out)
}

fn sender(
    socket: &UdpSocket,
    to: SocketAddr,
    options: &FloorOptions,
) -> std::io::Result<ThreadOutcome> {
    let mut out = ThreadOutcome::start("sender", options.sender);
    let period = Duration::from_secs_f64(options.sample_time_s);
    let cycles = (options.seconds / options.sample_time_s).round() as u64;
    let mut msg = [0u8; MEASUREMENT_BYTES];
    let mut rx = [0u8; 2048];
    // One timeout for every receive (not set per cycle: no extra call inside the round trip).
    socket.set_read_timeout(Some(period))?;
    let mut deadline = Instant::now();
    for seq in 0..cycles {
        let seq = seq as u32;
        msg[..4].copy_from_slice(&seq.to_le_bytes());
        // Stamped before the send: with the responder at a higher priority on the same vCPU,
        // it runs inside this send, and a stamp after it would miss its whole answer.
        let sent_at = Instant::now();
        socket.send_to(&msg, to)?;
        out.sent += 1;
        let mut answered = false;
        // Wait up to a period for this datagram's answer; older answers are skipped.
        loop {
            match socket.recv(&mut rx) {
                Ok(n) => {
                    let at = Instant::now();
                    if n >= 4 && rx[..4] == seq.to_le_bytes() {
                        let ns = at.saturating_duration_since(sent_at).as_nanos();
                        out.histogram.record(u64::try_from(ns).unwrap_or(u64::MAX));
                        answered = true;
                        break;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    break;
                }
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => {}
                Err(e) => return Err(e),
            }
        }
        if !answered {
            out.lost += 1;
        }
        deadline += period;
        let now = Instant::now();
        if now > deadline + period {
            // More than a whole period behind: re-phase instead of sending a burst.
            out.overruns += 1;
            deadline = now;
        }
        std::thread::sleep(deadline.saturating_duration_since(now));
    }
    Ok(out)
}

/// Runs the echo for `options.seconds` on loopback.
///
/// # Errors
/// Binding or using the sockets failed, or a thread could not be started. A real-time
/// setting that is refused is not an error: it is listed in the report's `realtime`.
pub fn echo_floor(options: &FloorOptions) -> anyhow::Result<FloorReport> {
    anyhow::ensure!(
        options.sample_time_s > 0.0 && options.sample_time_s.is_finite(),
        "the sample time must be positive"
    );
    anyhow::ensure!(
        options.seconds > 0.0 && options.seconds.is_finite(),
        "the run length must be positive"
    );
    let mut realtime = RealtimeApplied::default();
    if options.lock_memory {
        match sys::lock_memory() {
            Ok(()) => realtime.mlockall = true,
            Err(e) => realtime.warnings.push(format!("mlockall failed: {e}")),
        }
    }
    let poller = match (options.idle_poll, options.responder.cpu) {
        (false, _) => None,
        (true, None) => {
            realtime
                .warnings
                .push("idle poller: needs the responder's CPU (--cpu)".into());
            None
        }
        (true, Some(cpu)) => match dq_admittance::rt::idle_poll::IdlePoller::start(cpu) {
            Ok(p) => Some(p),
            Err(e) => {
                realtime.warnings.push(format!("idle poller failed: {e}"));
                None
            }
        },
    };
    realtime.idle_poll = poller.is_some();
    let responder_socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).context("binding")?;
    sys::enable_timestamps(&responder_socket).context("SO_TIMESTAMPNS")?;
    responder_socket.set_read_timeout(Some(RESPONDER_POLL))?;
    let responder_addr = responder_socket.local_addr()?;
    let sender_socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0)).context("binding")?;

    let stop = Arc::new(AtomicBool::new(false));
    let placement = options.responder;
    let responder_stop = stop.clone();
    let responder_thread = std::thread::Builder::new()
        .name("echo-responder".into())
        .spawn(move || responder(&responder_socket, placement, &responder_stop))?;
    let sender_options = *options;
    let sender_thread = std::thread::Builder::new()
        .name("echo-sender".into())
        .spawn(move || sender(&sender_socket, responder_addr, &sender_options))?;
    let sent = sender_thread.join();
    stop.store(true, Ordering::Relaxed);
    let answered = responder_thread.join();
    drop(poller);
    let sent = sent
        .map_err(|_| anyhow::anyhow!("the sender thread panicked"))?
        .context("sender")?;
    let answered = answered
        .map_err(|_| anyhow::anyhow!("the responder thread panicked"))?
        .context("responder")?;
    realtime.sched_fifo = sent.fifo && answered.fifo;
    realtime.affinity = sent.affinity && answered.affinity;
    realtime.warnings.extend(sent.warnings);
    realtime.warnings.extend(answered.warnings);
    Ok(FloorReport {
        sample_time_s: options.sample_time_s,
        seconds: options.seconds,
        sender: options.sender,
        responder: options.responder,
        sent: sent.sent,
        lost: sent.lost,
        overruns: sent.overruns,
        response_us: answered.histogram.summary(),
        round_trip_us: sent.histogram.summary(),
        realtime,
    })
}

/// The daemon's timing of one session, from its MCAP log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogTiming {
    /// Files read.
    pub files: Vec<PathBuf>,
    /// Cycle records in them.
    pub cycles: u64,
    /// Cycles in the warm-up (the first `skip_s` of the session), left out of
    /// `response_us` and `compute_us`.
    pub warm_up_cycles: u64,
    /// Warm-up asked for, s.
    pub skip_s: f64,
    /// `timing.receive_to_send_ns` of every cycle after the warm-up: kernel receive
    /// timestamp of the measurement to just after the command's `send_to`.
    pub response_us: Summary,
    /// The same over every cycle, warm-up included (at start-up the measurements that queued
    /// while the daemon was being set up are answered late).
    pub response_all_us: Summary,
    /// `timing.compute_ns` (the controller step alone) after the warm-up.
    pub compute_us: Summary,
    /// The last record's cumulative deadline misses.
    pub deadline_misses: u64,
    /// Of these, the ones after the warm-up.
    pub deadline_misses_after_warm_up: u64,
    /// The last record's cumulative log drops (records the logger never got).
    pub log_drops: u64,
    /// Size of the files, bytes.
    pub bytes: u64,
    /// `bytes / cycles`.
    pub bytes_per_cycle: f64,
}

/// Reads the cycle records of `files` (one session, in order), leaving the first `skip_s`
/// (by the records' receive stamps) out of the steady-state figures.
///
/// # Errors
/// A file cannot be read or decoded.
pub fn log_timing(files: &[&Path], skip_s: f64) -> anyhow::Result<LogTiming> {
    let mut response = Histogram::new();
    let mut response_all = Histogram::new();
    let mut compute = Histogram::new();
    let skip_ns = (skip_s.max(0.0) * 1e9) as u64;
    let mut first_stamp = None;
    let mut misses_in_warm_up = 0;
    let mut timing = LogTiming {
        files: files.iter().map(|p| p.to_path_buf()).collect(),
        cycles: 0,
        warm_up_cycles: 0,
        skip_s,
        response_us: Summary::default(),
        response_all_us: Summary::default(),
        compute_us: Summary::default(),
        deadline_misses: 0,
        deadline_misses_after_warm_up: 0,
        log_drops: 0,
        bytes: 0,
        bytes_per_cycle: 0.0,
    };
    for path in files {
        timing.bytes += std::fs::metadata(path)
            .with_context(|| format!("{}", path.display()))?
            .len();
        let (items, _) =
            telemetry::read_all(path).with_context(|| format!("reading {}", path.display()))?;
        for item in items {
            if let LogItem::Cycle(r) = item {
                let first = *first_stamp.get_or_insert(r.stamp_ns);
                let ns = u64::from(r.timing.receive_to_send_ns);
                response_all.record(ns);
                if r.stamp_ns.saturating_sub(first) < skip_ns {
                    timing.warm_up_cycles += 1;
                    misses_in_warm_up = u64::from(r.timing.deadline_misses);
                } else {
                    response.record(ns);
                    compute.record(u64::from(r.timing.compute_ns));
                }
                timing.cycles += 1;
                timing.deadline_misses = u64::from(r.timing.deadline_misses);
                timing.log_drops = r.timing.log_drops;
            }
        }
    }
    timing.deadline_misses_after_warm_up = timing.deadline_misses.saturating_sub(misses_in_warm_up);
    timing.response_us = response.summary();
    timing.response_all_us = response_all.summary();
    timing.compute_us = compute.summary();
    if timing.cycles > 0 {
        timing.bytes_per_cycle = timing.bytes as f64 / timing.cycles as f64;
    }
    Ok(timing)
}
