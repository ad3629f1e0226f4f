//! Write a session, read it back with the mcap crate and with our reader.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use common::ros2msg::{Schema, Value};
use telemetry::{
    CycleRecord, Event, EventKind, LogItem, LogOptions, SessionLogWriter, read_all, robot, schemas,
};

const PERIOD_NS: u64 = 1_000_000;

fn start() -> SystemTime {
    UNIX_EPOCH + Duration::from_secs(common::START_S)
}

fn event(rec: &CycleRecord, kind: EventKind) -> Event {
    Event {
        stamp_ns: rec.stamp_ns,
        cycle: rec.cycle,
        kind,
    }
}

/// Facts the config does not hold (what the daemon logs as the `session` metadata record).
fn session_info() -> std::collections::BTreeMap<String, String> {
    std::collections::BTreeMap::from([
        ("krl".to_owned(), "auto".to_owned()),
        (
            "calibration.counts_per_force".to_owned(),
            "1000000".to_owned(),
        ),
    ])
}

/// Writes `n` cycles with a few events and one config change; returns the files and events.
fn write_session(dir: &Path, n: u64, options: LogOptions) -> (Vec<PathBuf>, Vec<Event>) {
    let urdf = common::urdf();
    let mut w = SessionLogWriter::create_at(dir, common::CONFIG, &urdf, options, start()).unwrap();
    w.set_session_info(session_info()).unwrap();
    let mut events = Vec::new();
    for i in 0..n {
        let rec = common::cycle(i, PERIOD_NS);
        w.write_cycle(&rec).unwrap();
        let kind = match i {
            10 => Some(EventKind::FriStateChanged { from: 1, to: 2 }),
            20 => Some(EventKind::FriQualityChanged { from: 3, to: 2 }),
            500 => Some(EventKind::Tare {
                bias: [0.1, -0.2, 0.3, 0.01, -0.02, 0.03],
            }),
            1500 => Some(EventKind::Fault { flags: 0x0005 }),
            1600 => Some(EventKind::FaultCleared { flags: 0x0005 }),
            1700 => Some(EventKind::Reload { accepted: true }),
            _ => None,
        };
        if let Some(kind) = kind {
            let ev = event(&rec, kind);
            w.write_event(&ev).unwrap();
            events.push(ev);
        }
        if i == 1700 {
            w.config_changed(&common::CONFIG.replace("2.5", "3.0"))
                .unwrap();
        }
    }
    (w.finish().unwrap(), events)
}

/// Decodes every message of a file against the schema text registered in it; returns the
/// decoded values per topic.
fn decode_all_channels(path: &Path) -> BTreeMap<String, Vec<(u64, Value)>> {
    let bytes = std::fs::read(path).unwrap();
    let mut parsed: BTreeMap<u16, Schema> = BTreeMap::new();
    let mut out: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
    for msg in mcap::MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let schema = msg
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "ros2msg");
        assert_eq!(msg.channel.message_encoding, "cdr");
        assert_eq!(msg.log_time, msg.publish_time);
        let decoder = parsed.entry(schema.id).or_insert_with(|| {
            Schema::parse(&schema.name, std::str::from_utf8(&schema.data).unwrap())
        });
        out.entry(msg.channel.topic.clone())
            .or_default()
            .push((msg.log_time, decoder.decode(&msg.data)));
    }
    out
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().iter().map(Value::as_f64).collect()
}

#[test]
fn every_cycle_and_channel_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let n = 3000;
    // Viewing channels at full rate here so each can be checked against its cycle.
    let options = LogOptions {
        view_decimation: 1,
        ..LogOptions::default()
    };
    let (files, events) = write_session(dir.path(), n, options);
    assert_eq!(files.len(), 1);
    assert_eq!(
        files[0].file_name().unwrap().to_str().unwrap(),
        "dq-admittance-20260102T030405Z.mcap"
    );

    // Our reader: bit-exact cycles, events, configs, the flight recorder.
    let (items, report) = read_all(&files[0]).unwrap();
    assert!(report.complete, "{report:?}");
    assert_eq!(report.readable_bytes, report.file_bytes);
    assert_eq!(report.cycles, n);
    let cycles: Vec<CycleRecord> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::Cycle(c) => Some(*c),
            _ => None,
        })
        .collect();
    let expected: Vec<CycleRecord> = (0..n).map(|i| common::cycle(i, PERIOD_NS)).collect();
    // KUKA's torque figures are not controller inputs: they travel on the viewing channels
    // (checked below), not in the per-cycle state.
    let logged = |full: &CycleRecord| {
        let mut r = *full;
        r.fri.msr_jnt_trq = [0.0; 7];
        r.fri.est_ext_jnt_trq = [0.0; 7];
        r.fri.est_ext_tcp_ft = [0.0; 6];
        r
    };
    assert_eq!(cycles.len(), expected.len());
    for (got, full) in cycles.iter().zip(&expected) {
        let want = &logged(full);
        // PartialEq on f64 would accept -0.0 == 0.0; compare the bits through Debug of the
        // bytes instead by re-encoding both.
        let (mut a, mut b) = (Vec::new(), Vec::new());
        telemetry::messages::controller_state(&mut a, got);
        telemetry::messages::controller_state(&mut b, want);
        assert_eq!(a, b, "cycle {}", want.cycle);
        assert_eq!(got, want);
    }
    let read_events: Vec<Event> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::Event(e) => Some(*e),
            _ => None,
        })
        .collect();
    assert_eq!(read_events, events);
    let configs: Vec<&str> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::Config(c) => Some(c.toml.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(
        configs,
        [
            common::CONFIG.to_owned(),
            common::CONFIG.replace("2.5", "3.0")
        ]
    );
    let dumps: Vec<_> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::FlightRecorder(d) => Some(d),
            _ => None,
        })
        .collect();
    assert_eq!(dumps.len(), 1);
    assert_eq!((dumps[0].fault_cycle, dumps[0].fault_flags), (1500, 5));
    assert_eq!(dumps[0].cycles.len(), 1000);
    assert_eq!(dumps[0].cycles.last().unwrap(), &logged(&expected[1500]));
    assert_eq!(dumps[0].cycles[0], logged(&expected[501]));

    // The mcap crate with the summary, and every message against its schema text.
    let topics = decode_all_channels(&files[0]);
    let count = |t: &str| topics.get(t).map_or(0, Vec::len);
    for t in [
        schemas::TOPIC_CONTROLLER_STATE,
        schemas::TOPIC_JOINT_STATES,
        schemas::TOPIC_JOINT_COMMAND,
        schemas::TOPIC_WRENCH,
        schemas::TOPIC_KUKA_EXTERNAL_TORQUE,
        schemas::TOPIC_KUKA_EXTERNAL_WRENCH,
        schemas::TOPIC_POSE_MEASURED,
        schemas::TOPIC_POSE_REFERENCE,
        schemas::TOPIC_POSE_DESIRED,
    ] {
        assert_eq!(count(t), n as usize, "{t}");
    }
    assert_eq!(count(schemas::TOPIC_TF), (n / 10) as usize);
    assert_eq!(count(schemas::TOPIC_TF_STATIC), 1);
    assert_eq!(count(schemas::TOPIC_ROBOT_DESCRIPTION), 1);
    assert_eq!(count(schemas::TOPIC_CONFIG), 2);
    assert_eq!(count(schemas::TOPIC_EVENTS), events.len());
    assert_eq!(count(schemas::TOPIC_ROSOUT), events.len() + 1); // + the config notice
    assert_eq!(count(schemas::TOPIC_FLIGHT_RECORDER), 1);

    // Field-by-field checks on the viewing channels.
    let js = &topics[schemas::TOPIC_JOINT_STATES][1234].1;
    let names: Vec<&str> = js
        .field("name")
        .as_array()
        .iter()
        .map(Value::as_str)
        .collect();
    assert_eq!(names, robot::JOINT_NAMES);
    assert_eq!(
        floats(js.field("position")),
        expected[1234].measured_joints()
    );
    assert!(js.field("velocity").as_array().is_empty());
    assert_eq!(
        floats(js.field("effort")),
        expected[1234].fri.msr_jnt_trq.map(f64::from)
    );
    let ext = &topics[schemas::TOPIC_KUKA_EXTERNAL_TORQUE][1234].1;
    assert_eq!(
        floats(ext.field("effort")),
        expected[1234].fri.est_ext_jnt_trq.map(f64::from)
    );
    let kuka = &topics[schemas::TOPIC_KUKA_EXTERNAL_WRENCH][1234].1;
    let ft = expected[1234].fri.est_ext_tcp_ft.map(f64::from);
    assert_eq!(
        kuka.field("wrench").field("force").field("x").as_f64(),
        ft[0]
    );
    assert_eq!(
        kuka.field("wrench").field("torque").field("x").as_f64(),
        ft[5]
    );
    assert_eq!(
        kuka.field("wrench").field("torque").field("z").as_f64(),
        ft[3]
    );
    let cmd = &topics[schemas::TOPIC_JOINT_COMMAND][77].1;
    assert_eq!(
        floats(cmd.field("position")),
        expected[77].output.joint_position_command
    );
    let wrench = &topics[schemas::TOPIC_WRENCH][42].1;
    let force = wrench.field("wrench").field("force");
    assert_eq!(force.field("y").as_f64(), expected[42].sensor.wrench[1]);
    assert_eq!(
        wrench.field("header").field("frame_id").as_str(),
        robot::REFERENCE_FRAME
    );
    let (t, pose) = &topics[schemas::TOPIC_POSE_MEASURED][900];
    assert_eq!(*t, expected[900].stamp_ns);
    let stamp = pose.field("header").field("stamp");
    assert_eq!(
        stamp.field("nanosec").as_u64(),
        expected[900].stamp_ns % 1_000_000_000
    );
    let want = robot::Transform::from_vec8(&expected[900].output.x);
    let orientation = pose.field("pose").field("orientation");
    assert_eq!(orientation.field("w").as_f64(), want.rotation[0]);
    assert_eq!(
        pose.field("pose").field("position").field("z").as_f64(),
        want.translation[2]
    );
    let cs = &topics[schemas::TOPIC_CONTROLLER_STATE][5].1;
    assert_eq!(cs.field("cycle").as_u64(), 5);
    assert_eq!(floats(cs.field("x_r")), expected[5].output.x_r);
    let tf = &topics[schemas::TOPIC_TF][3].1;
    let transforms = tf.field("transforms").as_array();
    assert_eq!(transforms.len(), 9);
    assert_eq!(transforms[6].field("child_frame_id").as_str(), "lwr_link_7");
    let urdf = &topics[schemas::TOPIC_ROBOT_DESCRIPTION][0].1;
    assert_eq!(urdf.field("data").as_str(), common::urdf());
    let log = &topics[schemas::TOPIC_ROSOUT][3].1;
    assert_eq!(log.field("level").as_u64(), u64::from(schemas::LOG_ERROR));
    assert!(
        log.field("msg").as_str().contains("fault latched"),
        "{log:?}"
    );

    // Summary: statistics, metadata and attachments.
    let bytes = std::fs::read(&files[0]).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    let stats = summary.stats.as_ref().unwrap();
    let total: usize = topics.values().map(Vec::len).sum();
    assert_eq!(stats.message_count, total as u64);
    let meta: Vec<_> = summary
        .metadata_indexes
        .iter()
        .map(|idx| mcap::read::metadata(&bytes, idx).unwrap())
        .collect();
    // The start config, the session facts, then the config after the reload.
    assert_eq!(meta.len(), 3);
    assert_eq!(meta[0].name, "config");
    assert_eq!(meta[0].metadata["controller.k_p"], "2.5");
    assert_eq!(meta[1].name, telemetry::SESSION_METADATA);
    assert_eq!(meta[1].metadata, session_info());
    assert_eq!(meta[2].name, "config");
    assert_eq!(meta[2].metadata["controller.k_p"], "3.0");
    let names: Vec<&str> = summary
        .attachment_indexes
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    assert_eq!(names, ["config.toml", "lwr4plus.urdf", "config-001.toml"]);
}

/// Each file of a rotated session must open alone with everything needed to view it.
fn assert_self_contained(path: &Path) -> (Vec<u64>, bool) {
    let (items, report) = read_all(path).unwrap();
    assert!(report.complete, "{path:?}: {report:?}");
    let topics = decode_all_channels(path);
    for t in [
        schemas::TOPIC_TF_STATIC,
        schemas::TOPIC_ROBOT_DESCRIPTION,
        schemas::TOPIC_CONFIG,
    ] {
        assert!(topics.contains_key(t), "{path:?} lacks {t}");
    }
    let first_cycle_time = topics[schemas::TOPIC_CONTROLLER_STATE][0].0;
    assert!(topics[schemas::TOPIC_TF_STATIC][0].0 <= first_cycle_time);
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.schemas.len(), 10);
    assert_eq!(summary.channels.len(), 17);
    assert!(!summary.metadata_indexes.is_empty());
    assert!(
        summary
            .attachment_indexes
            .iter()
            .any(|a| a.name == "lwr4plus.urdf")
    );
    assert!(
        matches!(
            items.iter().find(|i| !matches!(i, LogItem::Metadata(_))),
            Some(LogItem::Config(_))
        ),
        "config comes first"
    );
    // Every file carries the session facts (a replay of one file needs them).
    let session: Vec<_> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::Metadata(m) if m.name == telemetry::SESSION_METADATA => Some(&m.entries),
            _ => None,
        })
        .collect();
    assert_eq!(session, [&session_info()], "{path:?}: session metadata");
    let cycles = common::cycle_indices(&items);
    (cycles, topics.contains_key(schemas::TOPIC_FLIGHT_RECORDER))
}

#[test]
fn rotation_by_size_gives_self_contained_files() {
    let dir = tempfile::tempdir().unwrap();
    let options = LogOptions {
        max_file_bytes: 256 * 1024,
        chunk_bytes: 64 * 1024,
        ..LogOptions::default()
    };
    let n = 4000;
    let (files, _) = write_session(dir.path(), n, options);
    assert!(files.len() >= 3, "{files:?}");
    let listed = telemetry::naming::list_log_files(dir.path()).unwrap();
    assert_eq!(listed, files);
    let mut all = Vec::new();
    for (k, f) in files.iter().enumerate() {
        let len = std::fs::metadata(f).unwrap().len();
        if k > 0 {
            assert!(f.to_str().unwrap().ends_with(&format!("-{k:03}.mcap")));
        }
        let (cycles, has_dump) = assert_self_contained(f);
        // A file closes at the first cycle after it passed the limit: one chunk more at most,
        // unless a fault's flight-recorder dump (1000 cycles in one message) landed in it.
        if !has_dump {
            assert!(len < 256 * 1024 + 128 * 1024, "{f:?}: {len}");
        }
        all.extend(cycles);
    }
    assert_eq!(all, (0..n).collect::<Vec<_>>());
}

#[test]
fn rotation_by_duration_gives_self_contained_files() {
    let dir = tempfile::tempdir().unwrap();
    let options = LogOptions {
        max_file_duration: Duration::from_secs(1),
        ..LogOptions::default()
    };
    let n = 3500; // 3.5 s at 1 kHz
    let (files, _) = write_session(dir.path(), n, options);
    assert_eq!(files.len(), 4, "{files:?}");
    let mut all = Vec::new();
    for f in &files {
        let (cycles, _) = assert_self_contained(f);
        assert!(cycles.len() <= 1001, "{f:?}: {} cycles", cycles.len());
        all.extend(cycles);
    }
    assert_eq!(all, (0..n).collect::<Vec<_>>());
}

#[test]
fn losses_are_counted_and_logged() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = SessionLogWriter::create_at(
        dir.path(),
        common::CONFIG,
        "<robot/>",
        LogOptions::default(),
        start(),
    )
    .unwrap();
    for i in (0..100).chain(110..200) {
        let mut rec = common::cycle(i, PERIOD_NS);
        // The RT side counted 10 failed pushes (the same ten cycles).
        rec.timing.log_drops = if i >= 110 { 10 } else { 0 };
        w.write_cycle(&rec).unwrap();
    }
    assert_eq!(w.stats().records_lost, 10);
    assert_eq!(w.stats().cycles, 190);
    let files = w.finish().unwrap();
    let (items, _) = read_all(&files[0]).unwrap();
    let lost: Vec<_> = items
        .iter()
        .filter_map(|i| match i {
            LogItem::Event(Event {
                cycle,
                kind: EventKind::RecordsLost { lost, total },
                ..
            }) => Some((*cycle, *lost, *total)),
            _ => None,
        })
        .collect();
    assert_eq!(lost, [(110, 10, 10)]);
}

#[test]
fn an_io_failure_stops_logging_for_good() {
    let dir = tempfile::tempdir().unwrap();
    let logs = dir.path().join("logs");
    let options = LogOptions {
        max_file_duration: Duration::from_secs(1),
        ..LogOptions::default()
    };
    let mut w =
        SessionLogWriter::create_at(&logs, common::CONFIG, "<robot/>", options, start()).unwrap();
    for i in 0..500 {
        w.write_cycle(&common::cycle(i, PERIOD_NS)).unwrap();
    }
    std::fs::remove_dir_all(&logs).unwrap();
    let mut first_error = None;
    for i in 500..1500 {
        if let Err(e) = w.write_cycle(&common::cycle(i, PERIOD_NS)) {
            first_error = Some((i, e));
            break;
        }
    }
    let (at, err) = first_error.expect("rotation into a removed directory must fail");
    // A file's age counts from its first message (cycle 0): 1 s later is cycle 1000.
    assert_eq!(at, 1000, "fails at the rotation");
    assert!(matches!(err, telemetry::TelemetryError::Io { .. }), "{err}");
    assert!(w.is_stopped());
    let again = w.write_cycle(&common::cycle(1001, PERIOD_NS)).unwrap_err();
    assert!(matches!(again, telemetry::TelemetryError::Stopped));
    assert!(matches!(
        w.write_event(&event(
            &common::cycle(1001, PERIOD_NS),
            EventKind::Fault { flags: 1 }
        )),
        Err(telemetry::TelemetryError::Stopped)
    ));
}

#[test]
fn bad_config_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let err = SessionLogWriter::create_at(
        dir.path(),
        "[unclosed",
        "<robot/>",
        LogOptions::default(),
        start(),
    )
    .unwrap_err();
    assert!(
        matches!(err, telemetry::TelemetryError::ConfigToml(_)),
        "{err}"
    );
    let err = SessionLogWriter::create_at(
        dir.path(),
        common::CONFIG,
        "<robot/>",
        LogOptions {
            tf_decimation: 0,
            ..LogOptions::default()
        },
        start(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("tf_decimation"), "{err}");
}

#[test]
fn viewing_channels_follow_their_decimation() {
    let dir = tempfile::tempdir().unwrap();
    let options = LogOptions {
        view_decimation: 4,
        tf_decimation: 25,
        ..LogOptions::default()
    };
    let (files, _) = write_session(dir.path(), 1000, options);
    let topics = decode_all_channels(&files[0]);
    assert_eq!(topics[schemas::TOPIC_CONTROLLER_STATE].len(), 1000);
    assert_eq!(topics[schemas::TOPIC_JOINT_STATES].len(), 250);
    assert_eq!(topics[schemas::TOPIC_POSE_DESIRED].len(), 250);
    assert_eq!(topics[schemas::TOPIC_TF].len(), 40);
}
