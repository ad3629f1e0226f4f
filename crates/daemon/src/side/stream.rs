//! The streamed reference: UDP datagrams in the `reference-stream` format from one program
//! on the loopback (`motion.stream_bind`), checked here and handed to the RT thread, which
//! takes the newest each cycle through the motion generator's follower and logs each one it
//! takes as an input.
//!
//! Refused here, counted by reason: malformed datagrams; datagrams from another sender than
//! the stream's (a stream locks to its first sender until it has been silent for
//! `motion.stream_timeout_s`); out-of-order sequence numbers; stale samples (their time not
//! after the newest one's, or received more than `motion.stream_max_age_s` later than the
//! stream's best delivery, the sender's clock offset being estimated from the samples
//! themselves); non-unit rotations; over-limit samples (a twist over the speed limits, or a
//! jump from the previous sample faster than twice them); poses outside the workspace box;
//! samples while the daemon is not commanding or a move or trajectory runs.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::{Arc, Mutex};

use crossbeam_channel::Sender;
use dq::{DualQuaternion, Quaternion, Vector3};
use reference_stream::{Sample, sequence_newer};
use serde_json::{Value, json};

use crate::config::MotionConfig;
use crate::rt::RtCommand;
use crate::rt::monitor::Monitor;

/// Why a datagram was not handed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamRefusal {
    /// Not a sample of the format.
    Malformed,
    /// From another sender than the stream's.
    Foreign,
    /// Its sequence number is not newer than the newest taken.
    OutOfOrder,
    /// Its time is not after the newest's, or it arrived too late.
    Stale,
    /// The rotation is not unit.
    NonUnit,
    /// Faster than the limits allow.
    OverLimit,
    /// Outside the workspace box.
    OutsideWorkspace,
    /// The daemon is not commanding, or a move or trajectory runs.
    NotNow,
}

const REFUSALS: [(StreamRefusal, &str); 8] = [
    (StreamRefusal::Malformed, "malformed"),
    (StreamRefusal::Foreign, "foreign_sender"),
    (StreamRefusal::OutOfOrder, "out_of_order"),
    (StreamRefusal::Stale, "stale"),
    (StreamRefusal::NonUnit, "non_unit"),
    (StreamRefusal::OverLimit, "over_limit"),
    (StreamRefusal::OutsideWorkspace, "outside_workspace"),
    (StreamRefusal::NotNow, "not_commanding_or_busy"),
];

/// What the stream receiver publishes for status.
#[derive(Debug, Default)]
pub struct StreamStats {
    /// The address bound (`None`: not listening, `motion.stream_enabled = false` or not
    /// started yet), or why there is none.
    pub bound: Mutex<Option<Result<SocketAddr, String>>>,
    /// The stream's sender now (`None`: no stream).
    pub sender: Mutex<Option<SocketAddr>>,
    /// Datagrams received.
    pub received: AtomicU64,
    /// Samples handed to the RT thread.
    pub forwarded: AtomicU64,
    refused: [AtomicU64; 8],
    /// Bit per reason: already warned of in this stream (a new stream warns again).
    warned: AtomicU64,
    /// The last refusal, in words.
    pub last_refusal: Mutex<Option<String>>,
    /// Samples handed on in the last whole second.
    pub rate_hz: AtomicU64,
    /// When the last sample was handed on, session ns (0: never).
    pub last_forwarded_ns: AtomicU64,
}

impl StreamStats {
    fn refuse(&self, why: StreamRefusal, detail: String) {
        if let Some(i) = REFUSALS.iter().position(|(r, _)| *r == why) {
            self.refused[i].fetch_add(1, Relaxed);
            let bit = 1u64 << i;
            if self.warned.fetch_or(bit, Relaxed) & bit == 0 {
                tracing::warn!("streamed reference: refused a sample: {detail}");
            }
        }
        if let Ok(mut last) = self.last_refusal.lock() {
            *last = Some(detail);
        }
    }

    /// Refusals by reason, for status (the RT thread's own are added there).
    pub fn to_json(&self) -> Value {
        let refused: serde_json::Map<String, Value> = REFUSALS
            .iter()
            .zip(&self.refused)
            .map(|((_, name), n)| ((*name).to_owned(), json!(n.load(Relaxed))))
            .collect();
        let bound = self.bound.lock().ok().and_then(|b| b.clone());
        json!({
            "listening": bound.as_ref().and_then(|b| b.as_ref().ok()).map(ToString::to_string),
            "error": bound.and_then(Result::err),
            "sender": self.sender.lock().ok().and_then(|s| s.map(|a| a.to_string())),
            "received": self.received.load(Relaxed),
            "forwarded": self.forwarded.load(Relaxed),
            "rate_hz": self.rate_hz.load(Relaxed),
            "refused": refused,
            "last_refusal": self.last_refusal.lock().ok().and_then(|l| l.clone()),
        })
    }
}

/// The stream's state between datagrams.
#[derive(Debug)]
struct StreamState {
    sender: SocketAddr,
    last_rx_s: f64,
    sequence: u32,
    time_s: f64,
    pose: DualQuaternion,
    /// Smallest `receive time - sample time` seen: the sender's clock offset plus the
    /// quickest delivery.
    best_offset_s: f64,
}

/// The checks of one datagram against the stream so far.
struct Checker<'a> {
    config: &'a MotionConfig,
    monitor: &'a Monitor,
}

impl Checker<'_> {
    fn check(
        &self,
        stream: &mut Option<StreamState>,
        bytes: &[u8],
        from: SocketAddr,
        rx_s: f64,
    ) -> Result<(Sample, DualQuaternion), (StreamRefusal, String)> {
        if let Some(s) = stream.as_ref()
            && rx_s - s.last_rx_s >= self.config.stream_timeout_s
        {
            // Silent for its timeout: the stream has ended; a new one may start.
            *stream = None;
        }
        let sample = Sample::parse(bytes)
            .map_err(|e| (StreamRefusal::Malformed, format!("from {from}: {e}")))?;
        let seq = sample.sequence;
        if let Some(s) = stream.as_ref() {
            if s.sender != from {
                let why = format!("from {from}, while the stream comes from {}", s.sender);
                return Err((StreamRefusal::Foreign, why));
            }
            if !sequence_newer(seq, s.sequence) {
                let why = format!("sequence {seq} is not after {}", s.sequence);
                return Err((StreamRefusal::OutOfOrder, why));
            }
            // Finite: the parser refuses others.
            if sample.time_s <= s.time_s {
                let why = format!(
                    "sample {seq}: time {} s is not after the previous sample's {} s",
                    sample.time_s, s.time_s
                );
                return Err((StreamRefusal::Stale, why));
            }
            let late = (rx_s - sample.time_s) - s.best_offset_s;
            if late > self.config.stream_max_age_s {
                let why = format!(
                    "sample {seq} arrived {:.1} ms late (at most {:.1} ms)",
                    late * 1e3,
                    self.config.stream_max_age_s * 1e3
                );
                return Err((StreamRefusal::Stale, why));
            }
        }
        let norm_error = sample.rotation_norm_error();
        if norm_error > reference_stream::MAX_ROTATION_NORM_ERROR {
            let why = format!("sample {seq}: the rotation's norm is off 1 by {norm_error:e}");
            return Err((StreamRefusal::NonUnit, why));
        }
        let [w, x, y, z] = sample.rotation;
        let r = Quaternion::new(w, x, y, z);
        let t = Vector3::from(sample.translation_m);
        let pose = DualQuaternion::from_rotation_translation(r.scale(1.0 / r.norm()), &t);
        if let Some((axis, value, bound)) = self.config.outside_workspace(&t) {
            let why = format!(
                "sample {seq}: {} = {value:.4} m is outside the workspace box (bound {bound} m)",
                ["x", "y", "z"][axis]
            );
            return Err((StreamRefusal::OutsideWorkspace, why));
        }
        self.check_speed(stream.as_ref(), &sample, &pose)?;
        if crate::side::motion_requests::not_commanding(self.monitor).is_some()
            || matches!(self.monitor.motion_source.load(Relaxed), 1 | 2)
        {
            let why = format!("sample {seq}: not commanding, or a move or trajectory runs");
            return Err((StreamRefusal::NotNow, why));
        }
        Ok((sample, pose))
    }

    fn check_speed(
        &self,
        stream: Option<&StreamState>,
        sample: &Sample,
        pose: &DualQuaternion,
    ) -> Result<(), (StreamRefusal, String)> {
        let l = &self.config.limits;
        let seq = sample.sequence;
        if let Some(tw) = &sample.twist {
            let v = Vector3::from(tw.linear_m_s).norm();
            let w = Vector3::from(tw.angular_rad_s).norm();
            if v > l.translation_speed * (1.0 + 1e-9) || w > l.rotation_speed * (1.0 + 1e-9) {
                let why = format!(
                    "sample {seq}: its twist ({v:.4} m/s, {w:.4} rad/s) is over the limits ({} m/s, {} rad/s)",
                    l.translation_speed, l.rotation_speed
                );
                return Err((StreamRefusal::OverLimit, why));
            }
        }
        let Some(s) = stream else {
            return self.check_first(sample, pose);
        };
        let dt = sample.time_s - s.time_s;
        let v = (pose.translation() - s.pose.translation()).norm() / dt;
        let angle = 2.0
            * s.pose
                .rotation()
                .dot(&pose.rotation())
                .abs()
                .min(1.0)
                .acos();
        let w = angle / dt;
        if v > 2.0 * l.translation_speed || w > 2.0 * l.rotation_speed {
            let why = format!(
                "sample {seq}: a jump of {v:.4} m/s, {w:.4} rad/s from the previous sample, over twice the limits ({} m/s, {} rad/s)",
                l.translation_speed, l.rotation_speed
            );
            return Err((StreamRefusal::OverLimit, why));
        }
        Ok(())
    }
}

impl Checker<'_> {
    /// A stream's first sample must be near the desired pose now: within what the limits
    /// cover in two stream timeouts (at least 10 mm and 0.05 rad). A stream cannot start
    /// elsewhere and have the follower run there; a program starts at
    /// `status.motion.desired_pose`.
    fn check_first(
        &self,
        sample: &Sample,
        pose: &DualQuaternion,
    ) -> Result<(), (StreamRefusal, String)> {
        let Some(now) = self.monitor.pose.load() else {
            return Ok(());
        };
        let x_d = DualQuaternion::from_vec8(&dq::Vector8::from(now.x_d));
        let l = &self.config.limits;
        let reach = (2.0 * l.translation_speed * self.config.stream_timeout_s).max(0.01);
        let turn = (2.0 * l.rotation_speed * self.config.stream_timeout_s).max(0.05);
        let distance = (pose.translation() - x_d.translation()).norm();
        let angle = 2.0 * x_d.rotation().dot(&pose.rotation()).abs().min(1.0).acos();
        if distance > reach || angle > turn {
            let why = format!(
                "sample {}: a stream's first sample is {:.1} mm and {angle:.3} rad from the desired pose (at most {:.1} mm and {turn:.3} rad): start at status motion.desired_pose",
                sample.sequence,
                distance * 1e3,
                reach * 1e3
            );
            return Err((StreamRefusal::OverLimit, why));
        }
        Ok(())
    }
}

/// Receives the stream until the runtime ends.
pub async fn serve(
    socket: tokio::net::UdpSocket,
    config: MotionConfig,
    monitor: Arc<Monitor>,
    commands: Sender<RtCommand>,
    stats: Arc<StreamStats>,
) {
    let mut buf = [0u8; 512];
    let mut stream: Option<StreamState> = None;
    let (mut window_start, mut window_count) = (0.0f64, 0u64);
    loop {
        let Ok((n, from)) = socket.recv_from(&mut buf).await else {
            continue;
        };
        let rx_ns = crate::rt::sys::session_ns();
        let rx_s = rx_ns as f64 * 1e-9;
        stats.received.fetch_add(1, Relaxed);
        let checker = Checker {
            config: &config,
            monitor: &monitor,
        };
        let had_stream = stream.is_some();
        match checker.check(&mut stream, &buf[..n], from, rx_s) {
            Err((why, detail)) => stats.refuse(why, detail),
            Ok((sample, pose)) => {
                let offset = rx_s - sample.time_s;
                let best_offset_s = stream
                    .as_ref()
                    .map_or(offset, |s| s.best_offset_s.min(offset));
                if !had_stream || stream.is_none() {
                    tracing::info!("streamed reference from {from}");
                    stats.warned.store(0, Relaxed);
                    if let Ok(mut s) = stats.sender.lock() {
                        *s = Some(from);
                    }
                }
                stream = Some(StreamState {
                    sender: from,
                    last_rx_s: rx_s,
                    sequence: sample.sequence,
                    time_s: sample.time_s,
                    pose,
                    best_offset_s,
                });
                let input = telemetry::MotionInput {
                    after_cycles: 0,
                    kind: telemetry::MotionInputKind::StreamSample,
                    source: motion::Source::Stream.code(),
                    replace: false,
                    id: sample.sequence,
                    index: 0,
                    count: 0,
                    time_s: sample.time_s,
                    pose: pose.vec8().into(),
                    twist: sample.twist.map(|t| {
                        let [a, b, c] = t.angular_rad_s;
                        let [d, e, f] = t.linear_m_s;
                        [a, b, c, d, e, f]
                    }),
                };
                if commands.try_send(RtCommand::Motion(input)).is_ok() {
                    stats.forwarded.fetch_add(1, Relaxed);
                    stats.last_forwarded_ns.store(rx_ns, Relaxed);
                    window_count += 1;
                } else {
                    stats.refuse(
                        StreamRefusal::NotNow,
                        format!("sample {}: the RT thread's queue is full", sample.sequence),
                    );
                }
            }
        }
        if rx_s - window_start >= 1.0 {
            stats.rate_hz.store(window_count, Relaxed);
            (window_start, window_count) = (rx_s, 0);
        }
    }
}

/// Binds the streamed reference's socket (`motion.stream_bind`) and starts its receiver; a
/// socket that cannot be bound is said on the journal and in status, and the daemon runs on
/// without the stream.
pub fn start(
    config: &crate::config::MotionConfig,
    monitor: &Arc<Monitor>,
    commands: &crossbeam_channel::Sender<RtCommand>,
    state: &Arc<Mutex<super::status::SideState>>,
) {
    let Some(stats) = state.lock().ok().map(|s| s.stream.clone()) else {
        return;
    };
    if !config.stream_enabled {
        return;
    }
    let bound = std::net::UdpSocket::bind(config.stream_bind)
        .and_then(|s| s.set_nonblocking(true).map(|()| s))
        .and_then(tokio::net::UdpSocket::from_std);
    let result = match bound {
        Ok(socket) => {
            let local = socket.local_addr().ok();
            tokio::spawn(serve(
                socket,
                *config,
                monitor.clone(),
                commands.clone(),
                stats.clone(),
            ));
            match local {
                Some(a) if a.ip().is_loopback() => {
                    tracing::info!("streamed reference on udp {a}");
                    Ok(a)
                }
                Some(a) => {
                    tracing::warn!(
                        "streamed reference on udp {a}, not a loopback address: whoever reaches it can move the arm (the format has no authentication)"
                    );
                    Ok(a)
                }
                None => Err("the stream's socket has no local address".to_owned()),
            }
        }
        Err(e) => {
            let message = format!("cannot listen on {}: {e}", config.stream_bind);
            tracing::warn!("streamed reference: {message}; running without it");
            Err(message)
        }
    };
    if let Ok(mut b) = stats.bound.lock() {
        *b = Some(result);
    }
}
