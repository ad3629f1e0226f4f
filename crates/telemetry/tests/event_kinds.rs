//! The event kinds added for peer liveness: they round-trip through CDR, and a log written
//! before them (the first event layout) is still read.

use telemetry::messages::{decode_event, event};
use telemetry::{Event, EventKind, schemas};

#[test]
fn liveness_and_calibration_events_round_trip() {
    let kinds = [
        EventKind::RobotSilent { after_ms: 41 },
        EventKind::RobotBack { silent_ms: 3012 },
        EventKind::SensorWaiting { after_ms: 100 },
        EventKind::SensorStreaming {
            waited_ms: 2100,
            start_requests: 7,
        },
        EventKind::CalibrationMismatch {
            after_cycles: 1234,
            running: [1_000_000.0, 1_000_000.0],
            found: [2_000_000.0, 1_000_000.0],
        },
    ];
    let mut codes = Vec::new();
    for kind in kinds {
        let ev = Event {
            stamp_ns: 1_700_000_000_123_456_789,
            cycle: 99,
            kind,
        };
        let mut buf = Vec::new();
        event(&mut buf, &ev);
        assert_eq!(decode_event(&buf).unwrap(), ev, "{kind}");
        codes.push(kind.code());
    }
    assert_eq!(codes, [13, 14, 15, 16, 17]);
}

#[test]
fn the_untrusted_input_events_round_trip() {
    let kinds = [
        EventKind::ArrivalRate {
            after_cycles: 812,
            mean_period_s: 0.0025,
            announced_s: 0.005,
        },
        EventKind::Stall {
            gap_ms: 3012,
            missed_cycles: 601,
        },
        EventKind::ClockStepped { step_s: -3600.25 },
        EventKind::ForeignSender {
            ip: [192, 168, 0, 21],
            port: 49_938,
            datagrams: 17,
        },
    ];
    for (kind, code) in kinds.into_iter().zip(18..) {
        let ev = Event {
            stamp_ns: 1_700_000_000_123_456_789,
            cycle: 7,
            kind,
        };
        let mut buf = Vec::new();
        event(&mut buf, &ev);
        assert_eq!(decode_event(&buf).unwrap(), ev, "{kind}");
        assert_eq!(kind.code(), code, "{kind}");
    }
    // A kind this version does not know is refused by name, not misread.
    let mut buf = Vec::new();
    event(
        &mut buf,
        &Event {
            stamp_ns: 1,
            cycle: 1,
            kind: EventKind::ClockStepped { step_s: 1.0 },
        },
    );
    let kind_at = 4 + 8 + 8; // CDR header, stamp, cycle
    buf[kind_at] = 99;
    let err = decode_event(&buf).unwrap_err().to_string();
    assert!(err.contains("kind"), "{err}");
}

/// The `dq_admittance_msgs/msg/Event` text the first layout wrote (kinds 1..=12).
const FIRST_LAYOUT: &str = "# One event of a dq-admittance session. Which fields are meaningful depends on kind.\n\
uint8 FRI_STATE_CHANGED=1\nuint8 FRI_QUALITY_CHANGED=2\nuint8 CONTROLLER_STATE_CHANGED=3\n\
uint8 FAULT=4\nuint8 FAULT_CLEARED=5\nuint8 RELOAD=6\nuint8 TARE=7\nuint8 RECORDS_LOST=8\n\
uint8 GAINS_APPLIED=9\nuint8 TARE_REQUESTED=10\nuint8 CLEAR_FAULT_REQUESTED=11\n\
uint8 SHUTDOWN_REQUESTED=12\n\
builtin_interfaces/Time stamp\n\
uint64 cycle\n\
uint8 kind\n\
uint32 from   # previous state or quality code\n\
uint32 to     # new state or quality code; RELOAD: 1 accepted, 0 refused;\n\
# GAINS_APPLIED: ramp cycles; TARE_REQUESTED: samples\n\
uint32 flags  # FAULT, FAULT_CLEARED: fault bits\n\
uint64 lost   # RECORDS_LOST: records lost in this gap\n\
uint64 total  # RECORDS_LOST: records lost since the session started;\n\
# *_REQUESTED, GAINS_APPLIED: cycles processed before the command took effect\n\
float64[6] values  # TARE: bias [Fx Fy Fz Tx Ty Tz], N and Nm, sensor frame\n";

#[test]
fn the_first_event_layout_is_still_accepted_and_the_new_one_differs() {
    let old = format!(
        "{FIRST_LAYOUT}{}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n",
        schemas::SEPARATOR
    );
    assert!(
        schemas::event_definitions_compatible().contains(&old),
        "old logs' events would be refused"
    );
    let new = schemas::event_definition();
    assert_ne!(new, old);
    assert!(new.contains("uint8 ROBOT_SILENT=13"), "{new}");
    assert!(new.contains("uint8 CALIBRATION_MISMATCH=17"), "{new}");
}

#[test]
fn motion_events_and_inputs_round_trip() {
    let ev = Event {
        stamp_ns: 1_700_000_000_123_456_789,
        cycle: 400,
        kind: EventKind::Motion {
            change: telemetry::motion_change::REFUSED,
            source: 2,
            id: 12,
        },
    };
    let mut buf = Vec::new();
    event(&mut buf, &ev);
    assert_eq!(decode_event(&buf).unwrap(), ev);
    assert_eq!(ev.kind.code(), 23);
    let lost = Event {
        kind: EventKind::EventsLost { lost: 3, total: 17 },
        ..ev
    };
    let mut buf = Vec::new();
    event(&mut buf, &lost);
    assert_eq!(decode_event(&buf).unwrap(), lost);
    assert_eq!(lost.kind.code(), 24);
    for (kind, twist) in [
        (telemetry::MotionInputKind::Waypoint, None),
        (
            telemetry::MotionInputKind::StreamSample,
            Some([0.1, -0.2, 0.3, 0.01, 0.02, -0.03]),
        ),
        (telemetry::MotionInputKind::Stop, None),
    ] {
        let input = Event {
            stamp_ns: 1_700_000_000_223_456_789,
            cycle: 401,
            kind: EventKind::MotionInput(telemetry::MotionInput {
                after_cycles: 400,
                kind,
                source: 1,
                replace: true,
                id: 77,
                index: 2,
                count: 5,
                time_s: if twist.is_some() { 12.5 } else { f64::NAN },
                pose: [0.5, 0.5, 0.5, 0.5, -0.1, 0.2, 0.3, -0.4],
                twist,
            }),
        };
        let mut buf = Vec::new();
        telemetry::messages::motion_input(
            &mut buf,
            input.stamp_ns,
            input.cycle,
            match &input.kind {
                EventKind::MotionInput(m) => m,
                _ => unreachable!(),
            },
        );
        let back = telemetry::messages::decode_motion_input(&buf).unwrap();
        // NaN != NaN: compare the bits.
        assert_eq!(format!("{back:?}"), format!("{input:?}"));
    }
}
