//! `dq-admittance status`, `tare` and `clear-fault`: requests on the control socket.

use std::path::PathBuf;
use std::process::ExitCode;

use dq_admittance::outln;
use dq_admittance::output;
use dq_admittance::side::control_socket::request_value;
use serde_json::Value;

/// Where the control socket is.
#[derive(Debug, clap::Args)]
pub(crate) struct SocketArgs {
    /// Control socket (default: `control_socket.path` of --config).
    #[arg(long, value_name = "PATH")]
    socket: Option<PathBuf>,
    /// Configuration file to take the socket path from.
    #[arg(long, value_name = "PATH", default_value = super::run::DEFAULT_CONFIG)]
    config: PathBuf,
    /// Print the raw JSON reply.
    #[arg(long)]
    json: bool,
}

/// The socket of `args`: `--socket`, else the config's `control_socket.path`.
pub(crate) fn socket_path(args: &SocketArgs) -> Result<PathBuf, String> {
    if let Some(p) = &args.socket {
        return Ok(p.clone());
    }
    use dq_admittance::config::Config;
    // A file with an error elsewhere (an edit the daemon refused on reload, with the old
    // settings kept) must not keep the operator from asking the daemon: only the socket's
    // path is needed, as long as it is there and absolute.
    Config::load(&args.config)
        .map(|c| c.control_socket.path)
        .or_else(|e| {
            Config::read_text(&args.config)
                .ok()
                .and_then(|text| text.parse::<toml::Table>().ok())
                .and_then(|t| {
                    Some(PathBuf::from(
                        t.get("control_socket")?.get("path")?.as_str()?,
                    ))
                })
                .filter(|p| p.is_absolute())
                .ok_or_else(|| format!("{e}\n(use --socket PATH)"))
        })
}

/// Sends `cmd` and prints the reply.
pub(crate) fn run(args: &SocketArgs, cmd: &str) -> ExitCode {
    run_request(args, &serde_json::json!({"cmd": cmd}))
}

/// Sends `request` and prints the reply; 0 when it was accepted.
pub(crate) fn run_request(args: &SocketArgs, request: &Value) -> ExitCode {
    match send(args, request) {
        Ok(reply) if reply.get("ok").and_then(Value::as_bool) == Some(true) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::FAILURE,
        Err(code) => code,
    }
}

/// Sends `request`, prints the reply (the error on stderr) and returns it; `Err` with the
/// exit status when there is no reply to act on.
pub(crate) fn send(args: &SocketArgs, request: &Value) -> Result<Value, ExitCode> {
    let path = match socket_path(args) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("dq-admittance: {e}");
            return Err(ExitCode::from(super::EXIT_BAD_INPUT));
        }
    };
    let reply = match request_value(&path, request) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("dq-admittance: {e:#}");
            return Err(ExitCode::from(super::EXIT_IO));
        }
    };
    let printed = if args.json {
        outln!("{reply}")
    } else if let Some(status) = reply.get("status") {
        print_status(status)
    } else if let Some(m) = reply.get("message").and_then(Value::as_str) {
        outln!("{m}")
    } else {
        if let Some(e) = reply.get("error").and_then(Value::as_str) {
            eprintln!("dq-admittance: {e}");
        }
        Ok(())
    };
    if let Err(e) = printed {
        return Err(output::exit_after(&e, "dq-admittance"));
    }
    Ok(reply)
}

/// A value as the operator reads it: a string without its JSON quotes, anything else as JSON.
fn text(v: &Value) -> String {
    v.as_str().map_or_else(|| v.to_string(), str::to_owned)
}

fn print_status(s: &Value) -> std::io::Result<()> {
    let g = |k: &str| s.get(k).cloned().unwrap_or(Value::Null);
    let t = |k: &str| text(&g(k));
    let lat = g("latency_us");
    let robot = g("robot");
    if robot["silent"] == Value::Bool(true) {
        outln!(
            "state:            robot silent for {:.1} s (last state {})",
            robot["silent_for_s"].as_f64().unwrap_or(0.0),
            t("state")
        )?;
        outln!(
            "robot:            silent for {:.1} s ({} silences so far)",
            robot["silent_for_s"].as_f64().unwrap_or(0.0),
            robot["silences"]
        )?;
        outln!(
            "FRI:              {} quality {} (last known, {:.1} s ago)",
            t("fri_state"),
            t("fri_quality"),
            robot["last_measurement_age_ms"].as_f64().unwrap_or(0.0) / 1e3
        )?;
    } else {
        match s["waiting"].get("text").and_then(Value::as_str) {
            Some(text) => outln!("state:            {text}")?,
            None => outln!("state:            {}", t("state"))?,
        }
        outln!(
            "FRI:              {} quality {}",
            t("fri_state"),
            t("fri_quality")
        )?;
    }
    let sensor = g("sensor");
    let record_age = match sensor["last_record_age_ms"].as_f64() {
        Some(ms) => format!("last record {ms:.1} ms ago"),
        None => "no record yet".to_owned(),
    };
    if sensor["state"] == "waiting" {
        outln!(
            "sensor:           waiting for {:.1} s, {} start requests sent, {record_age}",
            sensor["waiting_for_s"].as_f64().unwrap_or(0.0),
            sensor["start_requests"]
        )?;
    } else {
        outln!(
            "sensor:           streaming, {record_age}, {} start requests, {} stream restarts",
            sensor["start_requests"],
            sensor["stream_restarts"]
        )?;
    }
    if let Some(Value::String(a)) = s.get("fri_bind") {
        outln!("FRI socket:       {a}")?;
    }
    outln!(
        "FRI sequence:     {} resyncs, {} stray measurements",
        g("fri_resyncs"),
        g("stray_measurements")
    )?;
    match s.get("fault") {
        Some(Value::Null) | None => outln!("fault:            none")?,
        Some(f) => outln!("fault:            {f}")?,
    }
    outln!(
        "cycles:           {} ({} in command mode)",
        g("cycles"),
        g("command_cycles")
    )?;
    outln!(
        "latency (us):     p50 {} p99 {} p99.9 {} max {} (answer {})",
        lat["p50"],
        lat["p99"],
        lat["p99_9"],
        lat["max"],
        t("answer")
    )?;
    outln!("deadline misses:  {}", g("deadline_misses"))?;
    outln!(
        "measurements:     {} lost, {} receive timeouts",
        g("lost_measurements"),
        g("receive_timeouts")
    )?;
    outln!("sensor losses:    {}", g("sensor_losses"))?;
    outln!("tares:            {}", g("tares"))?;
    outln!(
        "log drops:        {} cycle records, {} events",
        g("log_drops"),
        g("events_dropped")
    )?;
    print_log_files(&g("log_files"))?;
    match s.get("log_error") {
        Some(Value::String(e)) => outln!("log error:        {e}")?,
        _ => outln!("log error:        none")?,
    }
    outln!("diagnostics lost: {}", g("diagnostics_dropped"))?;
    let live = g("live");
    match (&live["url"], &live["error"]) {
        (Value::String(url), _) => outln!(
            "live view:        {url}, {} clients ({} connections), {} published, {} dropped",
            live["clients"],
            live["connections"],
            live["published"],
            live["dropped"]
        )?,
        (_, Value::String(e)) => outln!("live view:        off: {e}")?,
        _ => outln!("live view:        off")?,
    }
    let sock = g("control_socket");
    outln!(
        "control socket:   {} open, {} refused, {} accept errors, {} oversized, {} idle closed, {} stalled, {} evicted, {} in operator places",
        sock["open"],
        sock["refused"],
        sock["accept_errors"],
        sock["oversized"],
        sock["idle_closed"],
        sock["stalled"],
        sock["evicted"],
        sock["operator_places"]
    )?;
    outln!(
        "ignored:          {} foreign / {} malformed FRI, {} foreign / {} malformed RDT",
        g("foreign_fri"),
        g("malformed_fri"),
        g("foreign_netft"),
        g("malformed_netft")
    )?;
    print_untrusted(&g("untrusted"))?;
    print_motion(&g("motion"))?;
    outln!("gains:            {}", g("gains"))?;
    if let Some(r) = s.get("last_reload").filter(|r| !r.is_null()) {
        outln!("last reload:      {r}")?;
    }
    Ok(())
}

/// The motion of the desired pose and the streamed reference.
fn print_motion(m: &Value) -> std::io::Result<()> {
    let target = m["target_m"]
        .as_array()
        .map(|v| {
            let mm: Vec<String> = v
                .iter()
                .map(|x| format!("{:.4}", x.as_f64().unwrap_or(f64::NAN)))
                .collect();
            mm.join(", ")
        })
        .unwrap_or_default();
    let source = text(&m["source"]);
    match m["activity"].as_str() {
        Some("moving") => outln!(
            "motion:           {source} {} to [{target}] m, {:.0} % ({:.2} s left)",
            m["id"],
            m["progress"].as_f64().unwrap_or(0.0) * 100.0,
            m["time_left_s"].as_f64().unwrap_or(0.0)
        )?,
        Some("streaming") => outln!("motion:           streaming, target [{target}] m")?,
        Some("stopping") if m["source"].is_null() => outln!("motion:           stopping")?,
        Some("stopping") => outln!("motion:           stopping ({source})")?,
        _ => outln!(
            "motion:           idle ({} plans finished, {} refused by the RT thread, {} ended by a fault)",
            m["plans_finished"],
            m["plans_refused_by_rt"],
            m["ended_by_fault"]
        )?,
    }
    let st = &m["stream"];
    let sum = |v: &Value| -> u64 {
        v.as_object()
            .map(|r| r.values().filter_map(Value::as_u64).sum())
            .unwrap_or(0)
    };
    // The receiver's refusals and the RT thread's.
    let refused = sum(&st["refused"]) + sum(&st["refused_by_rt"]);
    let listening = match (st["listening"].as_str(), st["error"].as_str()) {
        (Some(a), _) => format!("udp {a}"),
        (None, Some(e)) => format!("not listening ({e})"),
        (None, None) => "off".to_owned(),
    };
    outln!(
        "stream:           {listening}; {} Hz from {}, {} taken, {} refused{}",
        st["rate_hz"],
        st["sender"].as_str().unwrap_or("nobody"),
        st["taken"],
        refused,
        st["last_refusal"]
            .as_str()
            .map(|r| format!(" (last: {r})"))
            .unwrap_or_default()
    )
}

/// What the checks of untrusted input found: foreign senders, stalls, pacing, clock steps.
fn print_untrusted(u: &Value) -> std::io::Result<()> {
    let senders = u["foreign_senders"]
        .as_array()
        .map(Vec::as_slice)
        .unwrap_or_default();
    if senders.is_empty() {
        outln!("foreign senders:  none")?;
    } else {
        let listed: Vec<String> = senders
            .iter()
            .map(|e| format!("{} ({} datagrams)", text(&e["address"]), e["datagrams"]))
            .collect();
        outln!(
            "foreign senders:  {} (+{} from others)",
            listed.join(", "),
            u["foreign_unlisted"]
        )?;
    }
    match u.get("last_stall").filter(|v| !v.is_null()) {
        Some(l) => outln!(
            "stalls:           {}, the last {} ms before cycle {} ({} cycles unanswered)",
            u["stalls"],
            l["gap_ms"],
            l["before_cycle"],
            l["missed_cycles"]
        )?,
        None => outln!("stalls:           none")?,
    }
    outln!(
        "arrivals:         pacing {}, {} early, {} late",
        text(&u["pacing"]),
        u["early_arrivals"],
        u["late_arrivals"]
    )?;
    match u["last_clock_step_s"].as_f64() {
        Some(step) => outln!(
            "wall clock:       stepped {} times, the last by {step:+.3} s",
            u["clock_steps"]
        ),
        None => outln!("wall clock:       no step seen"),
    }
}

/// Every file of the session's log, one per line (`none` without a log).
fn print_log_files(files: &Value) -> std::io::Result<()> {
    let files = files.as_array().map(Vec::as_slice).unwrap_or_default();
    match files.split_first() {
        None => outln!("log files:        none"),
        Some((first, rest)) => {
            outln!("log files:        {}", text(first))?;
            for f in rest {
                outln!("                  {}", text(f))?;
            }
            Ok(())
        }
    }
}
