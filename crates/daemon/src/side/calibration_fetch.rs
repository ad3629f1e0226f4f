//! Reading the box's calibration page (`netftapi2.xml`, HTTP/1.0) with hard bounds: at most
//! [`MAX_CALIBRATION_BYTES`] of response are ever held (a real page is a few kB; a 400 MB one
//! once grew the daemon by its size), and the whole read (connect, request, response) ends
//! within [`CALIBRATION_DEADLINE`] (a page that dribbles a byte a second once kept the daemon
//! waiting forever: every single read was within its timeout). Either is an error naming the
//! address, the bound and what was seen; the caller retries as for a box that boots late.

use std::io::{Read as _, Write as _};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use anyhow::Context as _;

/// Largest HTTP response (head and body) read from the box, bytes.
pub const MAX_CALIBRATION_BYTES: usize = 64 * 1024;
/// Longest time for the whole read (connect, request, response).
pub const CALIBRATION_DEADLINE: Duration = Duration::from_secs(5);
/// Longest connect (within the deadline): a box that does not answer is retried sooner.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(2);

/// Reads `netftapi2.xml` from the box (HTTP/1.0 GET) within [`CALIBRATION_DEADLINE`] and
/// [`MAX_CALIBRATION_BYTES`]. A document without
/// `cfgmr` or `comrdtrate` is accepted with `fallback`'s values and a warning naming the
/// missing tag.
///
/// # Errors
/// Connection, HTTP status or XML problems, naming the address.
pub fn fetch_calibration(
    http: SocketAddr,
    fallback: &netft::XmlFallback,
) -> anyhow::Result<netft::Calibration> {
    fetch_calibration_within(http, fallback, CALIBRATION_DEADLINE, MAX_CALIBRATION_BYTES)
}

/// [`fetch_calibration`] with the bounds given: the whole read within `within`, at most
/// `max_bytes` of response.
///
/// # Errors
/// As [`fetch_calibration`].
pub(crate) fn fetch_calibration_within(
    http: SocketAddr,
    fallback: &netft::XmlFallback,
    within: Duration,
    max_bytes: usize,
) -> anyhow::Result<netft::Calibration> {
    let response = read_page(http, within, max_bytes)?;
    let response = String::from_utf8(response).map_err(|e| {
        anyhow::anyhow!(
            "netftapi2.xml from {http} is not UTF-8 (byte {})",
            e.utf8_error().valid_up_to()
        )
    })?;
    let (head, body) = response
        .split_once("\r\n\r\n")
        .with_context(|| format!("malformed HTTP response from {http}"))?;
    if !head.lines().next().is_some_and(|l| l.contains(" 200 ")) {
        anyhow::bail!(
            "{http}/netftapi2.xml: {}",
            head.lines().next().unwrap_or("")
        );
    }
    let (config, defaulted) = netft::NetFtConfig::from_xml_with_fallback(body, fallback)
        .with_context(|| format!("parsing netftapi2.xml from {http}"))?;
    for field in defaulted.tags() {
        match field {
            "cfgmr" => tracing::warn!(
                field,
                "{http}/netftapi2.xml has no <cfgmr>: taking the Mini45 SI-145-5's rated ranges \
                 {:?} (N, N·m) for the over-range check",
                fallback.rated_range_si
            ),
            _ => tracing::warn!(
                field,
                "{http}/netftapi2.xml has no <{field}>: taking sensor.rdt_rate_hz = {} Hz",
                fallback.rdt_rate
            ),
        }
    }
    Ok(config.calibration)
}

/// The raw HTTP response: at most `max_bytes`, all of it within `within`.
fn read_page(http: SocketAddr, within: Duration, max_bytes: usize) -> anyhow::Result<Vec<u8>> {
    let end = Instant::now() + within;
    let left = || {
        end.checked_duration_since(Instant::now())
            .filter(|d| !d.is_zero())
    };
    let late = |got: usize| {
        anyhow::anyhow!(
            "netftapi2.xml from {http} did not arrive within {} s ({got} bytes so far)",
            within.as_secs_f64()
        )
    };
    let connect = left().ok_or_else(|| late(0))?.min(CONNECT_TIMEOUT);
    let mut stream = TcpStream::connect_timeout(&http, connect).with_context(|| {
        format!("connecting to the Net F/T web server {http} (network.sensor_http)")
    })?;
    stream.set_write_timeout(Some(left().ok_or_else(|| late(0))?))?;
    let request = format!("GET /netftapi2.xml HTTP/1.0\r\nHost: {http}\r\n\r\n");
    match stream.write_all(request.as_bytes()) {
        Ok(()) => {}
        Err(e) if timed_out(&e) => return Err(late(0)),
        Err(e) => return Err(e).with_context(|| format!("sending the request to {http}")),
    }
    let mut response = Vec::with_capacity(8 * 1024);
    let mut chunk = [0u8; 4096];
    loop {
        let Some(wait) = left() else {
            return Err(late(response.len()));
        };
        // Each read waits at most for what is left of the whole read's time.
        stream.set_read_timeout(Some(wait))?;
        match stream.read(&mut chunk) {
            Ok(0) => return Ok(response),
            Ok(n) if response.len() + n > max_bytes => anyhow::bail!(
                "netftapi2.xml from {http} is larger than {max_bytes} bytes (network.sensor_http; \
                 a real one is a few kB): stopped reading at {} bytes",
                response.len() + n
            ),
            Ok(n) => response.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) if timed_out(&e) => return Err(late(response.len())),
            Err(e) => return Err(e).with_context(|| format!("reading netftapi2.xml from {http}")),
        }
    }
}

/// A socket timeout (`WouldBlock` on Linux, `TimedOut` elsewhere).
fn timed_out(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;
    use std::sync::{Arc, Mutex};

    /// What pyNetFT's public fake sensor serves: counts per unit and units only.
    const REDUCED: &str = "<?xml version=\"1.0\"?><netft><prodname>ATI Net F/T</prodname>\
<cfgcpf>1000000</cfgcpf><cfgcpt>1000000</cfgcpt><scfgfu>N</scfgfu><scfgtu>N-m</scfgtu></netft>";

    /// Serves one connection: reads the request head, checks it, then hands the stream to
    /// `respond`.
    fn serving(
        respond: impl FnOnce(TcpStream) + Send + 'static,
    ) -> (SocketAddr, std::thread::JoinHandle<()>) {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let server = std::thread::spawn(move || {
            let (mut stream, _) = listener.accept().unwrap();
            stream
                .set_read_timeout(Some(Duration::from_secs(5)))
                .unwrap();
            let mut request = [0u8; 1024];
            let mut len = 0;
            // Bounded: the request head ends within 1 kB.
            while len < request.len() && !request[..len].windows(4).any(|w| w == b"\r\n\r\n") {
                match stream.read(&mut request[len..]) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => len += n,
                }
            }
            assert!(
                request.starts_with(b"GET /netftapi2.xml "),
                "{:?}",
                &request[..len]
            );
            respond(stream);
        });
        (addr, server)
    }

    /// Serves `body` to one connection, as an HTTP/1.1 box with Content-Length would.
    fn one_page_server(body: &'static str) -> (SocketAddr, std::thread::JoinHandle<()>) {
        serving(move |mut stream| {
            write!(
                stream,
                "HTTP/1.1 200 OK\r\nContent-Type: application/xml\r\nContent-Length: {}\r\n\
                 Connection: close\r\n\r\n{body}",
                body.len()
            )
            .unwrap();
        })
    }

    /// Collects the warnings' `field` values and messages (a minimal subscriber: the
    /// daemon's own sets up stderr or the journal).
    #[derive(Default)]
    struct Warnings(Arc<Mutex<Vec<(String, String)>>>);

    struct Visit<'a>(&'a mut (String, String));

    impl tracing::field::Visit for Visit<'_> {
        fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
            if field.name() == "field" {
                self.0.0 = value.to_owned();
            }
        }
        fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
            match field.name() {
                "message" => self.0.1 = format!("{value:?}"),
                "field" => self.0.0 = format!("{value:?}"),
                _ => {}
            }
        }
    }

    impl tracing::Subscriber for Warnings {
        fn enabled(&self, metadata: &tracing::Metadata<'_>) -> bool {
            *metadata.level() == tracing::Level::WARN
        }
        fn new_span(&self, _: &tracing::span::Attributes<'_>) -> tracing::span::Id {
            tracing::span::Id::from_u64(1)
        }
        fn record(&self, _: &tracing::span::Id, _: &tracing::span::Record<'_>) {}
        fn record_follows_from(&self, _: &tracing::span::Id, _: &tracing::span::Id) {}
        fn event(&self, event: &tracing::Event<'_>) {
            let mut seen = (String::new(), String::new());
            event.record(&mut Visit(&mut seen));
            if let Ok(mut all) = self.0.lock() {
                all.push(seen);
            }
        }
        fn enter(&self, _: &tracing::span::Id) {}
        fn exit(&self, _: &tracing::span::Id) {}
    }

    #[test]
    fn a_box_without_cfgmr_and_comrdtrate_is_accepted_with_a_warning_for_each() {
        let (addr, server) = one_page_server(REDUCED);
        let warnings = Warnings::default();
        let seen = warnings.0.clone();
        let fallback = netft::XmlFallback {
            rated_range_si: netft::Calibration::mini45_si_145_5().rated_range,
            rdt_rate: 1000,
        };
        let calibration =
            tracing::subscriber::with_default(warnings, || fetch_calibration(addr, &fallback))
                .expect("accepted");
        server.join().unwrap();
        assert_eq!(calibration, netft::Calibration::mini45_si_145_5());
        let seen = seen.lock().unwrap().clone();
        assert_eq!(seen.len(), 2, "{seen:?}");
        assert_eq!(seen[0].0, "cfgmr");
        assert!(
            seen[0].1.contains("no <cfgmr>") && seen[0].1.contains("145.0"),
            "{seen:?}"
        );
        assert_eq!(seen[1].0, "comrdtrate");
        assert!(
            seen[1].1.contains("no <comrdtrate>") && seen[1].1.contains("1000 Hz"),
            "{seen:?}"
        );
    }

    #[test]
    fn a_full_document_gives_no_warning_and_a_bad_one_is_still_refused() {
        let full = "<netft><cfgcpf>1000</cfgcpf><cfgcpt>2000</cfgcpt><scfgfu>N</scfgfu>\
<scfgtu>Nm</scfgtu><cfgmr>290;290;580;10;10;10</cfgmr><comrdtrate>500</comrdtrate></netft>";
        let (addr, server) = one_page_server(full);
        let warnings = Warnings::default();
        let seen = warnings.0.clone();
        let fallback = netft::XmlFallback::mini45_si_145_5();
        let calibration =
            tracing::subscriber::with_default(warnings, || fetch_calibration(addr, &fallback))
                .expect("valid");
        server.join().unwrap();
        assert_eq!(calibration.counts_per_torque, 2000.0);
        assert_eq!(calibration.rated_range[2], 580.0);
        assert!(seen.lock().unwrap().is_empty());

        let (addr, server) = one_page_server("<netft><cfgcpf>1000</cfgcpf></netft>");
        let error = fetch_calibration(addr, &fallback).expect_err("no cfgcpt");
        server.join().unwrap();
        assert!(
            format!("{error:#}").contains("missing <cfgcpt>"),
            "{error:#}"
        );
    }

    /// A page that never ends (the 400 MB one): refused once the response passes the bound,
    /// long before the deadline; the server sees its writes fail once the reader has gone.
    #[test]
    fn an_endless_page_is_refused_at_the_size_bound() {
        let (addr, server) = serving(|mut stream| {
            let _ = stream.write_all(b"HTTP/1.0 200 OK\r\n\r\n<netft>");
            let chunk = [b'a'; 16 * 1024];
            let mut sent = 0usize;
            // Bounded: 400 MB, or until the reader has gone.
            while sent < 400 << 20 && stream.write_all(&chunk).is_ok() {
                sent += chunk.len();
            }
        });
        let t0 = Instant::now();
        let error =
            fetch_calibration(addr, &netft::XmlFallback::mini45_si_145_5()).expect_err("refused");
        let took = t0.elapsed();
        server.join().unwrap();
        let text = format!("{error:#}");
        assert!(
            text.contains(&format!(
                "netftapi2.xml from {addr} is larger than 65536 bytes"
            )),
            "{text}"
        );
        assert!(took < CALIBRATION_DEADLINE, "{took:?}");
    }

    /// A page that dribbles a byte every 200 ms: refused at the total deadline (here 1 s),
    /// with the bytes that did arrive, although no single read ever waited long.
    #[test]
    fn a_dribbling_page_is_refused_at_the_deadline() {
        let (addr, server) = serving(|mut stream| {
            let _ = stream.write_all(b"HTTP/1.0 200 OK\r\n\r\n");
            // Bounded: 100 bytes (20 s), or until the reader has gone.
            for _ in 0..100 {
                std::thread::sleep(Duration::from_millis(200));
                if stream.write_all(b"<").is_err() {
                    break;
                }
            }
        });
        let within = Duration::from_secs(1);
        let t0 = Instant::now();
        let error = fetch_calibration_within(
            addr,
            &netft::XmlFallback::mini45_si_145_5(),
            within,
            MAX_CALIBRATION_BYTES,
        )
        .expect_err("refused");
        let took = t0.elapsed();
        let text = format!("{error:#}");
        assert!(
            text.contains(&format!(
                "netftapi2.xml from {addr} did not arrive within 1 s ("
            )) && text.contains(" bytes so far)"),
            "{text}"
        );
        // The head (19 bytes) arrived at once; the count says what came.
        let so_far: usize = text
            .rsplit_once('(')
            .and_then(|(_, t)| t.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap();
        assert!(so_far >= 19, "{text}");
        assert!(took >= within && took < 3 * within, "{took:?}");
        drop(error);
        server.join().unwrap();
    }
}
