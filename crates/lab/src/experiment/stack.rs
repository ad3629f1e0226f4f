//! One run through the real stack (`dq-lab experiment --through-stack`): fri-emulator in
//! this process, in lockstep, and the daemon started as `dq-admittance run` starts it
//! ([`launch`]), talking FRI and RDT over loopback UDP on ports the OS picks (as in
//! `dq-lab demo`). The run's desired pose and law go in through the daemon's configuration
//! file: `[desired_pose] source = "pose"` with `translation_m` and `rotation`, and
//! `[admittance] law`, validated by the normal config path and kept in the session log's
//! config snapshot. The emulator starts at rest at q0 (`[robot] initial_joints_deg`).
//!
//! The metrics are read back from the session log (MCAP): every command-mode cycle record
//! holds the measured pose x, x_r, x_d, ẍ_r, u and the joint command, which feed the same
//! [`RunRecorder`] as the in-process loop.

use std::path::Path;
use std::time::{Duration, Instant};

use control::AdmittanceLaw;
use dq::{DualQuaternion, Vector8};
use dq_admittance::config::Config;
use dq_admittance::side::launch::{LaunchOptions, Overrides, launch};
use fri_emulator::io::{InProcess, RunSettings};
use fri_emulator::scenario::WrenchSegment;
use fri_emulator::{EmulatorConfig, Scenario};
use telemetry::{CycleRecord, EventKind, LogItem};

use super::ExperimentError;
use super::runs::{ClosedLoopRun, RunRecorder, Setup};

/// Simulated time the emulator runs beyond the run's own steps (s): the KRL program's wait
/// for PERFECT quality (100 cycles) before command mode, with room to spare.
const WARM_UP_S: f64 = 3.0;

/// The Net F/T's RDT rate (Hz): one record a 5 ms cycle (the daemon uses the newest).
const RDT_RATE_HZ: u32 = 200;

/// Status bit of a cycle record: command mode.
const STATUS_COMMAND: u32 = 1;
/// Status bit of a cycle record: the supervisor's hold.
const STATUS_HOLD: u32 = 1 << 2;

/// What one through-stack run is.
#[derive(Debug, Clone)]
pub struct StackSpec {
    /// Admittance law.
    pub law: AdmittanceLaw,
    /// Desired pose (base frame).
    pub x_d: DualQuaternion,
    /// Scenario wrench segments (empty: free motion).
    pub wrench: Vec<WrenchSegment>,
    /// Command-mode cycles to keep.
    pub steps: usize,
    /// Run name, for errors.
    pub label: String,
}

/// The command-mode cycles of one run and what it cost.
#[derive(Debug, Clone)]
pub struct StackRun {
    /// The first `steps + 1` command-mode cycle records, in order.
    pub records: Vec<CycleRecord>,
    /// Every cycle the daemon logged (monitor mode too).
    pub cycles: u64,
    /// Wall time of the lockstep cycling, s (emulator start to its end).
    pub wall_s: f64,
    /// Answers the KRC missed during the kept cycles (`intf.stat.missCounter`; a miss is an
    /// answer later than the emulator's 0.1 s lockstep timeout, on a badly loaded machine).
    pub answer_misses: u32,
}

/// Sets `key = value` in `[section]` of a TOML text laid out as the shipped config is (one
/// key a line).
fn set_key(text: &str, section: &str, key: &str, value: &str) -> Result<String, ExperimentError> {
    let header = format!("[{section}]");
    let mut in_section = false;
    let mut done = false;
    let mut out = String::with_capacity(text.len() + 64);
    for line in text.lines() {
        let trimmed = line.trim_start();
        if trimmed.starts_with('[') {
            in_section = trimmed == header;
        }
        let is_key = trimmed
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='));
        if in_section && !done && is_key {
            out.push_str(&format!("{key} = {value}\n"));
            done = true;
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    if done {
        Ok(out)
    } else {
        Err(ExperimentError::Output {
            path: "the daemon's configuration".into(),
            reason: format!("no key {section}.{key} in the shipped file"),
        })
    }
}

fn list(values: &[f64]) -> String {
    let items: Vec<String> = values.iter().map(|v| format!("{v:?}")).collect();
    format!("[{}]", items.join(", "))
}

/// The daemon's configuration text for a run: the shipped file with the experiment's gains
/// (the paper's, as [`Setup::paper`] has them), the run's law and desired pose, and limits
/// wide enough for the experiment's displacements (up to pi rad; the supervisor stays on).
///
/// # Errors
/// [`ExperimentError::Output`] if the shipped file lacks a key.
pub fn config_text(
    setup: &Setup,
    law: AdmittanceLaw,
    x_d: &DualQuaternion,
) -> Result<String, ExperimentError> {
    let spec = setup.gains.spec();
    let rotation = x_d.rotation();
    let translation = x_d.translation();
    let law_name = match law {
        AdmittanceLaw::AcLog => "\"aclog\"",
        AdmittanceLaw::AcIm => "\"acim\"",
    };
    let dissipation = match spec.options.dissipation {
        control::Dissipation::NullSpace => "\"null_space\"",
        control::Dissipation::Printed => "\"printed\"",
    };
    let answer = match setup.answer {
        control::simulation::AnswerTiming::OnArrival => "\"on_arrival\"",
        control::simulation::AnswerTiming::Ahead => "\"ahead\"",
    };
    let edits: [(&str, &str, String); 23] = [
        ("admittance", "law", law_name.into()),
        ("inner_loop", "dissipation", dissipation.into()),
        (
            "inner_loop",
            "max_damping",
            format!("{:?}", spec.singularity.max_damping),
        ),
        (
            "inner_loop",
            "singular_threshold",
            format!("{:?}", spec.singularity.threshold),
        ),
        (
            "limits",
            "joint_velocity",
            format!("{:?}", spec.limits.joint_velocity.max()),
        ),
        (
            "limits",
            "joint_acceleration",
            format!("{:?}", spec.limits.joint_acceleration.max()),
        ),
        ("limits", "joint_position_margin", "0.0".into()),
        ("limits", "hold_deceleration", "1000.0".into()),
        ("limits", "max_translation_m", "2.0".into()),
        (
            "limits",
            "max_rotation_rad",
            format!("{:?}", std::f64::consts::PI),
        ),
        ("robot", "sample_time_s", format!("{:?}", setup.dt)),
        ("desired_pose", "source", "\"pose\"".into()),
        (
            "desired_pose",
            "translation_m",
            list(translation.as_slice()),
        ),
        (
            "desired_pose",
            "rotation",
            list(&[rotation.w, rotation.x, rotation.y, rotation.z]),
        ),
        ("sensor", "deadband_mode", "\"zero\"".into()),
        ("sensor", "rdt_rate_hz", format!("{RDT_RATE_HZ}")),
        ("robot", "krl", "\"stanford\"".into()),
        ("realtime", "require", "false".into()),
        ("realtime", "lock_memory", "false".into()),
        ("realtime", "answer", answer.into()),
        // The emulator runs in lockstep, far faster than the sample time.
        ("realtime", "pacing", "\"lockstep\"".into()),
        ("live", "enabled", "false".into()),
        ("motion", "stream_enabled", "false".into()),
    ];
    let mut text = dq_admittance::config::SHIPPED_CONFIG.to_owned();
    for (section, key, value) in &edits {
        text = set_key(&text, section, key, value)?;
    }
    Ok(text)
}

/// The emulator for a run: defaults (delay servo, encoder noise, Mini45 noise and
/// quantisation) at rest at q0, lockstep, every socket on loopback port 0.
fn emulator_settings(setup: &Setup, spec: &StackSpec) -> RunSettings {
    let mut config = EmulatorConfig::default();
    let any: std::net::SocketAddr = (std::net::Ipv4Addr::LOCALHOST, 0).into();
    config.network.fri_bind = any;
    config.network.netft_bind = any;
    config.network.http_bind = any;
    config.network.netft_tcp_bind = any;
    config.timing.sample_time_s = setup.dt;
    config.timing.lockstep = true;
    config.timing.duration_s = spec.steps as f64 * setup.dt + WARM_UP_S;
    // The Stanford KRL program: the daemon asks to leave command mode at its stop, so a
    // run ends at once instead of after the KRC's timeout on missing answers.
    config.krl.convention = fri_emulator::config::KrlProgramKind::Stanford;
    config.sensor.rdt_rate_hz = RDT_RATE_HZ;
    config.robot.initial_joints_deg = setup.q0.map(f64::to_degrees);
    let mut scenario = Scenario::default();
    scenario.world.wrench = spec.wrench.clone();
    RunSettings {
        config,
        scenario,
        report: None,
        quiet: true,
        remote_from_stdin: false,
    }
}

fn failed(label: &str, reason: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::ControlFault {
        run: label.to_owned(),
        time: 0.0,
        fault: format!("through the stack: {reason}"),
    }
}

/// Runs the emulator and the daemon for one run and returns its command-mode cycles.
///
/// # Errors
/// [`ExperimentError::ControlFault`]: either side failed to start, the run did not end in
/// time, the log is unreadable, lost records, or holds a fault or too few command cycles.
pub fn run(setup: &Setup, spec: &StackSpec) -> Result<StackRun, ExperimentError> {
    let label = spec.label.as_str();
    let scratch = crate::scratch::Scratch::new("stack", label).map_err(|e| failed(label, e))?;
    let text = config_text(setup, spec.law, &spec.x_d)?;
    let config = Config::from_toml_str(&text, "dq-lab experiment --through-stack")
        .map_err(|e| failed(label, e))?;
    let expected = setup.gains_for(spec.law, true);
    if config.gains.spec() != expected.spec() {
        return Err(failed(
            label,
            "the daemon's gains from the configuration differ from the experiment's",
        ));
    }
    let (mut emulator, bound) =
        InProcess::start(emulator_settings(setup, spec)).map_err(|e| failed(label, e))?;
    let log_dir = scratch.0.join("log");
    let overrides = Overrides {
        fri_bind: Some((std::net::Ipv4Addr::LOCALHOST, 0).into()),
        robot: Some((bound.fri.ip(), Some(bound.fri.port()))),
        krl: None,
        netft: Some(bound.netft),
        netft_http: Some(bound.http),
        log_dir: Some(log_dir),
        control_socket: Some(scratch.0.join("control.sock")),
    };
    let config = overrides.apply(config);
    let daemon = launch(LaunchOptions {
        config_path: None,
        config,
        config_text: text,
        overrides,
    })
    .map_err(|e| failed(label, format!("{e:#}")))?;
    let Some(daemon_addr) = daemon.fri_addr else {
        daemon.shutdown();
        let _ = daemon.wait();
        return Err(failed(label, "the daemon has no FRI address"));
    };
    let started = Instant::now();
    emulator.connect(daemon_addr);
    // Lockstep runs as fast as the daemon answers; the bound is generous (debug builds).
    // Once the run's command cycles are in, the daemon is stopped with the emulator still
    // cycling (the hold and the wait for monitor mode then pass in lockstep too); the
    // cycles kept do not depend on when that happens.
    let limit = Duration::from_secs(60) + Duration::from_millis(2 * spec.steps as u64);
    let needed = spec.steps as u64 + 1;
    while daemon.snapshot().command_cycles < needed
        && emulator.running()
        && !daemon.is_finished()
        && started.elapsed() < limit
    {
        std::thread::sleep(Duration::from_millis(1));
    }
    let wall_s = started.elapsed().as_secs_f64();
    let timed_out = started.elapsed() >= limit;
    daemon.shutdown();
    let stop_limit = Instant::now() + Duration::from_secs(10);
    while !daemon.is_finished() && emulator.running() && Instant::now() < stop_limit {
        std::thread::sleep(Duration::from_millis(1));
    }
    let emulator_end = emulator.stop();
    let outcome = daemon.wait();
    if timed_out {
        return Err(failed(label, format!("did not end within {limit:?}")));
    }
    if let Some(Err(e)) = emulator_end {
        return Err(failed(label, format!("the emulator: {e:#}")));
    }
    if let Some(e) = outcome.log_error {
        return Err(failed(label, format!("the session log: {e}")));
    }
    let mut all = Vec::new();
    for file in &outcome.log_files {
        if let Err((why, fault_cycle)) = read_cycles(file, &mut all) {
            let mut error = failed(label, why);
            // The fault's time in the run: from its first command-mode cycle.
            if let (Some(cycle), ExperimentError::ControlFault { time, .. }) =
                (fault_cycle, &mut error)
                && let Some(first) = all
                    .iter()
                    .find(|r| r.output.status_flags & STATUS_COMMAND != 0)
            {
                *time = cycle.saturating_sub(first.cycle) as f64 * setup.dt;
            }
            return Err(error);
        }
    }
    let cycles = all.len() as u64;
    let records: Vec<CycleRecord> = all
        .into_iter()
        .filter(|r| r.output.status_flags & STATUS_COMMAND != 0)
        .take(spec.steps + 1)
        .collect();
    check_records(&records, spec.steps).map_err(|e| failed(label, e))?;
    let misses = |r: &CycleRecord| r.fri.miss_counter;
    let answer_misses = misses(&records[spec.steps]).saturating_sub(misses(&records[0]));
    Ok(StackRun {
        records,
        cycles,
        wall_s,
        answer_misses,
    })
}

/// Appends the cycle records of a log file; a lost record or a fault is an error (with the
/// fault's cycle).
fn read_cycles(file: &Path, into: &mut Vec<CycleRecord>) -> Result<(), (String, Option<u64>)> {
    let (items, _) =
        telemetry::read_all(file).map_err(|e| (format!("{}: {e}", file.display()), None))?;
    for item in items {
        match item {
            LogItem::Cycle(r) => into.push(r),
            LogItem::Event(e) => match e.kind {
                EventKind::RecordsLost { lost, .. } => {
                    return Err((format!("the log lost {lost} cycle records"), None));
                }
                EventKind::Fault { flags } => {
                    let joint = control::safety::FaultKind::from_bit(flags)
                        .and_then(control::safety::FaultKind::joint)
                        .map(|j| format!(", joint {}", j + 1))
                        .unwrap_or_default();
                    return Err((
                        format!(
                            "the daemon faulted at cycle {}: {}{joint}",
                            e.cycle,
                            dq_admittance::side::status::fault_name(u64::from(flags))
                        ),
                        Some(e.cycle),
                    ));
                }
                _ => {}
            },
            _ => {}
        }
    }
    Ok(())
}

/// `steps + 1` consecutive command-mode cycles, none in a hold.
fn check_records(records: &[CycleRecord], steps: usize) -> Result<(), String> {
    if records.len() < steps + 1 {
        return Err(format!(
            "{} command-mode cycles logged, {} needed",
            records.len(),
            steps + 1
        ));
    }
    for pair in records.windows(2) {
        if pair[1].cycle != pair[0].cycle + 1 {
            return Err(format!(
                "command mode broke off after cycle {}",
                pair[0].cycle
            ));
        }
    }
    if let Some(r) = records
        .iter()
        .find(|r| r.output.status_flags & STATUS_HOLD != 0 || r.output.fault_flags != 0)
    {
        return Err(format!("cycle {} is in a hold", r.cycle));
    }
    Ok(())
}

/// A logged `vec8` as a dual quaternion.
pub fn pose(v: &[f64; 8]) -> DualQuaternion {
    DualQuaternion::from_vec8(&Vector8::from(*v))
}

/// The run's metrics from its records, as [`super::runs::closed_loop`] computes them: x_r(0)
/// is the measured pose of the first command cycle (the daemon's controller starts there),
/// the measured pose after a step is the next cycle's. The speed saturation is not logged: a
/// step counts as saturated when a joint's command moved by the limit times the sample time.
pub fn closed_loop(
    setup: &Setup,
    run: &StackRun,
    keep_series: bool,
) -> Result<ClosedLoopRun, ExperimentError> {
    let records = &run.records;
    let first = &records[0];
    let x0 = pose(&first.output.x);
    let x_d = pose(&first.output.x_d);
    let mut recorder = RunRecorder::new(setup, &x_d, &x0, &x0, keep_series)?;
    let v_max = setup.gains.spec().limits.joint_velocity;
    let mut previous = first.measured_joints();
    for pair in records.windows(2) {
        let (r, next) = (&pair[0], &pair[1]);
        recorder.before_step();
        let q_cmd = r.output.joint_position_command;
        let saturated =
            (0..7).any(|j| (q_cmd[j] - previous[j]).abs() >= v_max[j] * setup.dt * (1.0 - 1e-9));
        previous = q_cmd;
        recorder.after_step(
            Vector8::from(r.output.x_r_ddot).norm(),
            dq::Vector7::from(r.output.u).norm(),
            saturated,
            &next.measured_joints(),
            &pose(&next.output.x),
            &setup.robot.fk(&q_cmd.into()),
            &pose(&r.output.x_r),
        );
    }
    Ok(recorder.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser as _;
    use dq_admittance::config::DesiredPose;

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        args: super::super::ExperimentArgs,
    }

    fn setup() -> Setup {
        Setup::paper(&Cli::parse_from(["experiment"]).args).unwrap()
    }

    #[test]
    fn the_run_config_carries_the_law_and_the_desired_pose() {
        let setup = setup();
        let x_d = setup.x0 * -DualQuaternion::ONE;
        for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
            let text = config_text(&setup, law, &x_d).unwrap();
            let config = Config::from_toml_str(&text, "test").unwrap();
            assert_eq!(config.gains.spec(), setup.gains_for(law, true).spec());
            let DesiredPose::Pose(pose) = config.desired_pose else {
                panic!("source is not pose: {:?}", config.desired_pose);
            };
            // The sign of x_d (case 3: x_d = -x0) survives the file.
            assert!((pose.vec8() - x_d.vec8()).norm() < 1e-15, "{pose:?}");
            assert_eq!(config.limits.max_rotation_rad, std::f64::consts::PI);
        }
    }

    #[test]
    fn set_key_replaces_in_its_section_only() {
        let text = "[a]\nk = 1\n[b]\nk = 2\nkk = 3\n";
        assert_eq!(
            set_key(text, "b", "k", "5").unwrap(),
            "[a]\nk = 1\n[b]\nk = 5\nkk = 3\n"
        );
        assert!(set_key(text, "c", "k", "5").is_err());
    }
}
