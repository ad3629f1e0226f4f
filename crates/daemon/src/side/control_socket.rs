//! The Unix control socket: one JSON request per line (`{"cmd":"status"}`, `"tare"`,
//! `"clear-fault"`), one JSON reply per line. Mode 0660: the service's group may use it.

use std::os::unix::fs::PermissionsExt as _;
use std::os::unix::net::UnixListener;
use std::path::Path;
use std::sync::{Arc, Mutex};

use anyhow::Context as _;
use crossbeam_channel::Sender;
use serde_json::{Value, json};
use tokio::io::{AsyncBufReadExt as _, AsyncWriteExt as _, BufReader};

use super::SideState;
use crate::rt::{Monitor, RtCommand};

/// Binds the socket (replacing a stale one) with mode 0660.
///
/// # Errors
/// The directory cannot be created or the socket cannot be bound.
pub fn bind(path: &Path) -> anyhow::Result<UnixListener> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("creating the control socket directory {}", dir.display()))?;
    }
    if path.exists() {
        // A socket left by a previous run: nobody answers on it any more.
        if std::os::unix::net::UnixStream::connect(path).is_ok() {
            anyhow::bail!(
                "control_socket.path {} is in use by a running daemon",
                path.display()
            );
        }
        let _ = std::fs::remove_file(path);
    }
    let listener = UnixListener::bind(path)
        .with_context(|| format!("binding control_socket.path {}", path.display()))?;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o660))
        .with_context(|| format!("chmod 0660 {}", path.display()))?;
    listener.set_nonblocking(true)?;
    Ok(listener)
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
}

/// Answers one request.
pub fn handle(line: &str, ctx: &Context) -> Value {
    let request: Value = match serde_json::from_str(line) {
        Ok(v) => v,
        Err(e) => return json!({"ok": false, "error": format!("bad request: {e}")}),
    };
    match request.get("cmd").and_then(Value::as_str) {
        Some("status") => {
            let snapshot = ctx.monitor.snapshot();
            let side = ctx.state.lock().map(|s| s.clone()).ok();
            match side {
                Some(side) => {
                    json!({"ok": true, "status": super::status::to_json(&snapshot, &side)})
                }
                None => json!({"ok": false, "error": "side state unavailable"}),
            }
        }
        Some("tare") => match ctx.commands.try_send(RtCommand::Tare {
            samples: ctx.tare_samples,
        }) {
            Ok(()) => {
                json!({"ok": true, "message": format!("taring over the next {} samples; keep the arm still and free", ctx.tare_samples)})
            }
            Err(_) => json!({"ok": false, "error": "the RT thread is not taking commands"}),
        },
        Some("clear-fault") => {
            let had = ctx
                .monitor
                .fault_bits
                .load(std::sync::atomic::Ordering::Relaxed);
            match ctx.commands.try_send(RtCommand::ClearFault) {
                Ok(()) if had != 0 => {
                    json!({"ok": true, "message": format!("clearing fault {}", super::status::fault_name(had))})
                }
                Ok(()) => json!({"ok": true, "message": "no fault latched"}),
                Err(_) => json!({"ok": false, "error": "the RT thread is not taking commands"}),
            }
        }
        Some(other) => {
            json!({"ok": false, "error": format!("unknown cmd {other:?} (status, tare, clear-fault)")})
        }
        None => json!({"ok": false, "error": "missing \"cmd\""}),
    }
}

/// Serves one connection until it closes (bounded line length).
pub async fn serve(stream: tokio::net::UnixStream, ctx: Context) {
    let (read, mut write) = stream.into_split();
    let mut lines = BufReader::new(read).lines();
    while let Ok(Some(line)) = lines.next_line().await {
        if line.len() > 4096 {
            break;
        }
        let mut reply = handle(&line, &ctx).to_string();
        reply.push('\n');
        if write.write_all(reply.as_bytes()).await.is_err() {
            break;
        }
    }
}

/// Client side: sends one request, returns the reply (blocking; for the CLI and tests).
///
/// # Errors
/// Connecting, writing or reading failed, or the reply is not JSON.
pub fn request(path: &Path, cmd: &str) -> anyhow::Result<Value> {
    use std::io::{BufRead as _, Write as _};
    let mut stream = std::os::unix::net::UnixStream::connect(path)
        .with_context(|| format!("connecting to {} (is the daemon running?)", path.display()))?;
    stream.set_read_timeout(Some(std::time::Duration::from_secs(5)))?;
    writeln!(stream, "{}", json!({"cmd": cmd}))?;
    let mut line = String::new();
    std::io::BufReader::new(stream).read_line(&mut line)?;
    serde_json::from_str(&line).with_context(|| format!("bad reply {line:?}"))
}
