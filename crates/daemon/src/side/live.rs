//! The live view: the session log's messages served with the Foxglove WebSocket protocol
//! (`foxglove.websocket.v1`, the Foxglove SDK's server), for a Foxglove app to open while the
//! daemon runs (`[live]` in the config).
//!
//! What is shown, at which rate and in which bytes, is decided by the log writer: its tap
//! ([`telemetry::MessageTap`]) hands every message it writes to [`LiveTap`] on the side
//! thread. The tap keeps those at the log's viewing rates on channels some client subscribed
//! to, and always the latched ones (`/robot_description`, `/tf_static`, `/lwr/config`: their
//! latest message goes to each new subscriber), and `try_send`s them through a bounded queue
//! to the live thread; a full queue drops the message, counted (`status`: `live.dropped`).
//! So the side thread never waits for a client and the RT thread never sees any of this.
//!
//! The live thread is one std thread with a small stack and a current-thread tokio runtime:
//! the server's tasks (accept, one per client) run there and nowhere else. Each client has
//! the SDK's own outbox of [`CLIENT_BACKLOG`] messages; when a client does not keep up, the
//! SDK drops its oldest messages (that client's alone, not counted by the SDK).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use foxglove::websocket::{ChannelView, Client, ServerListener};
use foxglove::{ChannelBuilder, Context, PartialMetadata, RawChannel, Schema, WebSocketServer};
use serde_json::{Value, json};
use telemetry::schemas::{CHANNELS, MESSAGE_ENCODING, SCHEMA_ENCODING};
use telemetry::{MessageTap, TappedMessage};
use tokio::sync::{mpsc, oneshot};

use crate::config::LiveConfig;

/// Messages the queue from the side thread holds (about half a second at 1 kHz).
const QUEUE: usize = 512;
/// Messages each client's outbox in the SDK holds before its oldest are dropped.
pub const CLIENT_BACKLOG: usize = 1024;
/// Stack of the live thread (resident under `mlockall`).
const LIVE_STACK_BYTES: usize = 256 * 1024;
/// How long the start waits for the server to listen.
const START_TIMEOUT: Duration = Duration::from_secs(5);
/// How often the client count and the subscriptions are re-read.
const TICK: Duration = Duration::from_millis(100);
/// How long a stop waits for the clients to be closed.
const STOP_TIMEOUT: Duration = Duration::from_secs(1);

/// Counters of the live view, shared by the tap, the live thread and `status`.
#[derive(Debug, Default)]
pub struct LiveStats {
    /// Messages handed to the server (each goes to every client subscribed to its channel).
    pub published: AtomicU64,
    /// Messages dropped because the queue to the live thread was full.
    pub dropped: AtomicU64,
    /// Clients connected now (re-read every 100 ms).
    pub clients: AtomicU64,
    /// Connections accepted so far.
    pub connections: AtomicU64,
    /// Bit `i`: `CHANNELS[i]` has a subscriber.
    subscribed: AtomicU32,
}

/// What `status` shows of the live view.
#[derive(Debug, Clone, Default)]
pub struct LiveStatus {
    /// `live.enabled`.
    pub enabled: bool,
    /// The address the server listens on (port 0 in `live.bind` resolved).
    pub addr: Option<SocketAddr>,
    /// Why it is not serving, when enabled.
    pub error: Option<String>,
    /// Counters.
    pub stats: Arc<LiveStats>,
}

impl LiveStatus {
    /// The `live` object of the status JSON.
    pub fn to_json(&self) -> Value {
        let n = |c: &AtomicU64| c.load(Ordering::Relaxed);
        json!({
            "enabled": self.enabled,
            "bind": self.addr.map(|a| a.to_string()),
            "url": self.addr.map(url),
            "clients": n(&self.stats.clients),
            "connections": n(&self.stats.connections),
            "published": n(&self.stats.published),
            "dropped": n(&self.stats.dropped),
            "error": self.error,
        })
    }
}

/// The address a Foxglove app opens for a server listening on `addr`.
pub fn url(addr: SocketAddr) -> String {
    format!("ws://{addr}")
}

/// One message on its way to the live thread.
#[derive(Debug)]
struct Outgoing {
    /// Index in [`CHANNELS`].
    channel: usize,
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The writer's observer that feeds the live thread (see the module documentation).
#[derive(Debug)]
pub struct LiveTap {
    queue: mpsc::Sender<Outgoing>,
    stats: Arc<LiveStats>,
}

impl MessageTap for LiveTap {
    fn message(&self, m: &TappedMessage<'_>) {
        let Some(channel) = CHANNELS.iter().position(|c| c.topic == m.channel.topic) else {
            return;
        };
        let subscribed = self.stats.subscribed.load(Ordering::Relaxed) & (1 << channel) != 0;
        if !m.viewing || !(m.channel.latched || subscribed) {
            return;
        }
        let out = Outgoing {
            channel,
            log_time_ns: m.log_time_ns,
            data: m.data.to_vec(),
        };
        if self.queue.try_send(out).is_err() {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// A running live view.
#[derive(Debug)]
pub struct Live {
    /// The address it listens on.
    pub addr: SocketAddr,
    /// The observer to give the log writer.
    pub tap: Arc<LiveTap>,
    /// Its counters.
    pub stats: Arc<LiveStats>,
    stop: oneshot::Sender<()>,
    thread: std::thread::JoinHandle<()>,
}

impl Live {
    /// Closes the clients and ends the live thread (at most about a second).
    pub fn stop(self) {
        let _ = self.stop.send(());
        let _ = self.thread.join();
    }
}

/// Starts the live view of `config` on its own thread, once it listens; `Ok(None)` when it
/// is disabled.
///
/// # Errors
/// The address cannot be listened on (in use, not local), or the thread cannot start; the
/// message names the address.
pub fn start(config: &LiveConfig) -> Result<Option<Live>, String> {
    if !config.enabled {
        return Ok(None);
    }
    let bind = config.bind;
    let failed = |e: std::io::Error| format!("live view on {bind}: {e}");
    let (queue, incoming) = mpsc::channel(QUEUE);
    let (stop, stopped) = oneshot::channel();
    let (ready_tx, ready) = std::sync::mpsc::sync_channel(1);
    let stats = Arc::new(LiveStats::default());
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .thread_stack_size(LIVE_STACK_BYTES)
        .build()
        .map_err(failed)?;
    let thread_stats = stats.clone();
    let thread = std::thread::Builder::new()
        .name("dq-live".into())
        .stack_size(LIVE_STACK_BYTES)
        .spawn(move || {
            // The SDK reports every client's connection trouble (a reset, a failed handshake)
            // at error level; a viewer that goes away is not the service's fault, and the
            // journal's errors are kept for faults. What matters is in `status` (`live`).
            let quiet = tracing::subscriber::NoSubscriber::default();
            tracing::subscriber::with_default(quiet, || {
                runtime.block_on(serve(bind, incoming, stopped, thread_stats, ready_tx));
                runtime.shutdown_timeout(STOP_TIMEOUT);
            });
        })
        .map_err(failed)?;
    let addr = match ready.recv_timeout(START_TIMEOUT) {
        Ok(Ok(addr)) => addr,
        Ok(Err(e)) => {
            let _ = thread.join();
            return Err(e);
        }
        Err(_) => return Err(format!("live view on {bind}: not listening after 5 s")),
    };
    let tap = Arc::new(LiveTap {
        queue,
        stats: stats.clone(),
    });
    Ok(Some(Live {
        addr,
        tap,
        stats,
        stop,
        thread,
    }))
}

/// The latest message of a latched channel.
#[derive(Debug, Clone)]
struct Latest {
    log_time_ns: u64,
    data: Vec<u8>,
}

/// The server's callbacks (on the live thread): subscriptions and the latched messages.
struct Listener {
    channels: Vec<Arc<RawChannel>>,
    latched: Mutex<Vec<Option<Latest>>>,
    stats: Arc<LiveStats>,
}

impl Listener {
    /// Which channels have a subscriber, for the tap.
    fn update_subscriptions(&self) {
        let mask = self
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.has_sinks())
            .fold(0u32, |m, (i, _)| m | (1 << i));
        self.stats.subscribed.store(mask, Ordering::Relaxed);
    }

    /// Publishes one message; keeps it if its channel is latched.
    fn publish(&self, m: Outgoing) {
        let Some(channel) = self.channels.get(m.channel) else {
            return;
        };
        channel.log_with_meta(&m.data, PartialMetadata::with_log_time(m.log_time_ns));
        self.stats.published.fetch_add(1, Ordering::Relaxed);
        if CHANNELS[m.channel].latched
            && let Ok(mut latched) = self.latched.lock()
            && let Some(slot) = latched.get_mut(m.channel)
        {
            *slot = Some(Latest {
                log_time_ns: m.log_time_ns,
                data: m.data,
            });
        }
    }
}

impl ServerListener for Listener {
    fn on_subscribe(&self, client: Client, channel: ChannelView<'_>) {
        self.update_subscriptions();
        let Some(i) = self.channels.iter().position(|c| c.id() == channel.id()) else {
            return;
        };
        let Some(sink) = client.sink_id() else {
            return;
        };
        let latest = self
            .latched
            .lock()
            .ok()
            .and_then(|l| l.get(i).cloned().flatten());
        if let Some(m) = latest {
            let meta = PartialMetadata::with_log_time(m.log_time_ns);
            self.channels[i].log_with_meta_to_sink(&m.data, meta, Some(sink));
        }
    }

    fn on_unsubscribe(&self, _client: Client, _channel: ChannelView<'_>) {
        self.update_subscriptions();
    }

    fn on_client_connect(&self) {
        self.stats.connections.fetch_add(1, Ordering::Relaxed);
        self.stats.clients.fetch_add(1, Ordering::Relaxed);
    }
}

/// Every channel of the log, in a context of its own (nothing else logs into it).
fn channels(ctx: &Arc<Context>) -> Result<Vec<Arc<RawChannel>>, foxglove::FoxgloveError> {
    CHANNELS
        .iter()
        .map(|spec| {
            let schema = Schema::new(
                spec.schema_name,
                SCHEMA_ENCODING,
                spec.schema_definition().into_bytes(),
            );
            ChannelBuilder::new(spec.topic)
                .context(ctx)
                .message_encoding(MESSAGE_ENCODING)
                .schema(schema)
                .build_raw()
        })
        .collect()
}

/// The live thread: listens, reports the bound address (or why not), then publishes what
/// the queue brings until told to stop.
async fn serve(
    bind: SocketAddr,
    mut incoming: mpsc::Receiver<Outgoing>,
    mut stopped: oneshot::Receiver<()>,
    stats: Arc<LiveStats>,
    ready: std::sync::mpsc::SyncSender<Result<SocketAddr, String>>,
) {
    let ctx = Context::new();
    let channels = match channels(&ctx) {
        Ok(c) => c,
        Err(e) => {
            let _ = ready.send(Err(format!("live view: channels: {e}")));
            return;
        }
    };
    let listener = Arc::new(Listener {
        latched: Mutex::new(vec![None; channels.len()]),
        channels,
        stats: stats.clone(),
    });
    // The live view's address is the front door (every client's name for the protocol,
    // `live_proxy`); the SDK's server listens behind it on an internal loopback port. An IP
    // literal, so the SDK's bind needs no name lookup (which would start a thread).
    let public = match tokio::net::TcpListener::bind(bind).await {
        Ok(l) => l,
        Err(e) => {
            let _ = ready.send(Err(format!("live view on {bind}: {e}")));
            return;
        }
    };
    let started = WebSocketServer::new()
        .name("dq-admittance")
        .context(&ctx)
        .bind(std::net::Ipv4Addr::LOCALHOST.to_string(), 0)
        .message_backlog_size(CLIENT_BACKLOG)
        .listener(listener.clone())
        .start()
        .await;
    let server = match started {
        Ok(s) => s,
        Err(e) => {
            let _ = ready.send(Err(format!("live view on {bind}: {e}")));
            return;
        }
    };
    let internal = SocketAddr::from((std::net::Ipv4Addr::LOCALHOST, server.port()));
    let addr = match public.local_addr() {
        Ok(a) => a,
        Err(e) => {
            let _ = ready.send(Err(format!("live view on {bind}: {e}")));
            return;
        }
    };
    if ready.send(Ok(addr)).is_err() {
        return;
    }
    let front = tokio::spawn(super::live_proxy::serve(public, internal));
    let mut tick = tokio::time::interval(TICK);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        tokio::select! {
            m = incoming.recv() => match m {
                Some(m) => listener.publish(m),
                None => break,
            },
            _ = tick.tick() => {
                let clients = server.client_count() as u64;
                stats.clients.store(clients, Ordering::Relaxed);
                listener.update_subscriptions();
            }
            _ = &mut stopped => break,
        }
    }
    front.abort();
    stats.subscribed.store(0, Ordering::Relaxed);
    let _ = tokio::time::timeout(STOP_TIMEOUT, server.stop().wait()).await;
}

#[cfg(test)]
mod tests {
    use super::*;
    use telemetry::schemas::{TOPIC_CONTROLLER_STATE, TOPIC_ROBOT_DESCRIPTION, TOPIC_WRENCH};

    fn message<'a>(topic: &str, viewing: bool, data: &'a [u8]) -> TappedMessage<'a> {
        TappedMessage {
            channel: telemetry::schemas::channel(topic).unwrap(),
            sequence: 0,
            log_time_ns: 7,
            data,
            viewing,
        }
    }

    fn index(topic: &str) -> usize {
        CHANNELS.iter().position(|c| c.topic == topic).unwrap()
    }

    #[test]
    fn the_tap_forwards_what_is_watched_and_counts_what_a_full_queue_drops() {
        let (queue, mut incoming) = mpsc::channel(2);
        let stats = Arc::new(LiveStats::default());
        let tap = LiveTap {
            queue,
            stats: stats.clone(),
        };
        // Nobody subscribed: only the latched channel goes through.
        tap.message(&message(TOPIC_WRENCH, true, b"w"));
        tap.message(&message(TOPIC_ROBOT_DESCRIPTION, true, b"urdf"));
        let first = incoming.try_recv().unwrap();
        assert_eq!(
            (first.channel, first.data.as_slice(), first.log_time_ns),
            (index(TOPIC_ROBOT_DESCRIPTION), &b"urdf"[..], 7)
        );
        assert!(incoming.try_recv().is_err());
        // Subscribed: the controller state at the viewing rate only; the third one is dropped.
        stats
            .subscribed
            .store(1 << index(TOPIC_CONTROLLER_STATE), Ordering::Relaxed);
        for viewing in [true, false, true, false, true] {
            tap.message(&message(TOPIC_CONTROLLER_STATE, viewing, b"s"));
        }
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 1);
        assert_eq!(incoming.try_recv().unwrap().data, b"s");
        assert_eq!(incoming.try_recv().unwrap().data, b"s");
        assert!(incoming.try_recv().is_err());
    }

    #[test]
    fn disabled_starts_nothing_and_a_port_in_use_is_an_error_naming_it() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let bind = taken.local_addr().unwrap();
        let off = LiveConfig {
            enabled: false,
            bind,
        };
        assert!(start(&off).unwrap().is_none());
        let e = start(&LiveConfig {
            enabled: true,
            bind,
        })
        .unwrap_err();
        assert!(e.contains(&bind.to_string()), "{e}");
    }

    #[test]
    fn port_zero_reports_the_bound_port_and_stops() {
        let config = LiveConfig {
            enabled: true,
            bind: "127.0.0.1:0".parse().unwrap(),
        };
        let live = start(&config).unwrap().unwrap();
        assert!(live.addr.ip().is_loopback() && live.addr.port() != 0);
        std::net::TcpStream::connect(live.addr).unwrap();
        let addr = live.addr;
        live.stop();
        assert!(std::net::TcpStream::connect(addr).is_err());
    }
}
