//! The status report (`dq-admittance status`): RT counters plus what the side thread knows.

use std::path::PathBuf;

use control::safety::FaultKind;
use serde_json::{Value, json};

use crate::config::Config;
use crate::rt::monitor::f64_of;
use crate::rt::{MonitorSnapshot, RtState};

/// Result of the last reload.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ReloadOutcome {
    /// Whether the new file was taken.
    pub accepted: bool,
    /// What happened (the errors, or the keys applied).
    pub message: String,
    /// Keys applied.
    pub changed: Vec<String>,
}

/// Side-thread state shown by `status`.
#[derive(Debug, Clone)]
pub struct SideState {
    /// Current gains, as the operator reads them.
    pub gains: Value,
    /// Last reload.
    pub last_reload: Option<ReloadOutcome>,
    /// Log files.
    pub log_files: Vec<PathBuf>,
    /// Why logging stopped.
    pub log_error: Option<String>,
    /// Control-socket counters.
    pub control_socket: std::sync::Arc<super::control_socket::Stats>,
    /// The address the FRI socket bound (port 0 in `network.fri_bind` resolved).
    pub fri_bind: Option<std::net::SocketAddr>,
    /// What the daemon waits for before the session starts (the Net F/T box), if it does.
    pub waiting: Option<super::waiting::Waiting>,
    /// The live view.
    pub live: super::live::LiveStatus,
    /// `realtime.answer` (a restart setting: fixed for the process).
    pub answer: crate::config::AnswerMode,
    /// `realtime.pacing` (a restart setting).
    pub pacing: crate::config::Pacing,
    /// What the RT thread's events said (foreign senders, stalls, clock steps).
    pub notes: super::journal::EventNotes,
    /// What motions are planned and dry-run against (the running configuration).
    pub plan_basis: crate::plan::PlanBasis,
    /// The streamed reference's receiver.
    pub stream: std::sync::Arc<super::stream::StreamStats>,
}

impl SideState {
    /// From the starting configuration and the FRI socket's bound address.
    pub fn new(config: &Config, fri_bind: Option<std::net::SocketAddr>) -> Self {
        let mut s = Self {
            gains: Value::Null,
            last_reload: None,
            log_files: Vec::new(),
            log_error: None,
            control_socket: std::sync::Arc::default(),
            fri_bind,
            waiting: None,
            live: super::live::LiveStatus {
                enabled: config.live.enabled,
                ..Default::default()
            },
            answer: config.realtime.answer,
            pacing: config.realtime.pacing,
            notes: super::journal::EventNotes::default(),
            plan_basis: crate::plan::PlanBasis::of(config),
            stream: std::sync::Arc::default(),
        };
        s.set_gains(config);
        s
    }

    /// Records the gains of `config`.
    pub fn set_gains(&mut self, config: &Config) {
        self.plan_basis = crate::plan::PlanBasis::of(config);
        let spec = config.gains.spec();
        let a = &spec.admittance;
        let diag3 = |m: &dq::Matrix3| [m[(0, 0)], m[(1, 1)], m[(2, 2)]];
        let diag6 = |m: &dq::Matrix6| (0..6).map(|i| m[(i, i)]).collect::<Vec<_>>();
        self.gains = json!({
            "law": format!("{:?}", spec.options.law),
            "mass_kg": a.mass,
            "inertia_diag": diag3(&a.inertia),
            "damping_diag": diag6(&a.damping),
            "stiffness_translation_diag": diag3(&a.k_p),
            "stiffness_rotation_diag": diag3(&a.k_phi),
            "inner_k_p_diag": diag6(&spec.inner.k_p),
            "inner_k_d_diag": diag6(&spec.inner.k_d),
            "k_dis": spec.inner.k_dis,
        });
    }
}

/// Every fault kind, in bit order (the compiler keeps the table whole: see
/// [`FaultKind::ALL`]).
const KINDS: [FaultKind; FaultKind::ALL.len()] = FaultKind::ALL;

/// Name of a fault bit.
pub fn fault_name(bits: u64) -> &'static str {
    KINDS
        .iter()
        .find(|k| u64::from(k.bit()) == bits)
        .map_or("unknown", |k| k.name())
}

/// Names of every fault bit set in `bits`, joined by `+` (`sensor_stale+fallback`); bits no
/// kind has read `unknown`.
pub fn fault_names(bits: u64) -> String {
    let mut names: Vec<&str> = KINDS
        .iter()
        .filter(|k| bits & u64::from(k.bit()) != 0)
        .map(|k| k.name())
        .collect();
    let known = KINDS.iter().fold(0, |m, k| m | u64::from(k.bit()));
    if bits & !known != 0 || bits == 0 {
        names.push("unknown");
    }
    names.join("+")
}

/// The name of an `intf.state` code as the monitor holds it (`fri`'s table).
fn fri_state_name(code: u64) -> &'static str {
    fri::FriState::wire_name(u16::try_from(code).unwrap_or(u16::MAX))
}

/// The name of an `intf.quality` code as the monitor holds it (`fri`'s table).
fn quality_name(code: u64) -> &'static str {
    fri::FriQuality::wire_name(u16::try_from(code).unwrap_or(u16::MAX))
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// Seconds from `stamp_ns` (epoch ns, 0: never) to `now_ns`, `None` for never.
fn age_s(now_ns: u64, stamp_ns: u64) -> Option<f64> {
    (stamp_ns != 0).then(|| now_ns.saturating_sub(stamp_ns) as f64 * 1e-9)
}

/// Rounded to 0.1 ms / 1 ms for display.
fn round_to(v: f64, step: f64) -> f64 {
    (v / step).round() * step
}

/// The sensor link and the robot's liveness, at `now_ns` (epoch ns, the RT clock).
fn liveness_json(s: &MonitorSnapshot, now_ns: u64) -> (Value, Value) {
    let streaming = s.sensor_streaming != 0;
    let record_age = age_s(now_ns, s.sensor_last_record_ns);
    let waiting = (!streaming).then(|| age_s(now_ns, s.sensor_waiting_since_ns));
    let sensor = json!({
        "state": if streaming { "streaming" } else { "waiting" },
        "waiting_for_s": waiting.flatten().map(|v| round_to(v, 1e-3)),
        "start_requests": s.sensor_start_requests,
        "last_record_age_ms": record_age.map(|v| round_to(v * 1e3, 0.1)),
        "stream_restarts": s.sensor_stream_restarts,
    });
    let silent = s.robot_silent != 0;
    let msr_age = age_s(now_ns, s.last_measurement_ns);
    let robot = json!({
        "silent": silent,
        "silent_for_s": if silent { msr_age.map(|v| round_to(v, 1e-3)) } else { None },
        "last_measurement_age_ms": msr_age.map(|v| round_to(v * 1e3, 0.1)),
        "silences": s.robot_silences,
        "source_port": (s.robot_source_port != 0).then_some(s.robot_source_port),
    });
    (sensor, robot)
}

/// The full status as JSON (`pose`: the desired pose and joints the RT thread published).
pub fn to_json(
    s: &MonitorSnapshot,
    side: &SideState,
    pose: Option<crate::rt::monitor::PublishedPose>,
) -> Value {
    let fault = (s.fault_bits != 0).then(|| {
        json!({
            "kind": fault_name(s.fault_bits),
            "joint": s.fault_joint.checked_sub(1),
            "cycle": s.fault_cycle,
            "value": finite_or_null(f64_of(s.fault_value)),
            "limit": finite_or_null(f64_of(s.fault_limit)),
        })
    });
    let (sensor, robot) = liveness_json(s, crate::rt::sys::session_ns());
    let mut value = json!({
        "state": RtState::from_code(s.state),
        "fri_state": fri_state_name(s.fri_state),
        "fri_quality": quality_name(s.fri_quality),
        "fault": fault,
        "faults_total": s.faults_total,
        "cycles": s.cycles,
        "krc_time_s": f64_of(s.krc_time_s),
        "command_cycles": s.command_cycles,
        "latency_us": {
            "p50": s.latency_p50_us,
            "p99": s.latency_p99_us,
            "p99_9": s.latency_p999_us,
            "max": s.latency_max_ns as f64 / 1000.0,
        },
        "deadline_misses": s.deadline_misses,
        "receive_timeouts": s.receive_timeouts,
        "lost_measurements": s.lost_measurements,
        "stale_measurements": s.stale_measurements,
        "backlog_skipped": s.backlog_skipped,
        "rehearsals": s.rehearsals,
        "foreign_fri": s.foreign_fri,
        "malformed_fri": s.malformed_fri,
        "foreign_netft": s.foreign_netft,
        "malformed_netft": s.malformed_netft,
        "sensor_losses": s.sensor_losses,
        "sensor_held_cycles": s.sensor_held_cycles,
        "log_drops": s.log_drops,
        "events_dropped": s.events_dropped,
        "gain_updates": s.gain_updates,
        "ramping": s.ramping != 0,
        "tares": s.tares,
        "displacement_m": [f64_of(s.displacement_x), f64_of(s.displacement_y), f64_of(s.displacement_z)],
        "rotation_rad": f64_of(s.rotation_rad),
        "force_n": [f64_of(s.force_x), f64_of(s.force_y), f64_of(s.force_z)],
        "max_displacement_m": f64_of(s.max_displacement_m),
        "force_at_max_n": f64_of(s.force_at_max_n),
        "max_command_step_rad": f64_of(s.max_command_step_rad),
        "gains": side.gains,
        "last_reload": side.last_reload,
        "log_files": side.log_files,
        "log_error": side.log_error,
        "diagnostics_dropped": diag::dropped(),
        "control_socket": side.control_socket.to_json(),
    });
    // While the robot is silent, `state` and the FRI state and quality are those of the last
    // measurement, not current: marked as last known (`robot.silent` says why). Added after
    // the literal, which is at `json!`'s recursion limit.
    if let Some(map) = value.as_object_mut() {
        map.insert("fri_last_known".into(), json!(s.robot_silent != 0));
        map.insert("fri_resyncs".into(), json!(s.fri_resyncs));
        map.insert("stray_measurements".into(), json!(s.stray_measurements));
        map.insert("sensor".into(), sensor);
        map.insert("robot".into(), robot);
        map.insert(
            "fri_bind".into(),
            json!(side.fri_bind.map(|a| a.to_string())),
        );
        map.insert(
            "waiting".into(),
            json!(side.waiting.as_ref().map(|w| w.to_json())),
        );
        if side.waiting.is_some() {
            map.insert("state".into(), json!("waiting"));
        }
        map.insert("live".into(), side.live.to_json());
        map.insert("answer".into(), json!(side.answer.as_str()));
        map.insert("answered_ahead".into(), json!(s.answered_ahead));
        map.insert("untrusted".into(), untrusted_json(s, side));
        map.insert(
            "motion".into(),
            super::motion_requests::motion_json(s, side, pose),
        );
    }
    value
}

/// What the checks of untrusted input found: foreign senders, the RT thread's stalls, the
/// arrival rate, the wall clock's steps.
fn untrusted_json(s: &MonitorSnapshot, side: &SideState) -> Value {
    let n = &side.notes;
    let senders: Vec<Value> = n
        .foreign_senders
        .iter()
        .map(|(address, datagrams)| json!({"address": address, "datagrams": datagrams}))
        .collect();
    json!({
        "foreign_senders": senders,
        "foreign_unlisted": s.foreign_fri_unlisted,
        "stalls": s.stalls,
        "last_stall": n.last_stall.map(|(cycle, gap_ms, missed, _)| json!({
            "before_cycle": cycle, "gap_ms": gap_ms, "missed_cycles": missed,
        })),
        "pacing": side.pacing.as_str(),
        "early_arrivals": s.early_arrivals,
        "late_arrivals": s.late_arrivals,
        "clock_steps": n.clock_steps.0,
        "last_clock_step_s": n.clock_steps.1,
    })
}

/// One line for `STATUS=` and progress output.
pub fn one_line(s: &MonitorSnapshot) -> String {
    let fault = if s.fault_bits == 0 {
        "none"
    } else {
        fault_name(s.fault_bits)
    };
    let state = if s.robot_silent != 0 {
        let since = age_s(crate::rt::sys::session_ns(), s.last_measurement_ns).unwrap_or(0.0);
        format!("robot silent for {since:.1} s")
    } else if RtState::from_code(s.state) == RtState::Starting {
        "waiting for the KRC (no FRI measurement yet)".to_owned()
    } else {
        format!("{:?}", RtState::from_code(s.state))
    };
    format!(
        "{state}, quality {}, fault {fault}, {} cycles, latency p50 {} us p99 {} us, {} misses",
        quality_name(s.fri_quality),
        s.cycles,
        s.latency_p50_us,
        s.latency_p99_us,
        s.deadline_misses
    )
}
