//! Shipped scenarios run, and the Net F/T side shows tool gravity, saturation and dropout.

mod common;

use std::net::UdpSocket;
use std::path::Path;
use std::time::Duration;

use common::{finish, serve, start, temp_path};
use netft::{RdtDatagram, RdtRecord, RdtRequest};

/// Starts an RDT stream from a fresh socket and collects records until the emulator ends.
fn collect_records(netft: std::net::SocketAddr) -> std::thread::JoinHandle<Vec<RdtRecord>> {
    let rdt = UdpSocket::bind("127.0.0.1:0").unwrap();
    rdt.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    rdt.send_to(&RdtRequest::start_realtime(0).to_bytes(), netft)
        .unwrap();
    std::thread::spawn(move || {
        let mut buf = [0u8; 1500];
        let mut records = Vec::new();
        let mut idle = 0;
        while idle < 10 {
            match rdt.recv_from(&mut buf) {
                Ok((n, _)) => {
                    idle = 0;
                    if let Ok(d) = RdtDatagram::new_checked(&buf[..n]) {
                        records.extend(d.records());
                    }
                }
                Err(_) => idle += 1,
            }
        }
        records
    })
}

#[test]
fn every_shipped_scenario_runs_in_lockstep() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/scenarios");
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 9);
    for path in names {
        let text = std::fs::read_to_string(&path).unwrap();
        let mut emu = start("scenario", &["--duration", "1.5"], Some(&text), false);
        let seen = serve(&mut emu, |_, e| *e);
        let report = finish(&mut emu);
        assert!(seen.measurements > 100, "{}: {seen:?}", path.display());
        assert_eq!(report["run"]["end"], "duration", "{}", path.display());
        let name = path.file_stem().unwrap().to_str().unwrap();
        assert_eq!(
            report["run"]["scenario"], name,
            "scenario name matches its file"
        );
    }
}

#[test]
fn tool_gravity_saturation_window_and_dropout_on_the_wire() {
    let config = temp_path("sensor", "toml");
    std::fs::write(
        &config,
        "[sensor]\ntool_mass_kg = 0.5\ntool_com_m = [0.0, 0.0, 0.05]\nrdt_rate_hz = 1000\n",
    )
    .unwrap();
    let scenario = "[faults]\nsaturation = [0.5, 0.7]\nsensor_dropout = [1.0, 1.2]\n";
    let mut emu = start(
        "sensor",
        &["--duration", "2", "--config", config.to_str().unwrap()],
        Some(scenario),
        false,
    );
    let reader = collect_records(emu.ready.netft);
    let _ = serve(&mut emu, |_, e| *e);
    let report = finish(&mut emu);
    let records = reader.join().unwrap();
    let time = |r: &RdtRecord| f64::from(r.ft_sequence) / 7000.0;
    for r in &records {
        let t = time(r);
        let saturated = r.status.is_saturated();
        assert_eq!(
            saturated,
            (0.5..0.7).contains(&t),
            "saturation only in its window, t = {t}"
        );
        assert!(
            !(1.0..1.2).contains(&t),
            "no record inside the dropout, t = {t}"
        );
        if !saturated {
            let f: Vec<f64> = r.counts[..3].iter().map(|c| f64::from(*c) / 1e6).collect();
            let weight = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            assert!(
                (weight - 0.5 * 9.81).abs() < 0.3,
                "the tool's weight: {weight} N at t = {t}"
            );
        }
    }
    // The box counts on through the dropout: about 200 sequence numbers are skipped across
    // it. Lockstep sends the records as fast as it runs, so this test's socket may also
    // overflow while the reader waits for a CPU (as when the other test of this file runs
    // beside it): any other gap is datagrams dropped here, never one sent out of order, and
    // across every gap the force/torque sample count goes on by 7000/1000 per record.
    assert!(records.windows(2).all(|w| {
        let later = w[1].rdt_sequence.wrapping_sub(w[0].rdt_sequence);
        (1..1000).contains(&later) && w[1].ft_sequence.wrapping_sub(w[0].ft_sequence) == 7 * later
    }));
    let across = records
        .windows(2)
        .find(|w| time(&w[0]) < 1.0 && time(&w[1]) >= 1.0)
        .expect("records before and after the dropout");
    let skipped = across[1].rdt_sequence - across[0].rdt_sequence;
    assert!(
        skipped >= 195 && time(&across[1]) >= 1.2,
        "{skipped} records skipped across the dropout, up to t = {}",
        time(&across[1])
    );
    let produced = report["netft"]["records"].as_u64().unwrap();
    assert!(
        records.len() as u64 * 2 > produced,
        "{} of {produced} records received",
        records.len()
    );
    assert!(report["netft"]["saturated_records"].as_u64().unwrap() >= 190);
    assert!(report["netft"]["dropout_records"].as_u64().unwrap() >= 190);
}
