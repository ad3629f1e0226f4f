//! Lockstep's FRI receive on the emulator's cycle thread, against a real remote on loopback:
//! datagrams that are not the answer (a foreign sender, a malformed one from the remote)
//! are counted while the cycle thread waits for the answer, and a stop ends a wait for an
//! answer that never comes. Ports are chosen by the OS and read back.

mod common;

use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use common::{finish, start};
use fri::{CmdFlags, Measurement, RemoteSession, SessionConfig};
use fri_emulator::EmulatorConfig;
use fri_emulator::io::{InProcess, RunSettings};

/// Measurements after which the remote injects its extras before its answer to each.
const INJECT: std::ops::Range<u64> = 20..30;
/// Measurements after which a foreign sender sends once the answer has gone (the emulator
/// takes these in after the answer, or in its next wait; the run goes on long after).
const INJECT_AFTER: std::ops::Range<u64> = 40..45;

#[test]
fn foreign_and_malformed_datagrams_during_lockstep_are_counted_and_every_answer_is_taken() {
    let mut emu = start("lockstep-rx", &["--duration", "1"], None, false);
    let foreign = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut session = RemoteSession::new(SessionConfig {
        cmd_flags: CmdFlags::JNTPOS,
        ..SessionConfig::default()
    })
    .unwrap();
    let (mut buf, mut out) = ([0u8; 2048], [0u8; 376]);
    let (mut measurements, mut injected, mut injected_after) = (0u64, 0u64, 0u64);
    let deadline = Instant::now() + Duration::from_secs(120);
    while let Some((n, from)) = next_datagram(&mut emu, &mut buf, deadline) {
        assert_eq!(from, emu.ready.fri, "only the emulator sends here");
        let msr = Measurement::parse(&buf[..n]).expect("a measurement");
        measurements += 1;
        if INJECT.contains(&measurements) {
            // Sent before the answer, so they are in the emulator's socket ahead of it and
            // reach the cycle thread while it waits for the answer.
            foreign
                .send_to(&buf[..n], emu.ready.fri)
                .expect("foreign send");
            emu.socket
                .send_to(b"not an FRI command", emu.ready.fri)
                .expect("malformed send");
            injected += 1;
        }
        let status = session.on_measurement(&msr);
        assert!(!status.stale, "lockstep sends each measurement once");
        let len = session.answer(None, &mut out).unwrap();
        emu.socket.send_to(&out[..len], from).unwrap();
        if INJECT_AFTER.contains(&measurements) {
            foreign
                .send_to(&buf[..n], emu.ready.fri)
                .expect("foreign send");
            injected_after += 1;
        }
    }
    let report = finish(&mut emu);
    let fri = &report["fri"];
    assert_eq!((injected, injected_after), (10, 5));
    assert_eq!(
        fri["foreign_datagrams"],
        injected + injected_after,
        "{fri:#}"
    );
    assert_eq!(fri["malformed"], injected, "{fri:#}");
    assert_eq!(fri["measurements"], measurements, "{fri:#}");
    // The extras never stood in for the answer, nor delayed it into a miss.
    assert_eq!(fri["answers_on_time"], measurements, "{fri:#}");
    assert_eq!(fri["misses"], 0, "{fri:#}");
    assert_eq!(report["run"]["end"], "duration");
}

/// The next datagram to the remote's socket (length, source); `None` once the emulator has
/// exited. Panics past `deadline`.
fn next_datagram(
    emu: &mut common::Emulator,
    buf: &mut [u8],
    deadline: Instant,
) -> Option<(usize, SocketAddr)> {
    loop {
        assert!(Instant::now() < deadline, "emulator did not finish");
        match emu.socket.recv_from(buf) {
            Ok(got) => return Some(got),
            Err(_) if emu.child.try_wait().unwrap().is_some() => return None,
            Err(_) => {}
        }
    }
}

/// An emulator in this process, lockstep, every socket on loopback port 0.
fn in_process(answer_timeout_s: f64) -> (InProcess, SocketAddr) {
    let mut config = EmulatorConfig::default();
    let any: SocketAddr = (Ipv4Addr::LOCALHOST, 0).into();
    config.network.fri_bind = any;
    config.network.netft_bind = any;
    config.network.http_bind = any;
    config.network.netft_tcp_bind = any;
    config.timing.lockstep = true;
    config.timing.lockstep_answer_timeout_s = answer_timeout_s;
    let (emulator, bound) = InProcess::start(RunSettings {
        config,
        scenario: fri_emulator::Scenario::default(),
        report: None,
        quiet: true,
        remote_from_stdin: false,
    })
    .unwrap();
    (emulator, bound.fri)
}

#[test]
fn a_stop_ends_the_wait_for_an_answer_that_does_not_come() {
    // The longest answer timeout allowed: a stop that waited it out would take a minute.
    let timeout_s = 60.0;
    let (mut emulator, fri) = in_process(timeout_s);
    let remote = UdpSocket::bind("127.0.0.1:0").unwrap();
    remote
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    emulator.connect(remote.local_addr().unwrap());
    let mut buf = [0u8; 2048];
    let (n, from) = remote.recv_from(&mut buf).expect("the first measurement");
    assert_eq!(from, fri);
    assert!(Measurement::parse(&buf[..n]).is_ok());
    // Not answered: the emulator now waits for the answer.
    let asked = Instant::now();
    let report = emulator.stop().expect("it ran").expect("a report");
    let took = asked.elapsed();
    assert!(
        took < Duration::from_secs_f64(timeout_s / 2.0),
        "the stop took {took:?}"
    );
    assert_eq!(report.run.end, "signal");
    assert_eq!(report.run.cycles, 1, "no second cycle without an answer");
    assert_eq!(report.fri.counters.answers_on_time, 0);
}

/// Measurement before whose answer the remote asks for the RDT stream.
const RDT_START_AT: u64 = 5;

/// In lockstep the remote's RDT start request is taken in by the step after the answer that
/// followed it, whatever the machine's load: the stream runs when the next measurement but
/// one arrives (the cycle thread reads the Net F/T socket itself, as it reads the FRI one).
#[test]
fn an_rdt_start_sent_before_an_answer_streams_from_the_next_step() {
    let mut emu = start("lockstep-rdt", &["--duration", "0.5"], None, false);
    let rdt = UdpSocket::bind("127.0.0.1:0").unwrap();
    rdt.set_nonblocking(true).unwrap();
    let mut session = RemoteSession::new(SessionConfig::default()).unwrap();
    let (mut buf, mut out, mut record) = ([0u8; 2048], [0u8; 376], [0u8; 64]);
    let mut measurements = 0u64;
    let mut streaming_at = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    while let Some((n, from)) = next_datagram(&mut emu, &mut buf, deadline) {
        let msr = Measurement::parse(&buf[..n]).expect("a measurement");
        measurements += 1;
        // Loopback delivers before the send returns: what the emulator sent before this
        // measurement is in the socket now.
        if streaming_at.is_none() && rdt.recv_from(&mut record).is_ok() {
            streaming_at = Some(measurements);
        }
        if measurements == RDT_START_AT {
            let start = netft::RdtRequest::start_realtime(0).to_bytes();
            rdt.send_to(&start, emu.ready.netft).unwrap();
        }
        let _ = session.on_measurement(&msr);
        let len = session.answer(None, &mut out).unwrap();
        emu.socket.send_to(&out[..len], from).unwrap();
    }
    let _ = finish(&mut emu);
    let at = streaming_at.expect("the stream started");
    assert!(
        (RDT_START_AT + 1..=RDT_START_AT + 2).contains(&at),
        "first RDT record before measurement {at}"
    );
}
