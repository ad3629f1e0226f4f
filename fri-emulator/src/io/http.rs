//! The Net F/T web server, just enough for clients: `GET /netftapi2.xml` (live
//! configuration), `GET /netftcalapi.xml`, and the setters `comm.cgi` (rate and buffer size
//! take effect; others accepted), `setting.cgi`, `config.cgi`, `moncon.cgi` (accepted,
//! ignored), all answered `302 Found` like the box. HTTP/1.0, one request per connection.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use crossbeam_channel::Sender;
use netft::NetFtConfig;

use super::net::Incoming;

/// A setting changed through the web pages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HttpChange {
    /// `comrdtrate`, Hz.
    Rate(u32),
    /// `comrdtbsiz`, records.
    BufferSize(u32),
}

/// What the web server shows; the cycle thread refreshes it.
#[derive(Debug, Clone, PartialEq)]
pub struct HttpView {
    /// The box's configuration now.
    pub config: NetFtConfig,
    /// Product name shown in `<prodname>`.
    pub product: String,
}

/// Serves until the process ends (the thread is detached).
pub fn spawn_http(
    listener: TcpListener,
    view: Arc<Mutex<HttpView>>,
    tx: Sender<Incoming>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    std::thread::Builder::new()
        .name("http".into())
        .spawn(move || {
            for stream in listener.incoming().flatten() {
                // A client that misbehaves only loses its own connection.
                let _ = serve(stream, &view, &tx);
            }
        })
}

fn serve(
    mut stream: TcpStream,
    view: &Mutex<HttpView>,
    tx: &Sender<Incoming>,
) -> std::io::Result<()> {
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    let mut buf = [0u8; 4096];
    let mut len = 0;
    while len < buf.len() {
        let n = stream.read(&mut buf[len..])?;
        if n == 0 {
            break;
        }
        len += n;
        if buf[..len].windows(4).any(|w| w == b"\r\n\r\n")
            || buf[..len].windows(2).any(|w| w == b"\n\n")
        {
            break;
        }
    }
    let text = String::from_utf8_lossy(&buf[..len]);
    let mut parts = text.lines().next().unwrap_or("").split_whitespace();
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let response = if method != "GET" {
        reply(405, "Method Not Allowed", "text/plain", "only GET\n")
    } else {
        route(path, query, view, tx)
    };
    stream.write_all(response.as_bytes())?;
    stream.flush()
}

fn reply(code: u16, reason: &str, content_type: &str, body: &str) -> String {
    format!(
        "HTTP/1.0 {code} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
}

fn redirect() -> String {
    "HTTP/1.0 302 Found\r\nLocation: /\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
        .to_string()
}

fn route(path: &str, query: &str, view: &Mutex<HttpView>, tx: &Sender<Incoming>) -> String {
    let snapshot = match view.lock() {
        Ok(v) => v.clone(),
        Err(poisoned) => poisoned.into_inner().clone(),
    };
    match path {
        "/netftapi2.xml" => reply(
            200,
            "OK",
            "text/xml",
            &snapshot.config.to_xml(&snapshot.product),
        ),
        "/netftcalapi.xml" => {
            let c = &snapshot.config.calibration;
            let body = format!(
                "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<netftCalibration>\n<calcpf>{}</calcpf>\n<calcpt>{}</calcpt>\n<scalfu>{}</scalfu>\n<scaltu>{}</scaltu>\n</netftCalibration>\n",
                c.counts_per_force,
                c.counts_per_torque,
                c.force_unit.label(),
                c.torque_unit.label()
            );
            reply(200, "OK", "text/xml", &body)
        }
        "/comm.cgi" => {
            for (key, value) in query.split('&').filter_map(|kv| kv.split_once('=')) {
                let Ok(n) = value.parse::<u32>() else {
                    continue;
                };
                let change = match key {
                    "comrdtrate" => HttpChange::Rate(n),
                    "comrdtbsiz" => HttpChange::BufferSize(n),
                    _ => continue,
                };
                let _ = tx.try_send(Incoming::Http(change));
            }
            redirect()
        }
        "/setting.cgi" | "/config.cgi" | "/moncon.cgi" => redirect(),
        _ => reply(404, "Not Found", "text/plain", "not found\n"),
    }
}
