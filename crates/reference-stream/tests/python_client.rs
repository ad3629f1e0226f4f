//! The Python client (tools/python/dq_reference_stream.py) and this crate agree: samples the
//! client encodes, and sends over UDP, parse here to the fields it was given. python3 is
//! required (the project's CI has it); without it these tests fail, they do not skip.

mod common;

use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::{Command, Output};
use std::time::Duration;

use reference_stream::{SAMPLE_LEN, Sample, Twist};

fn tools_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tools/python")
}

/// Runs `script` with the module importable; `args` become `sys.argv[2..]`.
fn python(script: &str, args: &[&str]) -> Output {
    let prelude = "import sys\nsys.path.insert(0, sys.argv[1])\nimport dq_reference_stream as rs\n";
    let out = Command::new("python3")
        .arg("-c")
        .arg(format!("{prelude}{script}"))
        .arg(tools_dir())
        .args(args)
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is required by this test (tools/python), and could not run: {e}")
        });
    assert!(
        out.status.success(),
        "python3 failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn hex_lines(out: &Output) -> Vec<[u8; SAMPLE_LEN]> {
    String::from_utf8(out.stdout.clone())
        .expect("utf-8")
        .lines()
        .map(|line| {
            assert_eq!(line.len(), 2 * SAMPLE_LEN, "line {line:?}");
            core::array::from_fn(|i| u8::from_str_radix(&line[2 * i..2 * i + 2], 16).unwrap())
        })
        .collect()
}

#[test]
fn python_encodes_what_rust_parses() {
    let out = python(
        r#"
print(rs.encode(0xFFFFFFFE, 1234.5678, (0.4, -0.1, 0.65), (0.5, 0.5, -0.5, 0.5),
                ((0.125, -0.0625, 0.25), (0.015, -0.03125, 0.0078125))).hex())
print(rs.encode(0, -0.0, (1e-300, -2.5, 3.0), (-1.0, 0.0, 0.0, 0.0)).hex())
print(rs.encode(4294967295, 7.25, (0.1, 0.2, 0.3), (0.0, 0.6, 0.8, 0.0),
                ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))).hex())
"#,
        &[],
    );
    let samples = hex_lines(&out);
    assert_eq!(samples.len(), 3);
    assert_eq!(samples[0], common::GOLDEN, "python's golden bytes");
    assert_eq!(Sample::parse(&samples[0]), Ok(common::golden()));

    let plain = Sample::parse(&samples[1]).expect("parses");
    assert_eq!(plain.sequence, 0);
    assert_eq!(plain.time_s.to_bits(), (-0.0f64).to_bits());
    assert_eq!(plain.translation_m, [1e-300, -2.5, 3.0]);
    assert_eq!(plain.rotation, [-1.0, 0.0, 0.0, 0.0]);
    assert_eq!(plain.twist, None);

    let last = Sample::parse(&samples[2]).expect("parses");
    assert_eq!(last.sequence, u32::MAX);
    assert_eq!(last.time_s, 7.25);
    assert_eq!(last.translation_m, [0.1, 0.2, 0.3]);
    assert_eq!(last.rotation, [0.0, 0.6, 0.8, 0.0]);
    assert_eq!(last.twist, Some(Twist::default()));
}

#[test]
fn python_decodes_what_rust_emits() {
    let mut bytes = [0u8; SAMPLE_LEN];
    common::golden().emit(&mut bytes).unwrap();
    let hex: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    let out = python(
        r#"
s = rs.decode(bytes.fromhex(sys.argv[2]))
print(s["sequence"], repr(s["time_s"]), *s["translation"], *s["rotation"], *s["twist"][0], *s["twist"][1])
"#,
        &[&hex],
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout).trim(),
        "4294967294 1234.5678 0.4 -0.1 0.65 0.5 0.5 -0.5 0.5 0.125 -0.0625 0.25 0.015 -0.03125 0.0078125"
    );
}

#[test]
fn python_stream_over_udp_parses_in_order() {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let port = socket.local_addr().unwrap().port().to_string();
    python(
        r#"
times = iter([5.0, 5.25, 5.5])
with rs.ReferenceStream(port=int(sys.argv[2]), clock=lambda: next(times),
                        first_sequence=0xFFFFFFFF) as stream:
    for i in range(3):
        twist = ((0.0, 0.0, 0.1 * i), (0.01 * i, 0.0, 0.0)) if i else None
        stream.send((0.5, 0.0, 0.4 + 0.001 * i), (1.0, 0.0, 0.0, 0.0), twist)
"#,
        &[&port],
    );
    let mut buf = [0u8; SAMPLE_LEN + 1];
    let mut got = Vec::new();
    for _ in 0..3 {
        let n = socket
            .recv(&mut buf)
            .expect("a sample from python3 within 10 s");
        got.push(Sample::parse(&buf[..n]).expect("parses"));
    }
    let sequences: Vec<u32> = got.iter().map(|s| s.sequence).collect();
    assert_eq!(sequences, [u32::MAX, 0, 1]);
    assert!(reference_stream::sequence_newer(
        got[1].sequence,
        got[0].sequence
    ));
    let times: Vec<f64> = got.iter().map(|s| s.time_s).collect();
    assert_eq!(times, [5.0, 5.25, 5.5]);
    assert_eq!(got[0].twist, None);
    assert_eq!(got[2].translation_m, [0.5, 0.0, 0.4 + 0.002]);
    assert_eq!(
        got[2].twist,
        Some(Twist {
            angular_rad_s: [0.0, 0.0, 0.2],
            linear_m_s: [0.02, 0.0, 0.0],
        })
    );
    assert!(got.iter().all(|s| s.rotation_norm_error() == 0.0));
}
