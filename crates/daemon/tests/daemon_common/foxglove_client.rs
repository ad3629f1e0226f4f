//! A small Foxglove WebSocket client for the live view's tests (daemon and demo): connects
//! with the `foxglove.sdk.v1` subprotocol (the Foxglove SDK's name for what was
//! `foxglove.websocket.v1`: the same messages; the live view accepts both), reads
//! `serverInfo` and the advertised
//! channels, subscribes, and splits the binary `messageData` frames; the payloads are decoded
//! by the tests with the telemetry crate's own decoders. Every read is bounded in time.
#![allow(dead_code, unreachable_pub)]

use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest as _;
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

pub const SUBPROTOCOL: &str = "foxglove.sdk.v1";

/// The HTTP status of a WebSocket handshake offering only `subprotocol` (101: accepted).
pub fn handshake_status(addr: SocketAddr, subprotocol: &str) -> u16 {
    handshake(addr, subprotocol).0
}

/// The HTTP status of a WebSocket handshake offering only `subprotocol`, and the subprotocol
/// the server's answer names.
pub fn handshake(addr: SocketAddr, subprotocol: &str) -> (u16, Option<String>) {
    let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).expect("connect");
    stream
        .set_read_timeout(Some(Duration::from_secs(5)))
        .unwrap();
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request.headers_mut().insert(
        "Sec-WebSocket-Protocol",
        HeaderValue::from_str(subprotocol).unwrap(),
    );
    let named = |h: &tungstenite::http::HeaderMap| {
        h.get("Sec-WebSocket-Protocol")
            .and_then(|v| v.to_str().ok())
            .map(str::to_owned)
    };
    match tungstenite::client(request, stream) {
        Ok((_, response)) => (response.status().as_u16(), named(response.headers())),
        Err(tungstenite::HandshakeError::Failure(tungstenite::Error::Http(r))) => {
            (r.status().as_u16(), named(r.headers()))
        }
        Err(e) => panic!("handshake: {e}"),
    }
}

/// One `messageData` frame: subscription id, log time (ns since the epoch), the payload.
#[derive(Debug, Clone)]
pub struct Data {
    pub subscription: u32,
    pub log_time_ns: u64,
    pub payload: Vec<u8>,
}

pub struct FoxgloveClient {
    pub ws: WebSocket<TcpStream>,
    pub server_info: Value,
    /// The advertised channels (`id`, `topic`, `encoding`, `schemaName`, `schema`,
    /// `schemaEncoding`).
    pub channels: Vec<Value>,
}

/// The address in a `ws://IP:PORT` URL.
pub fn addr_of(url: &str) -> SocketAddr {
    url.trim_start_matches("ws://")
        .parse()
        .expect("ws://IP:PORT")
}

impl FoxgloveClient {
    /// Connects, checks the subprotocol, reads `serverInfo` and the advertisements until
    /// `expect_channels` channels are known (at most 20 s).
    pub fn connect(addr: SocketAddr, expect_channels: usize) -> Self {
        Self::connect_offering(addr, expect_channels, SUBPROTOCOL)
    }

    /// [`Self::connect`] offering only `subprotocol`.
    pub fn connect_offering(addr: SocketAddr, expect_channels: usize, subprotocol: &str) -> Self {
        let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(5)).expect("connect");
        stream
            .set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        stream
            .set_write_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut request = format!("ws://{addr}").into_client_request().unwrap();
        request.headers_mut().insert(
            "Sec-WebSocket-Protocol",
            HeaderValue::from_str(subprotocol).unwrap(),
        );
        let (ws, response) = tungstenite::client(request, stream).expect("websocket handshake");
        assert_eq!(
            response
                .headers()
                .get("Sec-WebSocket-Protocol")
                .and_then(|v| v.to_str().ok()),
            Some(subprotocol)
        );
        let mut client = Self {
            ws,
            server_info: Value::Null,
            channels: Vec::new(),
        };
        let t0 = Instant::now();
        while client.server_info.is_null() || client.channels.len() < expect_channels {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "no serverInfo and {expect_channels} channels in 20 s: {} {:?}",
                client.server_info,
                client.channels
            );
            if let Some(Message::Text(text)) = client.read_one() {
                client.take_text(&text);
            }
        }
        client
    }

    fn take_text(&mut self, text: &str) {
        let v: Value = serde_json::from_str(text).expect("JSON text message");
        match v["op"].as_str() {
            Some("serverInfo") => self.server_info = v,
            Some("advertise") => {
                self.channels
                    .extend(v["channels"].as_array().cloned().unwrap_or_default());
            }
            _ => {}
        }
    }

    /// One message, or `None` after the read timeout (200 ms) or a read interrupted by a
    /// signal (another test in this process handles signals; the partial frame stays
    /// buffered for the next read).
    fn read_one(&mut self) -> Option<Message> {
        match self.ws.read() {
            Ok(m) => Some(m),
            Err(tungstenite::Error::Io(e))
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) =>
            {
                None
            }
            Err(e) => panic!("websocket read: {e}"),
        }
    }

    /// The advertised channel of `topic`.
    pub fn channel(&self, topic: &str) -> &Value {
        self.channels
            .iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {:?}", self.channels))
    }

    /// Subscribes to each topic with subscription id = its index + 1.
    pub fn subscribe(&mut self, topics: &[&str]) {
        let subscriptions: Vec<Value> = topics
            .iter()
            .enumerate()
            .map(|(i, t)| json!({"id": i + 1, "channelId": self.channel(t)["id"]}))
            .collect();
        let text = json!({"op": "subscribe", "subscriptions": subscriptions}).to_string();
        self.ws.send(Message::Text(text.into())).expect("subscribe");
    }

    /// The next `messageData` frame within `timeout` (text messages in between are taken in).
    pub fn next_data(&mut self, timeout: Duration) -> Option<Data> {
        let t0 = Instant::now();
        while t0.elapsed() < timeout {
            match self.read_one() {
                Some(Message::Binary(b)) if b.first() == Some(&1) && b.len() >= 13 => {
                    return Some(Data {
                        subscription: u32::from_le_bytes(b[1..5].try_into().unwrap()),
                        log_time_ns: u64::from_le_bytes(b[5..13].try_into().unwrap()),
                        payload: b[13..].to_vec(),
                    });
                }
                Some(Message::Text(text)) => self.take_text(&text),
                _ => {}
            }
        }
        None
    }
}
