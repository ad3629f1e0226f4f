//! The thin I/O layer: sockets, threads, clocks. One cycle thread owns the whole model
//! ([`Model`]) and processes events in time order: RDT records due, the FRI cycle, datagram
//! releases of the fault links. Between events it waits on one channel fed by the receive
//! threads (which stamp arrivals) and the web server:
//!
//! - real time: until the next event's absolute deadline (so nothing drifts);
//! - lockstep: not at all, except for the answer to the measurement just sent (with a
//!   wall-clock timeout that counts as a miss); simulated time then jumps to the next event.
//!   That wait is on the FRI socket itself, which in lockstep only the cycle thread reads
//!   (`lockstep.rs`): one wake-up per answer instead of the receive thread's and then the
//!   cycle thread's. The channel still brings the RDT requests, the web pages' changes and
//!   the TCP interface's events.
//!
//! The remote (where measurements go) may be learnt only after every socket is bound and
//! the web server answers: a daemon started against the emulator's addresses binds its own
//! FRI port (port 0 too) and reports it, and then the emulator starts cycling towards it. So
//! no port is ever picked, released and bound again ([`run_reporting`], `--remote wait`).

pub mod http;
mod in_process;
mod lockstep;
mod model;
pub mod net;
pub mod netft_tcp;

use std::io::{BufRead as _, Write as _};
use std::net::{SocketAddr, TcpListener, UdpSocket};

use rt_sys::UnlistenedTcp;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use crossbeam_channel::bounded;

use crate::config::EmulatorConfig;
use crate::report::Report;
use crate::scenario::Scenario;
pub use in_process::InProcess;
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
    /// `--remote wait`: [`run`] reads the remote from stdin after the ready line
    /// ([`read_remote`]). [`run_reporting`] ignores it (its `ready` gives the remote).
    pub remote_from_stdin: bool,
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
    /// Net F/T TCP command interface.
    pub netft_tcp: SocketAddr,
}

impl Bound {
    /// The machine-readable first line on stdout.
    pub fn ready_line(&self) -> String {
        format!(
            "ready fri={} netft={} http={} netft_tcp={}",
            self.fri, self.netft, self.http, self.netft_tcp
        )
    }
}

/// Sockets of one run.
struct Sockets {
    fri: UdpSocket,
    fri_foreign: UdpSocket,
    netft: UdpSocket,
    netft_foreign: UdpSocket,
    /// The box's web server and its TCP port: bound, listening once the box has booted.
    http: UnlistenedTcp,
    netft_tcp: UnlistenedTcp,
}

fn bind(config: &EmulatorConfig) -> anyhow::Result<(Sockets, Bound)> {
    let n = &config.network;
    let fri = UdpSocket::bind(n.fri_bind)
        .with_context(|| format!("binding --fri-bind {}", n.fri_bind))?;
    let netft = UdpSocket::bind(n.netft_bind)
        .with_context(|| format!("binding --netft-bind {}", n.netft_bind))?;
    let http = UnlistenedTcp::bind(n.http_bind)
        .with_context(|| format!("binding --http-bind {}", n.http_bind))?;
    let netft_tcp = UnlistenedTcp::bind(n.netft_tcp_bind)
        .with_context(|| format!("binding --netft-tcp-bind {}", n.netft_tcp_bind))?;
    let fri_foreign = UdpSocket::bind(SocketAddr::new(n.fri_bind.ip(), 0))
        .context("binding the foreign FRI socket")?;
    let netft_foreign = UdpSocket::bind(SocketAddr::new(n.netft_bind.ip(), 0))
        .context("binding the foreign Net F/T socket")?;
    let bound = Bound {
        fri: fri.local_addr()?,
        netft: netft.local_addr()?,
        http: http.local_addr(),
        netft_tcp: netft_tcp.local_addr(),
    };
    Ok((
        Sockets {
            fri,
            fri_foreign,
            netft,
            netft_foreign,
            http,
            netft_tcp,
        },
        bound,
    ))
}

/// Listens on `port` and starts its server: at once, or `boot_s` (wall time) from now, as a
/// box whose web server boots after the PC (until then connections are refused). A stop
/// before the boot ends the wait.
fn open_when_booted(
    port: UnlistenedTcp,
    boot_s: Option<f64>,
    stop: &Arc<AtomicBool>,
    serve: impl FnOnce(TcpListener) -> std::io::Result<std::thread::JoinHandle<()>> + Send + 'static,
) -> anyhow::Result<()> {
    let addr = port.local_addr();
    let Some(boot_s) = boot_s else {
        serve(
            port.listen()
                .with_context(|| format!("listening on {addr}"))?,
        )?;
        return Ok(());
    };
    let stop = stop.clone();
    std::thread::Builder::new()
        .name("web-boot".into())
        .spawn(move || {
            let booted = Instant::now() + Duration::from_secs_f64(boot_s);
            while Instant::now() < booted {
                if stop.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(20));
            }
            match port.listen() {
                Ok(l) => {
                    if let Err(e) = serve(l) {
                        tracing::error!("the web server on {addr} did not start: {e}");
                    }
                }
                Err(e) => tracing::error!("listening on {addr}: {e}"),
            }
        })?;
    Ok(())
}

/// Binds, prints the ready line, (with `--remote wait`) reads the remote from stdin, runs
/// until the duration, a signal (`stop`) or friClose, writes the report. Returns it.
///
/// # Errors
/// Binding, spawning threads, reading the remote or writing the report failed.
pub fn run(settings: RunSettings, stop: Arc<AtomicBool>) -> anyhow::Result<Report> {
    let from_stdin = settings.remote_from_stdin;
    run_reporting(settings, stop, move |bound| {
        println!("{}", bound.ready_line());
        let _ = std::io::stdout().flush();
        notify_ready(&bound.ready_line());
        if from_stdin {
            read_remote(std::io::stdin().lock()).map(Some)
        } else {
            Ok(None)
        }
    })
}

/// Under systemd (`Type=notify`): `READY=1` to `$NOTIFY_SOCKET` (a path, or an abstract name
/// starting with `@`) once every socket is bound, so a unit ordered after this one (the
/// daemon's, `Before=` in the emulator's unit) starts against sockets that answer. Nothing
/// without the variable; best effort.
fn notify_ready(status: &str) {
    let Some(path) = std::env::var("NOTIFY_SOCKET")
        .ok()
        .filter(|p| !p.is_empty())
    else {
        return;
    };
    let Ok(socket) = std::os::unix::net::UnixDatagram::unbound() else {
        return;
    };
    let message = format!("READY=1\nSTATUS={status}");
    if let Some(name) = path.strip_prefix('@') {
        use std::os::linux::net::SocketAddrExt as _;
        if let Ok(addr) = std::os::unix::net::SocketAddr::from_abstract_name(name.as_bytes()) {
            let _ = socket.send_to_addr(message.as_bytes(), &addr);
        }
    } else {
        let _ = socket.send_to(message.as_bytes(), &path);
    }
}

/// The line `--remote wait` expects on stdin after the ready line: `remote ADDR` (e.g.
/// `remote 127.0.0.1:49938`), ended by a newline.
///
/// # Errors
/// End of input before the line, or a line of another form (quoted in the message).
pub fn read_remote(input: impl std::io::BufRead) -> anyhow::Result<SocketAddr> {
    let mut line = String::new();
    // At most 256 bytes: an address, not a stream to buffer.
    let n = input
        .take(256)
        .read_line(&mut line)
        .context("--remote wait: reading the remote from stdin")?;
    if n == 0 {
        anyhow::bail!("--remote wait: stdin ended before a `remote ADDR` line");
    }
    line.trim()
        .strip_prefix("remote ")
        .and_then(|a| a.trim().parse().ok())
        .with_context(|| {
            format!(
                "--remote wait: expected `remote ADDR` (e.g. remote 127.0.0.1:49938) on stdin, \
                 found {:?}",
                line.trim_end()
            )
        })
}

/// [`run`], telling `ready` the bound addresses instead of printing the ready line (an
/// emulator run in-process, e.g. by [`InProcess`]). `ready` runs once every socket is bound
/// and the receive threads and the web server run, before the first cycle; it returns the
/// remote (`None`: `network.remote` as configured). Whatever arrives meanwhile (e.g. an RDT
/// start request) is taken in at the start of the run.
///
/// # Errors
/// Binding, spawning threads, `ready`'s error or writing the report failed.
pub fn run_reporting(
    settings: RunSettings,
    stop: Arc<AtomicBool>,
    ready: impl FnOnce(Bound) -> anyhow::Result<Option<SocketAddr>>,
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
    // Lockstep: the cycle thread reads the FRI and Net F/T sockets itself
    // ([`lockstep::LockstepReceiver`]), so no receive thread may (one reader each).
    if !lockstep {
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
    }
    let web_boot = settings.scenario.faults.sensor_web_boot_s;
    let (http_view, http_tx) = (view.clone(), tx.clone());
    open_when_booted(sockets.http, web_boot, &stop, move |l| {
        http::spawn_http(l, http_view, http_tx)
    })?;
    let tcp_view = view.clone();
    open_when_booted(sockets.netft_tcp, web_boot, &stop, move |l| {
        netft_tcp::spawn_tcp(l, tcp_view, tx)
    })?;

    match ready(bound) {
        Ok(Some(remote)) => model.set_remote(remote),
        Ok(None) => {}
        Err(e) => {
            // Ends the receive threads.
            stop.store(true, Ordering::Relaxed);
            return Err(e);
        }
    }

    let duration = settings.run_length_s();
    let answer_timeout = Duration::from_secs_f64(config.timing.lockstep_answer_timeout_s);
    let start = Instant::now();
    let mut sim_now = 0.0f64;
    let mut last_status = Instant::now();
    let mut last_view = Instant::now();
    // Lockstep, wall-paced stretch: the wall instant and simulated time it began at. Each step
    // waits until an absolute instant from this anchor, so the overshoot of one wait (a
    // loaded machine's scheduling delay) is not added up over hundreds of steps.
    let mut paced_from: Option<(Instant, f64)> = None;
    let out = model::Out {
        fri: &sockets.fri,
        fri_foreign: &sockets.fri_foreign,
        netft: &sockets.netft,
        netft_foreign: &sockets.netft_foreign,
    };
    let mut fri_rx = lockstep::LockstepReceiver::new(&sockets.fri, Port::Fri);
    let mut netft_rx = lockstep::LockstepReceiver::new(&sockets.netft, Port::Netft);

    let end = loop {
        if stop.load(Ordering::Relaxed) {
            break "signal";
        }
        if model.closed() {
            break "krl_closed";
        }
        // Whatever arrived before this instant is taken in before the cycle that follows it.
        if lockstep {
            netft_rx.drain(&mut model, sim_now, start, &out);
        }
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
                fri_rx.await_answer(&mut model, sim_now, start, &out, answer_timeout, &stop);
            }
            while let Ok(incoming) = rx.try_recv() {
                model.handle_incoming(incoming, sim_now, start, &out);
            }
            if model.wall_paced(sim_now) {
                // The remote's liveness checks run on its own clock: a silence or a reboot
                // takes as long in wall time as in simulated time.
                let (wall0, sim0) = *paced_from.get_or_insert((Instant::now(), sim_now));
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
            // What else came on the FRI socket (a duplicate or late answer, a foreign
            // sender) is taken in at the time it arrived in, before time moves on.
            fri_rx.drain(&mut model, sim_now, start, &out);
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
