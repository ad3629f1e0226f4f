//! `move`, `trajectory` and `stop` on the control socket: the state checks (command mode,
//! no fault, no other motion unless replacing), the plan ([`crate::plan::plan`]: poses,
//! workspace, limits, dry run), then the waypoints to the RT thread, which logs each as it
//! applies it. Every refusal says why in the operator's terms.

use std::sync::atomic::{AtomicU32, Ordering::Relaxed};
use std::time::Duration;

use serde_json::{Value, json};

use super::control_socket::Context;
use crate::plan::{MotionRequest, RequestSource};
use crate::rt::RtCommand;
use crate::rt::monitor::{Monitor, RtState, f64_of};

/// How long a waypoint may wait for room in the RT thread's command queue (it drains the
/// queue between every two cycles).
const SEND_WAIT: Duration = Duration::from_millis(200);

/// Plan ids, from 1.
#[derive(Debug, Default)]
pub struct PlanIds(AtomicU32);

impl PlanIds {
    fn next(&self) -> u32 {
        self.0.fetch_add(1, Relaxed).wrapping_add(1)
    }
}

fn error(message: impl std::fmt::Display) -> Value {
    json!({"ok": false, "error": message.to_string()})
}

/// The running motion in words (`move 3, 1.2 s of 2.0 s`), `None` at rest.
pub fn running_motion(monitor: &Monitor) -> Option<String> {
    let activity = monitor.motion_activity.load(Relaxed);
    if activity == 0 {
        return None;
    }
    let source = monitor.motion_source.load(Relaxed);
    let id = monitor.motion_id.load(Relaxed);
    Some(match (activity, source) {
        (3, _) => format!("a stream ({id} samples taken)"),
        (2, 0) => "a stop (braking to rest)".to_owned(),
        (2, _) => format!("{} {id}, braking", source_name(source)),
        _ => format!(
            "{} {id}, {:.1} s of {:.1} s",
            source_name(source),
            f64_of(monitor.motion_elapsed_s.load(Relaxed)),
            f64_of(monitor.motion_duration_s.load(Relaxed))
        ),
    })
}

/// The name of a motion source code.
pub fn source_name(code: u64) -> &'static str {
    match code {
        1 => "move",
        2 => "trajectory",
        3 => "stream",
        _ => "motion",
    }
}

/// Why nothing may move now (not commanding, a fault, a shutdown), `None` when it may.
pub fn not_commanding(monitor: &Monitor) -> Option<String> {
    match RtState::from_code(monitor.state.load(Relaxed)) {
        RtState::Commanding => None,
        RtState::Fault => Some(format!(
            "a fault is latched ({}): clear it first (dq-admittance clear-fault); a motion never resumes after a fault",
            super::status::fault_name(monitor.fault_bits.load(Relaxed))
        )),
        RtState::Stopping | RtState::Stopped => Some("the daemon is shutting down".into()),
        state => Some(format!(
            "not in command mode (state {}): the KRC must be in command mode first",
            state.name()
        )),
    }
}

/// `move` / `trajectory`.
pub fn motion(ctx: &Context, request: &MotionRequest, ids: &PlanIds) -> Value {
    if let Some(why) = not_commanding(&ctx.monitor) {
        return error(why);
    }
    if let Some(running) = running_motion(&ctx.monitor)
        && !request.replace
    {
        return error(format!(
            "another motion is running ({running}); stop it first, or --replace to replace it"
        ));
    }
    let Some(pose) = ctx.monitor.pose.load() else {
        return error("the desired pose is not known yet");
    };
    let Some(basis) = ctx.state.lock().ok().map(|s| s.plan_basis) else {
        return error("side state unavailable");
    };
    let x_d = dq::DualQuaternion::from_vec8(&dq::Vector8::from(pose.x_d));
    let [fx, fy, fz, tx, ty, tz] = pose.wrench;
    let wrench = control::Wrench::new(dq::Vector3::new(fx, fy, fz), dq::Vector3::new(tx, ty, tz));
    let plan = match crate::plan::plan(&basis, &x_d, &pose.q, &wrench, request) {
        Ok(plan) => plan,
        Err(why) => return error(why),
    };
    let id = ids.next();
    let source = request.source.source();
    let count = plan.waypoints.len();
    for (index, w) in plan.waypoints.iter().enumerate() {
        let input = telemetry::MotionInput {
            after_cycles: 0,
            kind: telemetry::MotionInputKind::Waypoint,
            source: source.code(),
            replace: request.replace,
            id,
            index: u16::try_from(index).unwrap_or(u16::MAX),
            count: u16::try_from(count).unwrap_or(u16::MAX),
            time_s: w.time,
            pose: w.pose.vec8().into(),
            twist: None,
        };
        if ctx
            .commands
            .send_timeout(RtCommand::Motion(input), SEND_WAIT)
            .is_err()
        {
            return error("the RT thread is not taking commands");
        }
    }
    let r = &plan.report;
    let what = match request.source {
        RequestSource::Move => {
            let d = (plan.waypoints[0].pose.translation() - x_d.translation()).norm();
            format!("move {id}: {:.1} mm", d * 1e3)
        }
        RequestSource::Trajectory => format!("trajectory {id}: {count} waypoints"),
    };
    json!({
        "ok": true,
        "id": id,
        "duration_s": r.duration_s,
        "message": format!(
            "{what} in {:.2} s{}{}; dry run: peak joint speed {:.3} rad/s (joint {}), closest joint limit {:.3} rad away (joint {}), tool within {:.2} mm of the desired pose",
            r.duration_s,
            if plan.slowed_by > 1.0 {
                format!(" (slowed {:.2} times so the joints keep within their speed limits)", plan.slowed_by)
            } else {
                String::new()
            },
            if request.replace { " (replacing the running motion after it brakes)" } else { "" },
            r.max_joint_speed.0,
            r.max_joint_speed.1 + 1,
            r.min_limit_distance.0,
            r.min_limit_distance.1 + 1,
            r.max_tracking_m * 1e3,
        ),
    })
}

/// `stop`: brake whatever runs to rest.
pub fn stop(ctx: &Context) -> Value {
    let running = running_motion(&ctx.monitor);
    let input = telemetry::MotionInput {
        after_cycles: 0,
        kind: telemetry::MotionInputKind::Stop,
        source: 0,
        replace: false,
        id: 0,
        index: 0,
        count: 0,
        time_s: f64::NAN,
        pose: [0.0; 8],
        twist: None,
    };
    match ctx
        .commands
        .send_timeout(RtCommand::Motion(input), SEND_WAIT)
    {
        Ok(()) => match running {
            Some(running) => json!({"ok": true, "message": format!("stopping {running}")}),
            None => json!({"ok": true, "message": "nothing is moving"}),
        },
        Err(_) => error("the RT thread is not taking commands"),
    }
}

/// The motion of the desired pose for status: the desired pose now, what moves it, its
/// progress, what was refused (by the RT thread and by the stream's receiver).
pub fn motion_json(
    s: &crate::rt::monitor::MonitorSnapshot,
    side: &super::status::SideState,
    pose: Option<crate::rt::monitor::PublishedPose>,
) -> Value {
    let desired = pose.map(|p| {
        let x = dq::DualQuaternion::from_vec8(&dq::Vector8::from(p.x_d));
        let t = x.translation();
        let r = x.rotation();
        json!({"translation_m": [t.x, t.y, t.z], "rotation": [r.w, r.x, r.y, r.z]})
    });
    let activity = match s.motion_activity {
        1 => "moving",
        2 => "stopping",
        3 => "streaming",
        _ => "idle",
    };
    let elapsed = f64_of(s.motion_elapsed_s);
    let duration = f64_of(s.motion_duration_s);
    let moving = s.motion_activity == 1;
    let last_refusal = (s.motion_last_refusal != 0).then(|| {
        let kind = match s.motion_last_refusal >> 32 {
            1 => "not_commanding",
            2 => "busy",
            3 => "stream_stopped",
            _ => "invalid",
        };
        json!({"kind": kind, "id": s.motion_last_refusal & 0xffff_ffff})
    });
    let mut stream = side.stream.to_json();
    let age = crate::rt::sys::session_ns()
        .saturating_sub(side.stream.last_forwarded_ns.load(Relaxed)) as f64
        * 1e-9;
    if let Some(map) = stream.as_object_mut() {
        let active = side.stream.last_forwarded_ns.load(Relaxed) != 0
            && age < side.plan_basis.motion.stream_timeout_s;
        map.insert("active".into(), json!(active));
        if !active {
            map.insert("rate_hz".into(), json!(0));
            // The last stream's sender, kept for the operator; none streams now.
            let last = map.get("sender").cloned().unwrap_or(Value::Null);
            map.insert("last_sender".into(), last);
            map.insert("sender".into(), Value::Null);
        }
        map.insert("taken".into(), json!(s.stream_taken));
        map.insert(
            "refused_by_rt".into(),
            json!({
                "not_commanding": s.stream_not_commanding,
                "busy": s.stream_busy,
                "stream_stopped": s.stream_stopped,
                "invalid": s.stream_invalid,
            }),
        );
    }
    json!({
        "desired_pose": desired,
        "activity": activity,
        "source": (s.motion_source != 0).then(|| source_name(s.motion_source)),
        "id": s.motion_id,
        "elapsed_s": moving.then_some(elapsed),
        "duration_s": moving.then_some(duration),
        "progress": (moving && duration > 0.0).then(|| (elapsed / duration).min(1.0)),
        "time_left_s": moving.then(|| (duration - elapsed).max(0.0)),
        "target_m": [f64_of(s.motion_target_x), f64_of(s.motion_target_y), f64_of(s.motion_target_z)],
        "plans_started": s.motion_plans_started,
        "plans_finished": s.motion_plans_finished,
        "last_finished": s.motion_last_finished,
        "plans_refused_by_rt": s.motion_plans_refused,
        "ended_by_fault": s.motion_faulted,
        "last_refusal": last_refusal,
        "stream": stream,
    })
}
