//! The live view's front door: every Foxglove client's name for the protocol.
//!
//! The Foxglove SDK's server negotiates the WebSocket subprotocol under its current names only
//! (`foxglove.sdk.v1`, `foxglove.sdk.v1.1`), and refuses a client that offers nothing but the
//! name the protocol had before (`foxglove.websocket.v1`: Foxglove Studio's last public web
//! build, Lichtblick's earlier releases, `@foxglove/ws-protocol`'s client by default) with HTTP
//! 400, although the two names denote the same messages. So the SDK listens on an internal
//! loopback port, and the live view's address is served here: each connection's HTTP upgrade
//! request is read (bounded in size and time), the old name is offered to the SDK as
//! `foxglove.sdk.v1`, and the SDK's answer names the protocol as the client asked for it; after
//! the handshake the bytes pass through unchanged.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tokio::io::{AsyncReadExt as _, AsyncWriteExt as _};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::Semaphore;

/// The protocol's name before the Foxglove SDK renamed it.
pub(super) const LEGACY_SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// The SDK's name for the same protocol (inline schemas).
pub(super) const SDK_SUBPROTOCOL: &str = "foxglove.sdk.v1";
/// Largest HTTP head (request or response) read, bytes: a browser's upgrade request is well
/// under 2 KiB.
const MAX_HEAD: usize = 16 * 1024;
/// A handshake must complete within this.
const HANDSHAKE_TIMEOUT: Duration = Duration::from_secs(10);
/// Connections served at once (more wait in the listen queue).
const MAX_CONNECTIONS: usize = 64;

/// What [`rewrite_request`] changed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct Rewritten {
    /// The request head to send on.
    pub(super) head: Vec<u8>,
    /// The client offered the legacy name and not the SDK's: the answer must say the legacy
    /// name back.
    pub(super) legacy_only: bool,
}

/// The request head `head` (up to and including the blank line) with every offer of
/// [`LEGACY_SUBPROTOCOL`] also made as [`SDK_SUBPROTOCOL`]. Other headers pass unchanged.
pub(super) fn rewrite_request(head: &[u8]) -> Rewritten {
    let text = String::from_utf8_lossy(head);
    let mut offered_legacy = false;
    let mut offered_sdk = false;
    let mut out = String::with_capacity(text.len() + 32);
    for line in text.split_inclusive("\r\n") {
        let Some((name, value)) = line.split_once(':') else {
            out.push_str(line);
            continue;
        };
        if !name.trim().eq_ignore_ascii_case("sec-websocket-protocol") {
            out.push_str(line);
            continue;
        }
        let tokens: Vec<&str> = value.trim().split(',').map(str::trim).collect();
        offered_legacy |= tokens.contains(&LEGACY_SUBPROTOCOL);
        offered_sdk |= tokens.iter().any(|t| t.starts_with("foxglove.sdk."));
        let mapped: Vec<&str> = tokens
            .iter()
            .map(|t| {
                if *t == LEGACY_SUBPROTOCOL {
                    SDK_SUBPROTOCOL
                } else {
                    t
                }
            })
            .collect();
        out.push_str(name);
        out.push_str(": ");
        out.push_str(&mapped.join(", "));
        out.push_str("\r\n");
    }
    Rewritten {
        head: out.into_bytes(),
        legacy_only: offered_legacy && !offered_sdk,
    }
}

/// The SDK's response head with its subprotocol named [`LEGACY_SUBPROTOCOL`] (for a client
/// that offered only that name).
pub(super) fn rewrite_response(head: &[u8]) -> Vec<u8> {
    let text = String::from_utf8_lossy(head);
    let mut out = String::with_capacity(text.len() + 8);
    for line in text.split_inclusive("\r\n") {
        match line.split_once(':') {
            Some((name, value))
                if name.trim().eq_ignore_ascii_case("sec-websocket-protocol")
                    && value.trim() == SDK_SUBPROTOCOL =>
            {
                out.push_str(name);
                out.push_str(": ");
                out.push_str(LEGACY_SUBPROTOCOL);
                out.push_str("\r\n");
            }
            _ => out.push_str(line),
        }
    }
    out.into_bytes()
}

/// Serves `public` (the live view's address) in front of the SDK's server at `internal`,
/// until the task is dropped.
pub(super) async fn serve(public: TcpListener, internal: SocketAddr) {
    let places = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    loop {
        let Ok(place) = places.clone().acquire_owned().await else {
            return;
        };
        let Ok((client, _)) = public.accept().await else {
            // Out of descriptors, a reset before accept: try again shortly.
            tokio::time::sleep(Duration::from_millis(10)).await;
            continue;
        };
        tokio::spawn(async move {
            let _ = connection(client, internal).await;
            drop(place);
        });
    }
}

/// One client: the handshake rewritten, then the bytes copied both ways.
async fn connection(mut client: TcpStream, internal: SocketAddr) -> std::io::Result<()> {
    let mut server = tokio::time::timeout(HANDSHAKE_TIMEOUT, async {
        let (head, rest) = read_head(&mut client).await?;
        let request = rewrite_request(&head);
        let mut server = TcpStream::connect(internal).await?;
        server.write_all(&request.head).await?;
        server.write_all(&rest).await?;
        let (head, rest) = read_head(&mut server).await?;
        let answer = if request.legacy_only {
            rewrite_response(&head)
        } else {
            head
        };
        client.write_all(&answer).await?;
        client.write_all(&rest).await?;
        Ok::<_, std::io::Error>(server)
    })
    .await
    .map_err(|_| std::io::Error::from(std::io::ErrorKind::TimedOut))??;
    tokio::io::copy_bidirectional(&mut client, &mut server).await?;
    Ok(())
}

/// Reads an HTTP head (through the blank line) from `stream`; returns it and the bytes read
/// after it.
async fn read_head(stream: &mut TcpStream) -> std::io::Result<(Vec<u8>, Vec<u8>)> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 1024];
    loop {
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let rest = buf.split_off(end + 4);
            return Ok((buf, rest));
        }
        if buf.len() > MAX_HEAD {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "HTTP head too long",
            ));
        }
        let n = stream.read(&mut chunk).await?;
        if n == 0 {
            return Err(std::io::ErrorKind::UnexpectedEof.into());
        }
        buf.extend_from_slice(&chunk[..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REQUEST: &str = "GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n\
        Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nsec-websocket-protocol: {P}\r\n\r\n";

    fn request(protocols: &str) -> Vec<u8> {
        REQUEST.replace("{P}", protocols).into_bytes()
    }

    #[test]
    fn the_legacy_name_is_offered_as_the_sdk_name_and_answered_back() {
        let r = rewrite_request(&request(LEGACY_SUBPROTOCOL));
        assert!(r.legacy_only);
        let text = String::from_utf8(r.head).unwrap();
        assert!(
            text.contains("sec-websocket-protocol: foxglove.sdk.v1\r\n"),
            "{text}"
        );
        assert!(text.contains("Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"));
        assert!(text.ends_with("\r\n\r\n"));
        let answer =
            b"HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n";
        let back = String::from_utf8(rewrite_response(answer)).unwrap();
        assert!(
            back.contains("Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n"),
            "{back}"
        );
    }

    #[test]
    fn sdk_names_pass_unchanged_and_are_not_answered_back_as_legacy() {
        for offered in [
            "foxglove.sdk.v1",
            "foxglove.sdk.v1.1",
            "foxglove.sdk.v1.1, foxglove.websocket.v1",
        ] {
            let r = rewrite_request(&request(offered));
            assert!(!r.legacy_only, "{offered}");
        }
        let head = request("foxglove.sdk.v1.1");
        assert_eq!(rewrite_request(&head).head, head);
    }
}
