//! The live view against a Foxglove WebSocket client, with the daemon and the emulator on
//! loopback: what is advertised, what a subscriber receives (decoded with the telemetry
//! crate's own decoders), a client that never reads, logging disabled, a port in use.

use crate::daemon_common;

use std::collections::BTreeMap;
use std::net::{SocketAddr, TcpListener};
use std::time::{Duration, Instant};

use daemon_common::foxglove_client::{Data, FoxgloveClient, addr_of, handshake, handshake_status};
use daemon_common::{LONG_PUSH, Rig, RigOptions, u, write_scenario};
use serde_json::Value;
use telemetry::cdr::CdrReader;
use telemetry::messages::{decode_controller_state, decode_event, decode_string};
use telemetry::schemas::{self, CHANNELS};

const LONG: Duration = Duration::from_secs(60);

fn rig(dir: &std::path::Path, edit: &dyn Fn(String) -> String) -> Rig {
    let scenario = write_scenario(dir, "long-push", LONG_PUSH);
    Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit,
        emulator_toml: "",
        journal: None,
    })
}

/// The live view's address once it serves (status `live.url`).
fn live_addr(rig: &Rig) -> SocketAddr {
    let s = rig.wait_for("the live view", LONG, |s| s["live"]["url"].is_string());
    addr_of(s["live"]["url"].as_str().unwrap())
}

/// `tf2_msgs/msg/TFMessage`: (parent, child, translation, rotation xyzw) of each transform.
type Tf = Vec<(String, String, [f64; 3], [f64; 4])>;

fn decode_tf(bytes: &[u8]) -> Tf {
    let mut r = CdrReader::new(bytes, "TFMessage").unwrap();
    let n = r.sequence_len("transforms", 8).unwrap();
    let mut out = Vec::new();
    for _ in 0..n {
        r.stamp("stamp").unwrap();
        let parent = r.string("frame_id").unwrap().to_owned();
        let child = r.string("child_frame_id").unwrap().to_owned();
        let mut t = [0.0; 3];
        for v in &mut t {
            *v = r.f64("translation").unwrap();
        }
        let mut q = [0.0; 4];
        for v in &mut q {
            *v = r.f64("rotation").unwrap();
        }
        out.push((parent, child, t, q));
    }
    r.finish().unwrap();
    out
}

/// `geometry_msgs/msg/WrenchStamped`: (stamp, frame, [f; tau]).
fn decode_wrench(bytes: &[u8]) -> (u64, String, [f64; 6]) {
    let mut r = CdrReader::new(bytes, "WrenchStamped").unwrap();
    let stamp = r.stamp("stamp").unwrap();
    let frame = r.string("frame_id").unwrap().to_owned();
    let mut w = [0.0; 6];
    for v in &mut w {
        *v = r.f64("wrench").unwrap();
    }
    r.finish().unwrap();
    (stamp, frame, w)
}

/// Frames received per subscription id within `timeout`, until `enough` says so.
fn collect(
    client: &mut FoxgloveClient,
    timeout: Duration,
    enough: impl Fn(&BTreeMap<u32, Vec<Data>>) -> bool,
) -> BTreeMap<u32, Vec<Data>> {
    let mut got: BTreeMap<u32, Vec<Data>> = BTreeMap::new();
    let t0 = Instant::now();
    while t0.elapsed() < timeout && !enough(&got) {
        if let Some(d) = client.next_data(Duration::from_millis(500)) {
            got.entry(d.subscription).or_default().push(d);
        }
    }
    got
}

#[test]
fn the_live_view_serves_the_log_topics_and_they_decode() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = rig(scenarios.path(), &daemon_common::no_change);
    let addr = live_addr(&rig);
    assert!(addr.ip().is_loopback() && addr.port() != 0, "{addr}");
    // Every name of the protocol, each offered alone, is accepted and answered by that name
    // (the old one too: Foxglove Studio 1.48, Lichtblick before its rename, ws-protocol's
    // client); anything else is refused at the handshake.
    for name in [
        "foxglove.sdk.v1",
        "foxglove.sdk.v1.1",
        "foxglove.websocket.v1",
    ] {
        assert_eq!(
            handshake(addr, name),
            (101, Some(name.to_owned())),
            "{name}"
        );
    }
    assert_eq!(handshake_status(addr, "foxglove.websocket.v2"), 400);
    // A client of the old name gets the channels as a current one does.
    let legacy = FoxgloveClient::connect_offering(addr, CHANNELS.len(), "foxglove.websocket.v1");
    assert_eq!(legacy.channels.len(), CHANNELS.len());
    drop(legacy);
    let mut client = FoxgloveClient::connect(addr, CHANNELS.len());
    // Every channel of the log, with the log's schema and encoding.
    for spec in &CHANNELS {
        let c = client.channel(spec.topic);
        assert_eq!(c["encoding"], "cdr", "{c}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{c}");
        assert_eq!(c["schemaName"], spec.schema_name, "{c}");
        assert_eq!(
            c["schema"],
            spec.schema_definition().as_str(),
            "{}",
            spec.topic
        );
    }
    let topics = [
        schemas::TOPIC_TF,
        schemas::TOPIC_WRENCH,
        schemas::TOPIC_CONTROLLER_STATE,
        schemas::TOPIC_EVENTS,
        schemas::TOPIC_ROBOT_DESCRIPTION,
        schemas::TOPIC_TF_STATIC,
    ];
    client.subscribe(&topics);
    // The latched description came before the subscription; an event is made now (a reload
    // of the same file: "no changes", logged as an accepted reload).
    let t_subscribed = Instant::now();
    while rig.status()["live"]["published"].as_u64().unwrap_or(0) == 0 {
        assert!(t_subscribed.elapsed() < LONG);
        std::thread::sleep(Duration::from_millis(20));
    }
    rig.reload_with(&rig.config_text);
    let got = collect(&mut client, LONG, |g| {
        (1..=6).all(|id| g.get(&id).is_some_and(|v| !v.is_empty()))
            && g.get(&3).is_some_and(|v| v.len() >= 20)
            && g.get(&1)
                .is_some_and(|v| v.iter().any(|d| decode_tf(&d.payload).len() == 9))
            && g.get(&4).is_some_and(|v| {
                v.iter().any(|d| {
                    decode_event(&d.payload).unwrap().kind
                        == telemetry::EventKind::Reload { accepted: true }
                })
            })
    });
    let of = |id: u32| got.get(&id).map(Vec::as_slice).unwrap_or(&[]);
    for (i, t) in topics.iter().enumerate() {
        assert!(
            !of(i as u32 + 1).is_empty(),
            "nothing on {t}: {:?}",
            got.keys()
        );
    }
    // /tf: the seven links, then (once command mode sets them) the reference and the desired
    // frame; unit quaternions for links. The session runs in command mode by now.
    assert!(of(1).iter().any(|d| decode_tf(&d.payload).len() == 9));
    for d in of(1) {
        let tf = decode_tf(&d.payload);
        assert!(matches!(tf.len(), 7 | 9), "{} transforms", tf.len());
        assert_eq!(tf[0].0, telemetry::robot::BASE_FRAME);
        assert_eq!(tf[6].1, telemetry::robot::LINK_NAMES[6]);
        for (_, child, t, q) in &tf[..7] {
            let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((norm - 1.0).abs() < 1e-9, "{child}: {q:?}");
            assert!(t.iter().all(|v| v.is_finite()));
        }
    }
    // The wrench: stamped with its log time, in the reference frame, finite.
    for d in of(2) {
        let (stamp, frame, w) = decode_wrench(&d.payload);
        assert_eq!(stamp, d.log_time_ns);
        assert_eq!(frame, telemetry::robot::REFERENCE_FRAME);
        assert!(w.iter().all(|v| v.is_finite()));
    }
    // The controller state at the viewing rate: every 10th cycle, in order, stamped.
    let cycles: Vec<u64> = of(3)
        .iter()
        .map(|d| {
            let rec = decode_controller_state(&d.payload).unwrap();
            assert_eq!(rec.stamp_ns, d.log_time_ns);
            rec.cycle
        })
        .collect();
    assert!(cycles.iter().all(|c| c % 10 == 0), "{cycles:?}");
    assert!(cycles.windows(2).all(|w| w[0] < w[1]), "{cycles:?}");
    // The reload's event, among those of the session going on (FRI state changes).
    let events: Vec<_> = of(4)
        .iter()
        .map(|d| decode_event(&d.payload).unwrap().kind)
        .collect();
    assert!(
        events.contains(&telemetry::EventKind::Reload { accepted: true }),
        "{events:?}"
    );
    let urdf = decode_string(&of(5)[0].payload).unwrap();
    assert!(
        urdf.contains("<robot") && urdf.contains(telemetry::robot::LINK_NAMES[6]),
        "{urdf}"
    );
    let statics = decode_tf(&of(6)[0].payload);
    assert_eq!(statics.len(), 2);
    // The handshake probe's connection closes on its own time; then this client is the one.
    let s = rig.wait_for("one live client", LONG, |s| s["live"]["clients"] == 1);
    assert_eq!(s["live"]["dropped"], 0, "{}", s["live"]);
}

#[test]
fn a_client_that_never_reads_costs_no_cycle_and_no_other_client() {
    let scenarios = tempfile::tempdir().unwrap();
    let rig = rig(scenarios.path(), &daemon_common::no_change);
    let addr = live_addr(&rig);
    // Subscribes to everything, then never reads again: its socket buffers fill, then its
    // outbox in the server.
    let mut stalled = FoxgloveClient::connect(addr, CHANNELS.len());
    let all: Vec<&str> = CHANNELS.iter().map(|c| c.topic).collect();
    stalled.subscribe(&all);
    let start = rig.status();
    let t0 = Instant::now();
    // Enough for the stalled client's buffers to be long full (megabytes of messages).
    let published = |s: &Value| u(&s["live"]["published"]);
    let filled = rig.wait_for("messages to the stalled client", LONG, |s| {
        published(s) > published(&start) + 30_000 && t0.elapsed() > Duration::from_secs(5)
    });
    // The loop and the status went on; a second client still gets fresh messages.
    let mut fresh = FoxgloveClient::connect(addr, CHANNELS.len());
    fresh.subscribe(&[schemas::TOPIC_CONTROLLER_STATE]);
    let got = collect(&mut fresh, LONG, |g| {
        g.get(&1).is_some_and(|v| v.len() >= 20)
    });
    let states = got.get(&1).expect("the fresh client receives");
    let first = decode_controller_state(&states[0].payload).unwrap();
    let last = decode_controller_state(&states[states.len() - 1].payload).unwrap();
    assert!(last.cycle > first.cycle && first.cycle >= u(&filled["cycles"]) / 2);
    let end = rig.wait_for("more cycles", LONG, |s| {
        u(&s["cycles"]) > u(&filled["cycles"])
    });
    assert!(u(&end["cycles"]) > u(&start["cycles"]));
    assert_eq!(end["live"]["clients"], 2, "{}", end["live"]);
    // Drops are counted where the daemon sees them (the queue to the live thread); the
    // stalled client's own losses are its outbox's, in the SDK.
    assert!(end["live"]["dropped"].is_u64(), "{}", end["live"]);
    drop(stalled);
}

#[test]
fn with_logging_disabled_the_live_view_still_serves() {
    let scenarios = tempfile::tempdir().unwrap();
    let no_log = |t: String| {
        t.replace(
            "\nenabled = true\n# A new file",
            "\nenabled = false\n# A new file",
        )
    };
    let rig = rig(scenarios.path(), &no_log);
    assert!(rig.config_text.contains("enabled = false\n# A new file"));
    let mut client = FoxgloveClient::connect(live_addr(&rig), CHANNELS.len());
    client.subscribe(&[
        schemas::TOPIC_CONTROLLER_STATE,
        schemas::TOPIC_ROBOT_DESCRIPTION,
    ]);
    let got = collect(&mut client, LONG, |g| {
        g.contains_key(&1) && g.contains_key(&2)
    });
    decode_controller_state(&got[&1][0].payload).unwrap();
    assert!(
        decode_string(&got[&2][0].payload)
            .unwrap()
            .contains("<robot")
    );
    let s = rig.status();
    assert_eq!(s["log_files"], Value::Array(Vec::new()), "{s}");
    assert!(!rig.dir.path().join("logs").exists());
}

#[test]
fn a_port_in_use_leaves_the_daemon_running_without_the_live_view() {
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let at = taken.local_addr().unwrap();
    let scenarios = tempfile::tempdir().unwrap();
    let edit =
        move |t: String| t.replace("\nbind = \"127.0.0.1:0\"", &format!("\nbind = \"{at}\""));
    let rig = rig(scenarios.path(), &edit);
    let s = rig.wait_for("cycles", LONG, |s| u(&s["cycles"]) > 100);
    let live = &s["live"];
    assert_eq!(live["url"], Value::Null, "{live}");
    assert!(
        live["error"]
            .as_str()
            .is_some_and(|e| e.contains(&at.to_string())),
        "{live}"
    );
    drop(taken);
}
