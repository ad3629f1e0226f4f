//! `dq-admittance replay` on real session logs: the daemon (`dq-admittance run`) against the
//! emulator in lockstep writes a log, then the replay reads it back as a separate process.

use crate::daemon_common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use daemon_common::{EXE, Rig, RigOptions, f, u};
use telemetry::{CycleRecord, LogItem};

const LONG: Duration = Duration::from_secs(300);

/// Runs `dq-admittance replay ARGS`; returns (exit code, stdout, stderr).
fn replay(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(EXE)
        .arg("replay")
        .args(args)
        .output()
        .expect("running dq-admittance replay");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The log files of a folder, in session order.
fn parts(dir: &Path) -> Vec<PathBuf> {
    telemetry::naming::list_log_files(dir).unwrap()
}

/// Every cycle record of `files`, in order.
fn records(files: &[PathBuf]) -> Vec<CycleRecord> {
    let mut out = Vec::new();
    for f in files {
        let (items, _) = telemetry::read_all(f).unwrap();
        out.extend(items.into_iter().filter_map(|i| match i {
            LogItem::Cycle(c) => Some(c),
            _ => None,
        }));
    }
    out
}

/// A fresh folder under the target's test scratch space (kept for a look after a failure).
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("replay_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn copy_logs(from: &Path, to: &Path) {
    for f in parts(from) {
        std::fs::copy(&f, to.join(f.file_name().unwrap())).unwrap();
    }
}

/// The push-release session (24 s of KRC time, 8 N along x from 1 s to 21 s), rotated into
/// 1 MiB parts; shared by the tests below, run once.
fn push_session() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let rotate = |t: String| t.replace("rotate_size_mb = 256", "rotate_size_mb = 1");
        let mut rig = Rig::start(RigOptions {
            scenario: "push-release",
            duration_s: Some(24.0),
            stanford: false,
            realtime_1ms: false,
            realtime_5ms: false,
            edit: &rotate,
            emulator_toml: "",
            journal: None,
        });
        let t0 = Instant::now();
        while rig.emulator.running() {
            assert!(t0.elapsed() < LONG, "emulator did not finish");
            std::thread::sleep(Duration::from_millis(20));
        }
        rig.signal("TERM");
        assert!(rig.wait_exit(Duration::from_secs(60)).success());
        let dir = scratch("push");
        copy_logs(&rig.dir.path().join("logs"), &dir);
        dir
    })
}

/// `(first, last)` from the summary line `cycles: N (first A, last B), ...`; and N.
fn summary_cycles(stdout: &str) -> (u64, u64, u64) {
    let line = stdout
        .lines()
        .find(|l| l.starts_with("cycles:"))
        .unwrap_or_else(|| panic!("no cycles line in {stdout}"));
    let nums: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect();
    (nums[0], nums[1], nums[2])
}

/// Nearest-rank percentile, µs with one decimal as the summary prints it.
fn percentile_us(sorted: &[u32], p: f64) -> String {
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    format!("{:.1} us", f64::from(sorted[i - 1]) / 1000.0)
}

#[test]
fn summary_matches_the_log_and_follows_the_parts() {
    let dir = push_session();
    let files = parts(dir);
    assert!(files.len() >= 2, "no rotation: {files:?}");
    let recs = records(&files);
    let (code, out, err) = replay(&[s(&files[0])]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(err.is_empty(), "stderr not quiet when piped: {err}");
    assert!(
        out.contains(&format!("files:            {}", files.len())) && out.contains("followed"),
        "{out}"
    );
    let (n, first, last) = summary_cycles(&out);
    assert_eq!(n, recs.len() as u64, "{out}");
    assert_eq!(
        (first, last),
        (1, recs.len() as u64),
        "every cycle present: {out}"
    );
    let command = recs
        .iter()
        .filter(|r| r.output.status_flags & 1 != 0)
        .count();
    assert!(
        out.contains(&format!("{command} in command mode, 0 missing")),
        "{out}"
    );
    let mut lat: Vec<u32> = recs.iter().map(|r| r.timing.receive_to_send_ns).collect();
    lat.sort_unstable();
    for (p, name) in [(0.5, "p50"), (0.99, "p99"), (0.999, "p99.9"), (1.0, "max")] {
        let want = format!("{name} {}", percentile_us(&lat, p));
        assert!(out.contains(&want), "{want} not in {out}");
    }
    assert!(out.contains("faults:           none"), "{out}");
    assert!(out.contains("monitor -> command at cycle"), "{out}");
    assert!(out.contains("log drops:        0"), "{out}");
    // A later part alone: the summary works and says which part it is; --verify refuses.
    let (code, out, _) = replay(&[s(&files[1])]);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("part 1 of session"), "{out}");
    let (code, out, err) = replay(&["--verify", s(&files[1])]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(
        err.contains("needs the session from its first part"),
        "{err}"
    );
}

#[test]
fn verify_passes_on_the_whole_session() {
    let dir = push_session();
    let files = parts(dir);
    let n = records(&files).len();
    let (code, out, err) = replay(&["--verify", "--quiet", s(&files[0])]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains(&format!("verified {n} cycles bit-exact")),
        "{out}"
    );
}

/// Rewrites `from` into `to` with the mcap crate, record for record, passing each cycle
/// record through `alter`.
fn rewrite(from: &Path, to: &Path, alter: &dyn Fn(&mut CycleRecord)) {
    rewrite_with(from, to, alter, &|_| {});
}

/// [`rewrite`], also passing each `/lwr/events` event through `alter_event`.
fn rewrite_with(
    from: &Path,
    to: &Path,
    alter: &dyn Fn(&mut CycleRecord),
    alter_event: &dyn Fn(&mut telemetry::Event),
) {
    use mcap::records::Record;
    let bytes = std::fs::read(from).unwrap();
    let file = std::io::BufWriter::new(std::fs::File::create(to).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(file)
        .unwrap();
    let mut schemas = std::collections::HashMap::new();
    let mut channels = std::collections::HashMap::new();
    let mut controller_state = None;
    let mut events = None;
    for record in mcap::read::ChunkFlattener::new(&bytes).unwrap() {
        match record.unwrap() {
            Record::Schema { header, data } => {
                let id = w.add_schema(&header.name, &header.encoding, &data).unwrap();
                schemas.insert(header.id, id);
            }
            Record::Channel(ch) => {
                let id = w
                    .add_channel(
                        schemas[&ch.schema_id],
                        &ch.topic,
                        &ch.message_encoding,
                        &ch.metadata,
                    )
                    .unwrap();
                if ch.topic == telemetry::schemas::TOPIC_CONTROLLER_STATE {
                    controller_state = Some(ch.id);
                }
                if ch.topic == telemetry::schemas::TOPIC_EVENTS {
                    events = Some(ch.id);
                }
                channels.insert(ch.id, id);
            }
            Record::Message { header, data } => {
                let out = mcap::records::MessageHeader {
                    channel_id: channels[&header.channel_id],
                    ..header
                };
                if Some(header.channel_id) == controller_state {
                    let mut rec = telemetry::messages::decode_controller_state(&data).unwrap();
                    alter(&mut rec);
                    let mut buf = Vec::new();
                    telemetry::messages::controller_state(&mut buf, &rec);
                    w.write_to_known_channel(&out, &buf).unwrap();
                } else if Some(header.channel_id) == events {
                    let mut ev = telemetry::messages::decode_event(&data).unwrap();
                    alter_event(&mut ev);
                    let mut buf = Vec::new();
                    telemetry::messages::event(&mut buf, &ev);
                    w.write_to_known_channel(&out, &buf).unwrap();
                } else {
                    w.write_to_known_channel(&out, &data).unwrap();
                }
            }
            Record::Metadata(m) => w.write_metadata(&m).unwrap(),
            _ => {}
        }
    }
    w.finish().unwrap();
}

#[test]
fn verify_names_the_cycle_whose_measured_joint_was_altered() {
    let dir = push_session();
    let files = parts(dir);
    let recs = records(&files);
    // A command-mode cycle in the middle of the session (in a later part when rotated).
    let target = recs
        .iter()
        .skip(recs.len() / 2)
        .find(|r| r.output.status_flags & 1 != 0)
        .expect("a command-mode cycle")
        .cycle;
    let altered = scratch("altered");
    for f in &files {
        rewrite(f, &altered.join(f.file_name().unwrap()), &|r| {
            if r.cycle == target {
                r.fri.msr_jnt_pos[1] += 1e-4;
            }
        });
    }
    let altered_files = parts(&altered);
    // The rewrite itself is faithful: the same records, but the one.
    let back = records(&altered_files);
    assert_eq!(back.len(), recs.len());
    let (code, out, err) = replay(&["--verify", s(&altered_files[0])]);
    assert_eq!(code, 1, "{out}{err}");
    assert!(
        out.contains(&format!("verify FAILED at cycle {target} ("))
            && out.contains(&format!("cycle {target}: joint command differs at joint")),
        "cycle {target} not named: {out}"
    );
    assert!(out.contains("replayed") && out.contains("logged") && out.contains("difference"));
}

#[test]
fn truncated_copy_reads_says_what_it_recovered_and_verifies_its_prefix() {
    let dir = push_session();
    let first = &parts(dir)[0];
    let bytes = std::fs::read(first).unwrap();
    let cut_dir = scratch("truncated");
    let cut = cut_dir.join(first.file_name().unwrap());
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 5]).unwrap();
    let (items, report) = telemetry::read_all(&cut).unwrap();
    assert!(!report.complete);
    let cycles = items
        .iter()
        .filter(|i| matches!(i, LogItem::Cycle(_)))
        .count() as u64;
    assert!(cycles > 100, "{report:?}");
    let (code, out, err) = replay(&["--verify", s(&cut)]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains(&format!(
            "TRUNCATED: recovered {} of {} bytes",
            report.readable_bytes, report.file_bytes
        )),
        "{out}"
    );
    assert_eq!(summary_cycles(&out), (cycles, 1, cycles), "{out}");
    assert!(
        out.contains(&format!("verified {cycles} cycles bit-exact")),
        "{out}"
    );
    // Nothing readable at all: a clear error, exit 2.
    let empty = cut_dir.join("empty.mcap");
    std::fs::write(&empty, &bytes[..20]).unwrap();
    let (code, _, err) = replay(&[s(&empty)]);
    assert_eq!(code, 2);
    assert!(
        err.contains("empty.mcap") && err.contains("nothing readable"),
        "{err}"
    );
}

/// Mean of column `column` over the rows of a what-if run with KRC time in `window` and
/// `active = 1`.
fn mean_of(csv: &Path, column: &str, window: std::ops::Range<f64>) -> f64 {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (t, active, d) = (
        col("krc_time_s").unwrap(),
        col("active").unwrap(),
        col(column).unwrap(),
    );
    let values: Vec<f64> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[active] == "1")
        .filter(|c| window.contains(&c[t].parse::<f64>().unwrap()))
        .map(|c| c[d].parse().unwrap())
        .collect();
    assert!(values.len() > 200, "{} samples in {window:?}", values.len());
    values.iter().sum::<f64>() / values.len() as f64
}

#[test]
fn what_if_with_double_stiffness_settles_at_half_the_displacement() {
    let dir = push_session();
    let first = &parts(dir)[0];
    let work = scratch("what-if");
    let other = work.join("stiff.toml");
    let text = daemon_common::config_text(&work).replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 160.0",
    );
    std::fs::write(&other, text).unwrap();
    let runs = work.join("runs");
    let (code, out, err) = replay(&[
        s(first),
        "--quiet",
        "--config",
        s(&other),
        "--write-runs",
        s(&runs),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("ASSUMED NOT TO DEPEND ON THE MOTION"), "{out}");
    assert!(
        out.contains("largest displacement") && out.contains("inner effort"),
        "{out}"
    );
    // Settled under the 8 N push (B/K = 3.75 s at K = 80; the release ramp starts at 20.5 s).
    let window = 19.0..20.4;
    let logged = mean_of(
        &runs.join("run-logged.csv"),
        "displacement_m",
        window.clone(),
    );
    let stiff = mean_of(
        &runs.join("run-other.csv"),
        "displacement_m",
        window.clone(),
    );
    assert!(
        (stiff / logged - 0.5).abs() <= 0.05 * 0.5,
        "K = 160: {stiff} m, K = 80: {logged} m (ratio {})",
        stiff / logged
    );
    // F/K with the logged conditioned force (base-frame fx, N) within 5 %.
    let fx: Vec<f64> = records(&parts(dir))
        .iter()
        .filter(|r| window.contains(&f64::from(r.fri.timestamp)))
        .map(|r| r.sensor.wrench[0])
        .collect();
    assert!(fx.len() > 200, "{} samples in {window:?}", fx.len());
    let predicted = fx.iter().sum::<f64>() / fx.len() as f64 / 80.0;
    assert!(
        (logged - predicted).abs() <= 0.05 * predicted,
        "{logged} m vs F/K = {predicted} m"
    );
}

#[test]
fn csv_and_plot_exports_point_to_the_lab_tools() {
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/lockstep-push-release-1s.mcap"
    );
    let (code, out, err) = replay(&[fixture, "--csv", "x.csv"]);
    assert_eq!(code, 2, "{out}{err}");
    assert!(err.contains("dq-lab replay"), "{err}");
    assert!(!Path::new("x.csv").exists());
}

/// A SIGHUP with new stiffness and a tare request during a push: the gains come from the
/// logged config snapshot and are ramped at the logged boundary, the tare too; bit-exact.
#[test]
fn a_session_with_a_reload_and_a_tare_verifies_bit_exact() {
    let scenarios = tempfile::tempdir().unwrap();
    let mut rig = daemon_common::start_long_push(scenarios.path());
    let krc_t = |s: &serde_json::Value| f(&s["krc_time_s"]);
    rig.wait_for("pushed", LONG, |s| krc_t(s) > 3.0);
    let text = rig.config_text.replace(
        "stiffness_translation = 80.0",
        "stiffness_translation = 160.0",
    );
    rig.reload_with(&text);
    let applied = rig.wait_for("reload", LONG, |s| u(&s["gain_updates"]) == 1);
    let reply = rig.request("tare").expect("no reply to tare");
    assert_eq!(reply["ok"], true, "{reply}");
    rig.wait_for("the tare", LONG, |s| u(&s["tares"]) >= 1);
    rig.wait_for("a while after", LONG, |s| krc_t(s) > krc_t(&applied) + 2.0);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(120)).success());
    let files = parts(&rig.dir.path().join("logs"));
    let n = records(&files).len();
    let (code, out, err) = replay(&["--verify", s(&files[0])]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("reloads:          1 accepted"), "{out}");
    assert!(out.contains("gains applied after cycle"), "{out}");
    assert!(
        out.contains("tares:            1 done; requested after cycle"),
        "{out}"
    );
    assert!(out.contains("config snapshots: 2 distinct"), "{out}");
    assert!(
        out.contains(&format!("verified {n} cycles bit-exact")),
        "{out}"
    );
    // The boundary matters: the same gains one cycle late are not the logged session.
    let late = tempfile::tempdir().unwrap();
    for f in &files {
        let to = late.path().join(f.file_name().unwrap());
        rewrite_with(f, &to, &|_| {}, &|ev| {
            if let telemetry::EventKind::GainsApplied { after_cycles, .. } = &mut ev.kind {
                *after_cycles += 1;
            }
        });
    }
    let late_files = parts(late.path());
    let mut boundary = None;
    for f in &late_files {
        for item in telemetry::read_all(f).unwrap().0 {
            if let LogItem::Event(ev) = item
                && let telemetry::EventKind::GainsApplied { after_cycles, .. } = ev.kind
            {
                boundary = Some(after_cycles);
            }
        }
    }
    let boundary = boundary.expect("no GainsApplied event");
    let (code, out, _) = replay(&["--verify", "--quiet", s(&late_files[0])]);
    assert_eq!(code, 1, "{out}");
    // Applied after `boundary` cycles instead of `boundary - 1`: cycle `boundary` differs.
    assert!(
        out.contains(&format!("verify FAILED at cycle {boundary} (")),
        "not at the shifted boundary {boundary}: {out}"
    );

    // The tare request lost by the RT thread (its event channel full), as the log then has
    // it: no request, an `EventsLost` report in its place. The replay says it cannot verify
    // past it, and why, instead of calling the difference a mismatch of the code.
    let lost = tempfile::tempdir().unwrap();
    for f in &files {
        let to = lost.path().join(f.file_name().unwrap());
        rewrite_with(f, &to, &|_| {}, &|ev| {
            if let telemetry::EventKind::TareRequested { .. } = ev.kind {
                ev.kind = telemetry::EventKind::EventsLost { lost: 1, total: 1 };
            }
        });
    }
    let lost_files = parts(lost.path());
    let (code, out, _) = replay(&["--verify", s(&lost_files[0])]);
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("events lost:      1 before the logger (first reported at cycle"),
        "{out}"
    );
    assert!(
        out.contains("cannot verify cycle") && out.contains("lost 1 events before the logger"),
        "{out}"
    );
}

/// `replay --verify` on the first part in `logs`: exit 0 and every cycle bit-exact.
fn assert_verifies(logs: &Path) -> String {
    let files = parts(logs);
    let n = records(&files).len();
    let (code, out, err) = replay(&["--verify", s(&files[0])]);
    assert_eq!(code, 0, "{out}{err}");
    assert!(
        out.contains(&format!("verified {n} cycles bit-exact")),
        "{out}"
    );
    out
}

/// Runs the emulator's scenario to its end, then stops the daemon.
fn run_to_end(options: RigOptions<'_>) -> Rig {
    let mut rig = Rig::start(options);
    let t0 = Instant::now();
    while rig.emulator.running() {
        assert!(t0.elapsed() < LONG, "emulator did not finish");
        std::thread::sleep(Duration::from_millis(20));
    }
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(120)).success());
    rig
}

/// The Stanford handshake (command mode requested by the daemon, left on SIGTERM) reads the
/// KRL exchange of every measurement: replayed from the logged `krl_int`.
#[test]
fn a_stanford_krl_session_verifies_bit_exact() {
    let rig = run_to_end(RigOptions {
        scenario: "push-release",
        duration_s: Some(6.0),
        stanford: true,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &daemon_common::no_change,
        emulator_toml: "",
        journal: None,
    });
    let out = assert_verifies(&rig.dir.path().join("logs"));
    assert!(out.contains("monitor -> command at cycle"), "{out}");
}

/// Lost and corrupted FRI and RDT datagrams: gaps in the FRI and the RDT sequences; all of it
/// is in the record, so the replay follows.
#[test]
fn a_session_with_packet_loss_verifies_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("mild-faults.toml");
    std::fs::write(
        &path,
        "name = \"mild\"\n[faults]\nfri_loss_rate = 0.004\nfri_corrupt_rate = 0.004\nnetft_loss_rate = 0.02\nnetft_corrupt_rate = 0.01\n[[world.wrench]]\nstart_s = 1.0\nend_s = 5.0\nramp_s = 0.5\nforce_n = [5.0, 0.0, 0.0]\n",
    )
    .unwrap();
    let rig = run_to_end(RigOptions {
        scenario: path.to_str().unwrap(),
        duration_s: Some(6.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &daemon_common::no_change,
        emulator_toml: "",
        journal: None,
    });
    let out = assert_verifies(&rig.dir.path().join("logs"));
    // About 2 % of ~6000 RDT records lost: the replay followed the sequence gaps.
    assert!(!out.contains("sensor:           0 records lost"), "{out}");
}

/// A force fault (hold), then `clear-fault` (bumpless restart from the measured pose).
#[test]
fn a_session_with_a_fault_and_a_clear_fault_verifies_bit_exact() {
    let scenarios = tempfile::tempdir().unwrap();
    let scenario = daemon_common::write_scenario(
        scenarios.path(),
        "shove",
        "name = \"shove\"\n[[world.wrench]]\nstart_s = 2.0\nend_s = 2.5\nforce_n = [60.0, 0.0, 0.0]\n",
    );
    let limit = |t: String| t.replace("max_force_n = 80.0", "max_force_n = 40.0");
    let mut rig = Rig::start(RigOptions {
        scenario: &scenario,
        duration_s: Some(2000.0),
        stanford: false,
        realtime_1ms: false,
        realtime_5ms: false,
        edit: &limit,
        emulator_toml: "",
        journal: None,
    });
    let krc_t = |s: &serde_json::Value| f(&s["krc_time_s"]);
    rig.wait_for("the fault", LONG, |s| {
        s["state"] == "fault" && krc_t(s) > 3.0
    });
    let reply = rig.request("clear-fault").expect("no reply to clear-fault");
    assert_eq!(reply["ok"], true, "{reply}");
    let resumed = rig.wait_for("resumed", LONG, |s| s["state"] == "commanding");
    rig.wait_for("a while after", LONG, |s| krc_t(s) > krc_t(&resumed) + 1.0);
    rig.signal("TERM");
    assert!(rig.wait_exit(Duration::from_secs(120)).success());
    let out = assert_verifies(&rig.dir.path().join("logs"));
    assert!(out.contains("faults:           force at cycle"), "{out}");
    assert!(out.contains("clear-fault after cycle"), "{out}");
}
