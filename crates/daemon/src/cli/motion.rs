//! `dq-admittance move`, `trajectory` and `stop`: motions of the desired pose, sent on the
//! control socket; the daemon checks and dry-runs them and says why when it refuses.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use dq_admittance::plan::{Frame, MotionRequest, RequestSource, RequestWaypoint};
use dq_admittance::side::control_socket::request_value;
use dq_admittance::waypoint_file;
use serde_json::{Value, json};

use super::status::{SocketArgs, send, socket_path};

/// `move`.
#[derive(Debug, clap::Args)]
pub(crate) struct MoveArgs {
    /// Target pose: X,Y,Z in m, optionally with the rotation QW,QX,QY,QZ (else the current).
    #[arg(
        long,
        value_name = "X,Y,Z[,QW,QX,QY,QZ]",
        allow_hyphen_values = true,
        conflicts_with = "by",
        required_unless_present = "by"
    )]
    to: Option<String>,
    /// Displacement from the current desired pose: DX,DY,DZ in m, optionally a rotation.
    #[arg(
        long,
        value_name = "DX,DY,DZ[,QW,QX,QY,QZ]",
        allow_hyphen_values = true
    )]
    by: Option<String>,
    /// Frame of the pose: the robot base, or the tool frame of the current desired pose.
    #[arg(long, value_enum, default_value = "base")]
    frame: FrameArg,
    /// Duration, s (default: as short as the configured speeds and accelerations allow).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    duration: Option<f64>,
    #[command(flatten)]
    common: MotionArgs,
}

/// `trajectory`.
#[derive(Debug, clap::Args)]
pub(crate) struct TrajectoryArgs {
    /// Waypoints, CSV (`time_s,x,y,z[,qw,qx,qy,qz]`) or TOML (`[[waypoint]]`), validated
    /// whole before anything moves.
    #[arg(value_name = "FILE")]
    file: PathBuf,
    #[command(flatten)]
    common: MotionArgs,
}

/// What `move` and `trajectory` share.
#[derive(Debug, clap::Args)]
pub(crate) struct MotionArgs {
    /// Replace a running motion (it brakes to rest first, then this one starts).
    #[arg(long)]
    replace: bool,
    /// Return when the motion has ended (exit 1 if it did not reach its target).
    #[arg(long)]
    wait: bool,
    #[command(flatten)]
    socket: SocketArgs,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum FrameArg {
    Base,
    Tool,
}

fn numbers(text: &str, what: &str) -> Result<RequestWaypoint, String> {
    let values: Result<Vec<f64>, _> = text.split(',').map(|v| v.trim().parse::<f64>()).collect();
    let values = values.map_err(|_| format!("{what}: `{text}` is not a list of numbers"))?;
    match values.as_slice() {
        [x, y, z] => Ok(RequestWaypoint {
            line: None,
            time_s: None,
            translation_m: [*x, *y, *z],
            rotation: None,
        }),
        [x, y, z, qw, qx, qy, qz] => Ok(RequestWaypoint {
            line: None,
            time_s: None,
            translation_m: [*x, *y, *z],
            rotation: Some([*qw, *qx, *qy, *qz]),
        }),
        v => Err(format!(
            "{what}: {} numbers given; give X,Y,Z or X,Y,Z,QW,QX,QY,QZ",
            v.len()
        )),
    }
}

/// Runs `move`.
pub(crate) fn run_move(args: &MoveArgs) -> ExitCode {
    let (text, what, relative) = match (&args.to, &args.by) {
        (Some(t), _) => (t, "--to", false),
        (None, Some(b)) => (b, "--by", true),
        // clap requires one of them.
        (None, None) => return bad_input("give --to or --by"),
    };
    let mut waypoint = match numbers(text, what) {
        Ok(w) => w,
        Err(e) => return bad_input(&e),
    };
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return bad_input(&format!(
                "--duration: {d} is not a positive number of seconds"
            ));
        }
        waypoint.time_s = Some(d);
    }
    let request = MotionRequest {
        source: RequestSource::Move,
        frame: match args.frame {
            FrameArg::Base => Frame::Base,
            FrameArg::Tool => Frame::Tool,
        },
        relative,
        waypoints: vec![waypoint],
        replace: args.common.replace,
    };
    send_motion(&args.common, "move", &request)
}

/// Runs `trajectory`.
pub(crate) fn run_trajectory(args: &TrajectoryArgs) -> ExitCode {
    let file = match waypoint_file::read_waypoint_file(&args.file) {
        Ok(f) => f,
        Err(e) => return bad_input(&e.to_string()),
    };
    let request = MotionRequest {
        source: RequestSource::Trajectory,
        frame: match file.frame {
            waypoint_file::Frame::Base => Frame::Base,
            waypoint_file::Frame::Tool => Frame::Tool,
        },
        relative: false,
        waypoints: file
            .waypoints
            .iter()
            .map(|w| RequestWaypoint {
                line: Some(w.line),
                time_s: w.time_s,
                translation_m: w.translation_m,
                rotation: w.rotation,
            })
            .collect(),
        replace: args.common.replace,
    };
    send_motion(&args.common, "trajectory", &request)
}

/// Runs `stop`.
pub(crate) fn run_stop(args: &SocketArgs) -> ExitCode {
    super::status::run(args, "stop")
}

fn send_motion(args: &MotionArgs, cmd: &str, request: &MotionRequest) -> ExitCode {
    let Ok(motion) = serde_json::to_value(request) else {
        return bad_input("the request cannot be encoded");
    };
    let reply = match send(&args.socket, &json!({"cmd": cmd, "motion": motion})) {
        Ok(r) => r,
        Err(code) => return code,
    };
    if reply.get("ok").and_then(Value::as_bool) != Some(true) {
        return ExitCode::FAILURE;
    }
    if !args.wait {
        return ExitCode::SUCCESS;
    }
    let id = reply.get("id").and_then(Value::as_u64).unwrap_or(0);
    let duration = reply
        .get("duration_s")
        .and_then(Value::as_f64)
        .unwrap_or(0.0);
    wait_for(&args.socket, id, duration)
}

/// Polls the status until plan `id` has ended: 0 when it reached its target, 1 when a
/// fault, a stop or another motion ended it first.
fn wait_for(args: &SocketArgs, id: u64, duration_s: f64) -> ExitCode {
    let Ok(path) = socket_path(args) else {
        return ExitCode::from(super::EXIT_BAD_INPUT);
    };
    // The plan, a brake before it (replacing) and a margin.
    let deadline = Instant::now() + Duration::from_secs_f64(duration_s + 30.0);
    // The daemon gone for a second (it stopped, or its socket did): no use waiting on.
    let mut unanswered = 0;
    while Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
        let status = match request_value(&path, &json!({"cmd": "status"})) {
            Ok(r) => {
                unanswered = 0;
                r
            }
            Err(e) => {
                unanswered += 1;
                if unanswered >= 20 {
                    eprintln!("dq-admittance: motion {id}: the daemon stopped answering: {e:#}");
                    return ExitCode::FAILURE;
                }
                continue;
            }
        };
        let motion = &status["status"]["motion"];
        if motion["last_finished"].as_u64() == Some(id) {
            return ExitCode::SUCCESS;
        }
        let running =
            motion["activity"].as_str() != Some("idle") && motion["id"].as_u64() == Some(id);
        let queued = motion["activity"].as_str() == Some("stopping");
        if !running && !queued {
            let state = status["status"]["state"].as_str().unwrap_or("unknown");
            let why = match status["status"]["fault"]["kind"].as_str() {
                Some(fault) => format!("fault {fault} latched"),
                None => format!("state {state}: stopped, replaced or refused"),
            };
            eprintln!("dq-admittance: motion {id} ended before its target ({why})");
            return ExitCode::FAILURE;
        }
    }
    eprintln!("dq-admittance: motion {id} has not ended in its time and 30 s more");
    ExitCode::FAILURE
}

fn bad_input(message: &str) -> ExitCode {
    eprintln!("dq-admittance: {message}");
    ExitCode::from(super::EXIT_BAD_INPUT)
}
