//! The thin I/O layer: sockets, threads, clocks. One cycle thread owns the whole model
//! ([`Model`]) and processes events in time order: RDT records due, the FRI cycle, datagram
//! releases of the fault links. Between events it waits on one channel fed by the receive
//! threads (which stamp arrivals) and the web server:
//!
//! - real time: until the next event's absolute deadline (so nothing drifts);
//! - lockstep: not at all, except for the answer to the measurement just sent (with a
//!   wall-clock timeout that counts as a miss); simulated time then jumps to the next event.

pub mod http;
mod model;
pub mod net;

use std::io::Write as _;
use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use crossbeam_channel::{RecvTimeoutError, bounded};

use crate::config::EmulatorConfig;
use crate::report::Report;
use crate::scenario::Scenario;
pub use model::Model;
use net::{Incoming, Port, spawn_receiver};

/// Capacity of the incoming channel.
const CHANNEL_CAPACITY: usize = 1024;

/// What to run.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// Validated configuration (CLI overrides applied).
    pub config: EmulatorConfig,
    /// Scenario (default: nothing happens).
    pub scenario: Scenario,
    /// Where to write the JSON report at exit.
    pub report: Option<PathBuf>,
    /// No status lines.
    pub quiet: bool,
}

/// Addresses actually bound (port 0 resolved).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bound {
    /// KRC FRI socket.
    pub fri: SocketAddr,
    /// RDT socket.
    pub netft: SocketAddr,
    /// Web server.
    pub http: SocketAddr,
}

impl Bound {
    /// The machine-readable first line on stdout.
    pub fn ready_line(&self) -> String {
        format!(
            "ready fri={} netft={} http={}",
            self.fri, self.netft, self.http
        )
    }
}

/// Sockets of one run.
struct Sockets {
    fri: UdpSocket,
    fri_foreign: UdpSocket,
    netft: UdpSocket,
    netft_foreign: UdpSocket,
    http: TcpListener,
}

fn bind(config: &EmulatorConfig) -> anyhow::Result<(Sockets, Bound)> {
    let n = &config.network;
    let fri = UdpSocket::bind(n.fri_bind)
        .with_context(|| format!("binding --fri-bind {}", n.fri_bind))?;
    let netft = UdpSocket::bind(n.netft_bind)
        .with_context(|| format!("binding --netft-bind {}", n.netft_bind))?;
    let http = TcpListener::bind(n.http_bind)
        .with_context(|| format!("binding --http-bind {}", n.http_bind))?;
    let fri_foreign = UdpSocket::bind(SocketAddr::new(n.fri_bind.ip(), 0))
        .context("binding the foreign FRI socket")?;
    let netft_foreign = UdpSocket::bind(SocketAddr::new(n.netft_bind.ip(), 0))
        .context("binding the foreign Net F/T socket")?;
    let bound = Bound {
        fri: fri.local_addr()?,
        netft: netft.local_addr()?,
        http: http.local_addr()?,
    };
    Ok((
        Sockets {
            fri,
            fri_foreign,
            netft,
            netft_foreign,
            http,
        },
        bound,
    ))
}

/// Binds, prints the ready line, runs until the duration, a signal (`stop`) or friClose,
/// writes the report. Returns it.
///
/// # Errors
/// Binding, spawning threads or writing the report failed.
pub fn run(settings: RunSettings, stop: Arc<AtomicBool>) -> anyhow::Result<Report> {
    run_reporting(settings, stop, |bound| {
        println!("{}", bound.ready_line());
        let _ = std::io::stdout().flush();
    })
}

/// [`run`], telling `ready` the bound addresses instead of printing the ready line (an
/// emulator run in-process, e.g. by a test rig).
///
/// # Errors
/// Binding, spawning threads or writing the report failed.
pub fn run_reporting(
    settings: RunSettings,
    stop: Arc<AtomicBool>,
    ready: impl FnOnce(Bound),
) -> anyhow::Result<Report> {
    let config = settings.config.clone();
    let (sockets, bound) = bind(&config)?;
    let lockstep = config.timing.lockstep;

    let mut realtime_ok = false;
    let fifo = (!lockstep && config.timing.realtime_priority > 0)
        .then_some(config.timing.realtime_priority);
    if let Some(p) = fifo {
        match rt_sys::set_fifo(i32::from(p)) {
            Ok(()) => realtime_ok = true,
            Err(e) => tracing::warn!("SCHED_FIFO {p} not permitted ({e}); running without it"),
        }
    }
    let rx_priority = if realtime_ok { fifo } else { None };

    let (tx, rx) = bounded::<Incoming>(CHANNEL_CAPACITY);
    let mut model = Model::new(&config, &settings.scenario, bound)?;
    model.set_quiet_events(settings.quiet);
    let view = Arc::new(Mutex::new(model.http_view()));
    spawn_receiver(
        Port::Fri,
        sockets.fri.try_clone()?,
        tx.clone(),
        stop.clone(),
        rx_priority,
    )?;
    spawn_receiver(
        Port::Netft,
        sockets.netft.try_clone()?,
        tx.clone(),
        stop.clone(),
        None,
    )?;
    http::spawn_http(sockets.http, view.clone(), tx)?;

    ready(bound);

    let duration = if config.timing.duration_s > 0.0 {
        Some(config.timing.duration_s)
    } else {
        settings.scenario.duration_s.filter(|d| *d > 0.0)
    };
    let answer_timeout = Duration::from_secs_f64(config.timing.lockstep_answer_timeout_s);
    let start = Instant::now();
    let mut sim_now = 0.0f64;
    let mut last_status = Instant::now();
    let mut last_view = Instant::now();
    // Wall-clock origin of a wall-paced stretch of lockstep (simulated time, instant): its
    // deadlines are absolute from there, so the wake-up overshoot of every event (thousands in
    // a 3 s silence) does not add up to seconds.
    let mut paced_from: Option<(f64, Instant)> = None;
    let out = model::Out {
        fri: &sockets.fri,
        fri_foreign: &sockets.fri_foreign,
        netft: &sockets.netft,
        netft_foreign: &sockets.netft_foreign,
    };

    let end = loop {
        if stop.load(Ordering::Relaxed) {
            break "signal";
        }
        if model.closed() {
            break "krl_closed";
        }
        // Whatever arrived before this instant is taken in before the cycle that follows it.
        while let Ok(incoming) = rx.try_recv() {
            let t = if lockstep {
                sim_now
            } else {
                start.elapsed().as_secs_f64()
            };
            model.handle_incoming(incoming, t, start, &out);
        }
        let now = if lockstep {
            sim_now
        } else {
            start.elapsed().as_secs_f64()
        };
        if duration.is_some_and(|d| model.next_cycle_time() >= d && now >= model.next_cycle_time())
        {
            break "duration";
        }
        let awaiting = model.process_due(now, &out);

        if last_status.elapsed() >= Duration::from_secs(1) {
            last_status = Instant::now();
            if !settings.quiet {
                tracing::info!("{}", model.status_line());
            }
        }
        if last_view.elapsed() >= Duration::from_millis(100) || model.take_view_dirty() {
            last_view = Instant::now();
            if let Ok(mut v) = view.lock() {
                *v = model.http_view();
            }
        }

        let next = model.next_event_time();
        if lockstep {
            if awaiting {
                let deadline = Instant::now() + answer_timeout;
                loop {
                    let left = deadline.saturating_duration_since(Instant::now());
                    match rx.recv_timeout(left) {
                        Ok(incoming) => model.handle_incoming(incoming, sim_now, start, &out),
                        Err(RecvTimeoutError::Timeout) => break,
                        Err(RecvTimeoutError::Disconnected) => break,
                    }
                    if model.answered() {
                        break;
                    }
                }
            }
            while let Ok(incoming) = rx.try_recv() {
                model.handle_incoming(incoming, sim_now, start, &out);
            }
            if model.wall_paced(sim_now) {
                // The remote's liveness checks run on its own clock: a silence or a reboot
                // takes as long in wall time as in simulated time.
                let (sim0, wall0) = *paced_from.get_or_insert((sim_now, Instant::now()));
                let deadline = wall0 + Duration::from_secs_f64((next - sim0).max(0.0));
                loop {
                    let left = deadline.saturating_duration_since(Instant::now());
                    if left.is_zero() || stop.load(Ordering::Relaxed) {
                        break;
                    }
                    match rx.recv_timeout(left) {
                        Ok(incoming) => model.handle_incoming(incoming, sim_now, start, &out),
                        Err(_) => break,
                    }
                }
            } else {
                paced_from = None;
            }
            sim_now = sim_now.max(next);
        } else {
            // Absolute deadline: sleep on the channel until the next event, waking early for
            // anything that arrives.
            let wake = start + Duration::from_secs_f64(next.max(0.0));
            loop {
                let left = wake.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                match rx.recv_timeout(left) {
                    Ok(incoming) => {
                        model.handle_incoming(incoming, start.elapsed().as_secs_f64(), start, &out);
                        while let Ok(more) = rx.try_recv() {
                            model.handle_incoming(more, start.elapsed().as_secs_f64(), start, &out);
                        }
                    }
                    Err(_) => break,
                }
                if stop.load(Ordering::Relaxed) {
                    break;
                }
            }
        }
    };
    stop.store(true, Ordering::Relaxed);

    let report = model.report(end, lockstep, start.elapsed().as_secs_f64(), realtime_ok);
    if !settings.quiet {
        tracing::info!("{} (end: {end})", model.status_line());
    }
    if let Some(path) = &settings.report {
        let text = serde_json::to_string_pretty(&report)?;
        std::fs::write(path, text)
            .with_context(|| format!("writing the report {}", path.display()))?;
    }
    Ok(report)
}
