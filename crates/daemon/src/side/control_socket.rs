//! The Unix control socket: one JSON request per line (`{"cmd":"status"}`, `"tare"`,
//! `"clear-fault"`), one JSON reply per line. Mode 0660: the service's group may use it.
//!
//! A local user must not be able to hurt the daemon through it: a request line is read into
//! a buffer of [`MAX_REQUEST_BYTES`] (+ newline) and never more; at most [`MAX_CONNECTIONS`]
//! are served at once; a connection quiet for [`IDLE_TIMEOUT`] is closed; a failed `accept`
//! (EMFILE, ENFILE) pauses accepting ([`ACCEPT_BACKOFF_MIN`] doubling to
//! [`ACCEPT_BACKOFF_MAX`]) instead of spinning. Each case is counted ([`Stats`]).
//!
//! Nor lock the operator out. Sixteen clients that each send half a request and stall once
//! took every place for 10 s at a time, so `status`, `tare` and `clear-fault` were refused.
//! Three rules keep a place for the operator:
//!
//! - A connection must send its first complete request line within [`FIRST_REQUEST_TIMEOUT`]
//!   of being accepted, or it is closed (`stalled`): every client sends its request at once.
//!   Once it has sent one, the [`IDLE_TIMEOUT`] applies between requests, as before.
//! - When every place is taken, a new connection takes the place of the oldest one that has
//!   not yet sent a complete request (that one is closed, `evicted`): a stalled client never
//!   keeps a new one out, only clients that are being served do.
//! - [`OPERATOR_PLACES`] more places are kept for peers running as root or as the daemon's
//!   own user (their credentials from `SO_PEERCRED`), so that `sudo dq-admittance
//!   clear-fault` gets in even while 16 clients that do send requests hold every place. The
//!   socket's group is not enough for them: everyone who can connect at all is in it (mode
//!   0660), so it tells the operator from nobody.

use std::collections::VecDeque;
use std::os::unix::fs::{FileTypeExt as _, PermissionsExt as _};
use std::os::unix::net::UnixListener;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::Context as _;
use crossbeam_channel::Sender;
use serde_json::{Value, json};
use tokio::io::{AsyncReadExt as _, AsyncWriteExt as _};

use super::SideState;
pub use super::control_client::{group_name, request, request_value};
pub use super::request::{MAX_REQUEST_BYTES, Request, RequestError, parse_request};
use crate::rt::{Monitor, RtCommand};

/// Connections served at once; one more is answered with an error line and closed, unless it
/// can take the place of one that has not sent a complete request yet.
pub const MAX_CONNECTIONS: u64 = 16;
/// Places beyond [`MAX_CONNECTIONS`] for peers running as root or as the daemon's user.
pub const OPERATOR_PLACES: u64 = 2;
/// A connection's first complete request line must arrive within this long of its accept.
pub const FIRST_REQUEST_TIMEOUT: Duration = Duration::from_secs(1);
/// A connection with no complete request (or whose reply cannot be written) for this long is
/// closed.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(10);
/// First pause after a failed `accept`.
pub const ACCEPT_BACKOFF_MIN: Duration = Duration::from_millis(10);
/// Longest pause after failed `accept`s in a row.
pub const ACCEPT_BACKOFF_MAX: Duration = Duration::from_millis(100);

/// Binds the socket with mode 0660. A socket left by a previous run is replaced; anything
/// else at the path (a regular file, a directory, ...) is left alone and refused.
///
/// # Errors
/// The path holds something other than a stale socket, a daemon answers on it, the directory
/// cannot be created or the socket cannot be bound.
pub fn bind(path: &Path) -> anyhow::Result<UnixListener> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the control socket directory {}", dir.display()))?;
    }
    match std::fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_socket() => {
            if std::os::unix::net::UnixStream::connect(path).is_ok() {
                anyhow::bail!(
                    "control_socket.path {} is in use by a running daemon",
                    path.display()
                );
            }
            // A socket left by a previous run: nobody answers on it any more.
            std::fs::remove_file(path)
                .with_context(|| format!("removing the stale socket {}", path.display()))?;
        }
        Ok(meta) => anyhow::bail!(
            "control_socket.path {} exists and is {}, not a socket; refusing to replace it",
            path.display(),
            kind_of(&meta.file_type())
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => {
            return Err(e).with_context(|| format!("control_socket.path {}", path.display()));
        }
    }
    let listener = UnixListener::bind(path)
        .with_context(|| format!("binding control_socket.path {}", path.display()))?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))
        .with_context(|| format!("chmod 0660 {}", path.display()))?;
    listener.set_nonblocking(true)?;
    Ok(listener)
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO"
    } else {
        "a device"
    }
}

/// Control-socket counters (shown by `status` as `control_socket`).
#[derive(Debug, Default)]
pub struct Stats {
    /// Connections being served now.
    pub open: AtomicU64,
    /// Connections answered "too many connections" and closed.
    pub refused: AtomicU64,
    /// `accept` failures (each followed by a pause).
    pub accept_errors: AtomicU64,
    /// Connections closed for a request line over [`MAX_REQUEST_BYTES`].
    pub oversized: AtomicU64,
    /// Connections closed after [`IDLE_TIMEOUT`].
    pub idle_closed: AtomicU64,
    /// Connections closed for no complete request within [`FIRST_REQUEST_TIMEOUT`].
    pub stalled: AtomicU64,
    /// Connections without a complete request closed to give their place to a new one.
    pub evicted: AtomicU64,
    /// Connections served in an operator place (root or the daemon's user) so far.
    pub operator_places: AtomicU64,
    /// Connections that have not sent a complete request yet, oldest first (the ones a new
    /// connection may take the place of), each with its eviction signal.
    unproven: Mutex<VecDeque<(u64, Arc<tokio::sync::Notify>)>>,
    next_id: AtomicU64,
}

impl Stats {
    /// The counters as JSON.
    pub fn to_json(&self) -> Value {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        json!({
            "open": g(&self.open),
            "refused": g(&self.refused),
            "accept_errors": g(&self.accept_errors),
            "oversized": g(&self.oversized),
            "idle_closed": g(&self.idle_closed),
            "stalled": g(&self.stalled),
            "evicted": g(&self.evicted),
            "operator_places": g(&self.operator_places),
        })
    }

    /// Closes the oldest connection without a complete request, if there is one.
    fn evict_oldest(&self) -> bool {
        let oldest = self.unproven.lock().ok().and_then(|mut q| q.pop_front());
        match oldest {
            Some((_, evict)) => {
                // A permit is stored if that connection is not waiting right now.
                evict.notify_one();
                self.evicted.fetch_add(1, Ordering::Relaxed);
                true
            }
            None => false,
        }
    }
}

/// What a connection may use.
#[derive(Debug, Clone)]
pub struct Context {
    /// RT counters.
    pub monitor: Arc<Monitor>,
    /// Side state.
    pub state: Arc<Mutex<SideState>>,
    /// Commands to the RT thread.
    pub commands: Sender<RtCommand>,
    /// Samples per tare.
    pub tare_samples: u32,
    /// Ids of the plans sent.
    pub plan_ids: Arc<super::motion_requests::PlanIds>,
}

fn error(message: impl std::fmt::Display) -> Value {
    json!({"ok": false, "error": message.to_string()})
}

/// Answers one request line (without its newline).
pub fn handle(line: &[u8], ctx: &Context) -> Value {
    match parse_request(line) {
        Ok(request) => answer(request, ctx),
        Err(e) => error(e),
    }
}

fn answer(request: Request, ctx: &Context) -> Value {
    if !matches!(request, Request::Status) {
        let waiting = ctx
            .state
            .lock()
            .ok()
            .and_then(|s| s.waiting.as_ref().map(super::waiting::Waiting::text));
        if let Some(text) = waiting {
            return error(format!("not running yet: {text}"));
        }
    }
    match request {
        Request::Status => {
            let snapshot = ctx.monitor.snapshot();
            let side = ctx.state.lock().map(|s| s.clone()).ok();
            match side {
                Some(side) => {
                    let pose = ctx.monitor.pose.load();
                    json!({"ok": true, "status": super::status::to_json(&snapshot, &side, pose)})
                }
                None => error("side state unavailable"),
            }
        }
        Request::Motion(m) => super::motion_requests::motion(ctx, &m, &ctx.plan_ids),
        Request::Stop => super::motion_requests::stop(ctx),
        Request::Tare => match tare_refusal(&ctx.monitor) {
            Some(why) => error(why),
            None => tare(ctx),
        },
        Request::ClearFault => {
            let had = ctx.monitor.fault_bits.load(Ordering::Relaxed);
            match ctx.commands.try_send(RtCommand::ClearFault) {
                Ok(()) if had != 0 => {
                    json!({"ok": true, "message": format!("clearing fault {}", super::status::fault_name(had))})
                }
                Ok(()) => json!({"ok": true, "message": "no fault latched"}),
                Err(_) => error("the RT thread is not taking commands"),
            }
        }
    }
}

/// Why a tare cannot be done now, from the sensor link the RT loop publishes: a tare
/// averages the next records, so without a stream it would wait for records that may never
/// come and then take whatever the first ones after a restart say as the bias.
fn tare_refusal(monitor: &Monitor) -> Option<String> {
    if let Some(running) = super::motion_requests::running_motion(monitor) {
        return Some(format!(
            "the desired pose is moving ({running}): tare needs the arm still; stop first"
        ));
    }
    if monitor.sensor_last_record_ns.load(Ordering::Relaxed) == 0 {
        return Some("no sensor record yet: tare needs the sensor streaming".into());
    }
    if monitor.sensor_streaming.load(Ordering::Relaxed) == 0 {
        let since = monitor.sensor_waiting_since_ns.load(Ordering::Relaxed);
        let for_s = crate::rt::sys::session_ns().saturating_sub(since) as f64 * 1e-9;
        return Some(format!(
            "the sensor is not streaming (no record for {for_s:.1} s): tare needs the sensor streaming"
        ));
    }
    None
}

fn tare(ctx: &Context) -> Value {
    match ctx.commands.try_send(RtCommand::Tare {
        samples: ctx.tare_samples,
    }) {
        Ok(()) => {
            json!({"ok": true, "message": format!("taring over the next {} samples; keep the arm still and free", ctx.tare_samples)})
        }
        Err(_) => error("the RT thread is not taking commands"),
    }
}

/// Holds one of the [`MAX_CONNECTIONS`] (+ [`OPERATOR_PLACES`]) places while a connection is
/// served.
#[derive(Debug)]
pub struct Place(Arc<Stats>);

impl Place {
    /// A place, or `None` when all are taken (`operator`: the operator's places too).
    pub fn take(stats: &Arc<Stats>, operator: bool) -> Option<Self> {
        let limit = MAX_CONNECTIONS + if operator { OPERATOR_PLACES } else { 0 };
        let taken = stats
            .open
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |n| {
                (n < limit).then_some(n + 1)
            });
        if operator && matches!(taken, Ok(n) if n >= MAX_CONNECTIONS) {
            stats.operator_places.fetch_add(1, Ordering::Relaxed);
        }
        taken.ok().map(|_| Self(stats.clone()))
    }

    /// The place of a connection just evicted (it gives it back as soon as its task sees the
    /// signal: until then one more is open than the limit).
    fn taken_over(stats: &Arc<Stats>) -> Self {
        stats.open.fetch_add(1, Ordering::Relaxed);
        Self(stats.clone())
    }
}

impl Drop for Place {
    fn drop(&mut self) {
        self.0.open.fetch_sub(1, Ordering::Relaxed);
    }
}

/// A connection's standing until its first complete request: it may be evicted meanwhile.
#[derive(Debug)]
pub struct Ticket {
    id: u64,
    evict: Arc<tokio::sync::Notify>,
    stats: Arc<Stats>,
    proven: bool,
}

impl Ticket {
    fn new(stats: &Arc<Stats>) -> Self {
        let id = stats.next_id.fetch_add(1, Ordering::Relaxed);
        let evict = Arc::new(tokio::sync::Notify::new());
        if let Ok(mut q) = stats.unproven.lock() {
            q.push_back((id, evict.clone()));
        }
        Self {
            id,
            evict,
            stats: stats.clone(),
            proven: false,
        }
    }

    /// The connection sent a complete request: no longer evictable.
    fn prove(&mut self) {
        if !self.proven {
            self.proven = true;
            if let Ok(mut q) = self.stats.unproven.lock() {
                q.retain(|(id, _)| *id != self.id);
            }
        }
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        self.prove();
    }
}

/// A place for a new connection (`operator`: see [`OPERATOR_PLACES`]), taking over the place
/// of the oldest connection without a complete request when all are taken; `None`: every
/// place is held by a connection being served.
pub fn admit(stats: &Arc<Stats>, operator: bool) -> Option<(Place, Ticket)> {
    let place = match Place::take(stats, operator) {
        Some(p) => p,
        None if stats.evict_oldest() => Place::taken_over(stats),
        None => return None,
    };
    Some((place, Ticket::new(stats)))
}

/// Whether the peer on `stream` runs as root or as `daemon_uid` (the daemon's own user).
pub fn is_operator(stream: &tokio::net::UnixStream, daemon_uid: Option<u32>) -> bool {
    stream
        .peer_cred()
        .is_ok_and(|c| c.uid() == 0 || Some(c.uid()) == daemon_uid)
}

/// Turns a connection away without waiting on it: one error line if the socket takes it now.
pub fn refuse(stream: &tokio::net::UnixStream, stats: &Stats) {
    stats.refused.fetch_add(1, Ordering::Relaxed);
    let mut line = error(format!(
        "too many connections (at most {MAX_CONNECTIONS}); try again"
    ))
    .to_string();
    line.push('\n');
    let _ = stream.try_write(line.as_bytes());
}

async fn send(write: &mut tokio::net::unix::OwnedWriteHalf, reply: &Value) -> bool {
    let mut text = reply.to_string();
    text.push('\n');
    matches!(
        tokio::time::timeout(IDLE_TIMEOUT, write.write_all(text.as_bytes())).await,
        Ok(Ok(()))
    )
}

/// Serves one connection until it closes, goes idle, stalls before its first request, is
/// evicted or sends an oversized line.
pub async fn serve(
    stream: tokio::net::UnixStream,
    ctx: Context,
    stats: Arc<Stats>,
    place: Place,
    mut ticket: Ticket,
) {
    let _place = place;
    let (mut read, mut write) = stream.into_split();
    let first_by = tokio::time::Instant::now() + FIRST_REQUEST_TIMEOUT;
    // One request line and its newline; never more is held for a connection.
    let mut buf = vec![0u8; MAX_REQUEST_BYTES + 1];
    let mut filled = 0;
    loop {
        while let Some(end) = buf[..filled].iter().position(|&b| b == b'\n') {
            ticket.prove();
            let reply = handle(&buf[..end], &ctx);
            if !send(&mut write, &reply).await {
                return;
            }
            buf.copy_within(end + 1..filled, 0);
            filled -= end + 1;
        }
        if filled == buf.len() {
            stats.oversized.fetch_add(1, Ordering::Relaxed);
            let e = RequestError::TooLong {
                limit: MAX_REQUEST_BYTES,
            };
            let _ = send(&mut write, &error(format!("{e}; closing"))).await;
            return;
        }
        let until = if ticket.proven {
            tokio::time::Instant::now() + IDLE_TIMEOUT
        } else {
            first_by
        };
        let evict = ticket.evict.clone();
        let read_more = tokio::time::timeout_at(until, read.read(&mut buf[filled..]));
        tokio::select! {
            got = read_more => match got {
                Ok(Ok(0) | Err(_)) => return,
                Ok(Ok(n)) => filled += n,
                Err(_) => {
                    let _ = send(&mut write, &timed_out(&stats, ticket.proven)).await;
                    return;
                }
            },
            () = evict.notified(), if !ticket.proven => {
                let reply = error(format!(
                    "closed: no complete request yet and every place taken (at most \
                     {MAX_CONNECTIONS}); a new connection took this one's place"
                ));
                let _ = send(&mut write, &reply).await;
                return;
            }
        }
    }
}

/// Counts a connection closed for silence and says why.
fn timed_out(stats: &Stats, proven: bool) -> Value {
    if proven {
        stats.idle_closed.fetch_add(1, Ordering::Relaxed);
        error(format!(
            "no complete request for {} s; closing",
            IDLE_TIMEOUT.as_secs()
        ))
    } else {
        stats.stalled.fetch_add(1, Ordering::Relaxed);
        error(format!(
            "no complete request within {} s of connecting; closing",
            FIRST_REQUEST_TIMEOUT.as_secs()
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_are_capped_and_given_back() {
        let stats = Arc::new(Stats::default());
        let held: Vec<Place> = (0..MAX_CONNECTIONS)
            .map(|_| Place::take(&stats, false).unwrap())
            .collect();
        assert!(Place::take(&stats, false).is_none());
        let operator: Vec<Place> = (0..OPERATOR_PLACES)
            .map(|_| Place::take(&stats, true).unwrap())
            .collect();
        assert!(Place::take(&stats, true).is_none());
        assert_eq!(
            stats.operator_places.load(Ordering::Relaxed),
            OPERATOR_PLACES
        );
        drop(held);
        drop(operator);
        assert_eq!(stats.open.load(Ordering::Relaxed), 0);
        assert!(Place::take(&stats, false).is_some());
    }

    #[test]
    fn a_new_connection_takes_the_place_of_the_oldest_without_a_request() {
        let stats = Arc::new(Stats::default());
        let mut held: Vec<(Place, Ticket)> = (0..MAX_CONNECTIONS)
            .map(|_| admit(&stats, false).unwrap())
            .collect();
        // All served ones but the oldest two have sent a request.
        for (_, ticket) in held.iter_mut().skip(2) {
            ticket.prove();
        }
        let oldest = held[0].1.evict.clone();
        let next = held[1].1.evict.clone();
        let newcomer = admit(&stats, false).expect("an evictable place");
        assert_eq!(stats.evicted.load(Ordering::Relaxed), 1);
        // The oldest got the signal (stored as a permit), the next one not.
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .unwrap();
        rt.block_on(async {
            oldest.notified().await;
            let waited = tokio::time::timeout(Duration::from_millis(50), next.notified()).await;
            assert!(waited.is_err(), "the second oldest was not evicted");
        });
        drop(held.remove(0));
        let second = admit(&stats, false).expect("the second oldest's place");
        assert_eq!(stats.evicted.load(Ordering::Relaxed), 2);
        drop(held.remove(0));
        // Now every place is held by a connection that sent a request: refused.
        let mut all = vec![newcomer, second];
        for (_, t) in &mut all {
            t.prove();
        }
        assert!(admit(&stats, false).is_none());
        assert_eq!(stats.open.load(Ordering::Relaxed), MAX_CONNECTIONS);
    }

    #[test]
    fn a_regular_file_or_directory_is_refused_and_kept() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("control.sock");
        std::fs::write(&file, "precious").unwrap();
        let e = bind(&file).unwrap_err().to_string();
        assert!(
            e.contains("control_socket.path") && e.contains("regular file"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "precious");
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        let e = bind(&sub).unwrap_err().to_string();
        assert!(e.contains("a directory"), "{e}");
        assert!(sub.is_dir());
    }

    #[test]
    fn a_stale_socket_is_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("control.sock");
        drop(UnixListener::bind(&path).unwrap());
        let listener = bind(&path).unwrap();
        assert!(std::os::unix::net::UnixStream::connect(&path).is_ok());
        drop(listener);
    }
}
