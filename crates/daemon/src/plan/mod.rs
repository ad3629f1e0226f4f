//! From an operator's `move` or `trajectory` to waypoints the RT thread can take, checked
//! before anything moves: the poses resolved against the current desired pose and frame,
//! the workspace box, the speed and acceleration limits (the [`motion::Generator`]'s own
//! check), and a dry run of the whole plan through the same controller and supervisor the RT
//! thread runs ([`dry_run`]). Pure: no socket, thread or clock; the side thread calls it and
//! tests drive it directly.

mod dry_run;

use control::Gains;
use control::safety::SafetyConfig;
use dq::{DualQuaternion, Quaternion, Vector3};
use motion::{Generator, Refusal, Source, Waypoint};

use crate::config::{Config, MotionConfig};
pub use dry_run::{DryRunFailure, DryRunReport, dry_run};

/// Everything a plan is checked against (the running configuration; a reload replaces it).
#[derive(Debug, Clone, Copy)]
pub struct PlanBasis {
    /// The arm.
    pub robot: kinematics::Lwr4,
    /// Gains in use.
    pub gains: Gains,
    /// The supervisor's bounds.
    pub safety: SafetyConfig,
    /// `[motion]`.
    pub motion: MotionConfig,
    /// Sample time, s.
    pub dt: f64,
}

impl PlanBasis {
    /// The basis of `config`.
    pub fn of(config: &Config) -> Self {
        Self {
            robot: config.robot.model,
            gains: config.gains,
            safety: crate::rt::safety_config(&config.limits, &config.robot.model),
            motion: config.motion,
            dt: config.robot.sample_time_s,
        }
    }
}

/// In which frame a request's poses are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Frame {
    /// The robot's base frame.
    #[default]
    Base,
    /// The effector (tool) frame of the desired pose when the request arrives.
    Tool,
}

/// One pose of a request.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RequestWaypoint {
    /// Where it came from (a file's line), for the messages.
    #[serde(default)]
    pub line: Option<usize>,
    /// Time from the plan's start, s; `None` for every waypoint: the shortest the limits allow.
    #[serde(default)]
    pub time_s: Option<f64>,
    /// Translation, m (absolute, or the displacement with `relative`).
    pub translation_m: [f64; 3],
    /// Rotation `w, x, y, z` (unit); `None`: keep the current rotation.
    #[serde(default)]
    pub rotation: Option<[f64; 4]>,
}

/// A motion as the operator asks for it (a key it does not know is refused: a misspelt
/// `relative` must not turn a displacement into an absolute pose).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionRequest {
    /// A move or a trajectory.
    pub source: RequestSource,
    /// Frame of the poses.
    #[serde(default)]
    pub frame: Frame,
    /// The poses are displacements from the current desired pose (`move --by`).
    #[serde(default)]
    pub relative: bool,
    /// The waypoints, in order (a move has one).
    pub waypoints: Vec<RequestWaypoint>,
    /// Replace a running motion (it brakes to rest first).
    #[serde(default)]
    pub replace: bool,
}

/// What asks for the motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RequestSource {
    /// `dq-admittance move`.
    Move,
    /// `dq-admittance trajectory`.
    Trajectory,
}

impl RequestSource {
    /// The generator's source.
    pub fn source(self) -> Source {
        match self {
            Self::Move => Source::Move,
            Self::Trajectory => Source::Trajectory,
        }
    }
}

/// A plan that passed every check.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Absolute poses (base frame) with their times from the start (NaN: from the limits).
    pub waypoints: Vec<Waypoint>,
    /// What the dry run found.
    pub report: DryRunReport,
    /// How much slower than the limits of `x_d` allow the plan was made so the joints can
    /// follow it (1: not slowed).
    pub slowed_by: f64,
}

/// Largest `| ‖q‖ - 1 |` of a rotation in a request.
const UNIT_TOLERANCE: f64 = 1e-6;

/// The longest plan accepted, s (the dry run simulates all of it).
pub const MAX_PLAN_S: f64 = 600.0;

/// The name of waypoint `k` (from 1) of `w` in messages: with its line when it has one.
fn name(k: usize, w: &RequestWaypoint) -> String {
    match w.line {
        Some(line) => format!("waypoint {k} (line {line})"),
        None => format!("waypoint {k}"),
    }
}

/// Resolves, checks and dry-runs `request` from the desired pose `x_d` with the arm at `q`
/// (rad) under `wrench` (base frame, N and Nm; held through the dry run). `Err` says why, naming the waypoint, the limit and the number over it, or the
/// time and the joint of the dry run.
///
/// # Errors
/// The refusal, as the operator reads it.
pub fn plan(
    basis: &PlanBasis,
    x_d: &DualQuaternion,
    q: &[f64; 7],
    wrench: &control::Wrench,
    request: &MotionRequest,
) -> Result<Plan, String> {
    let n = request.waypoints.len();
    if n == 0 {
        return Err("no waypoint given".into());
    }
    if n >= motion::MAX_PLAN_WAYPOINTS {
        return Err(format!(
            "{n} waypoints given; a plan takes at most {}",
            motion::MAX_PLAN_WAYPOINTS - 1
        ));
    }
    let timed = request
        .waypoints
        .iter()
        .filter(|w| w.time_s.is_some())
        .count();
    if timed != 0 && timed != n {
        return Err("give a time for every waypoint or for none".into());
    }
    let mut waypoints = Vec::with_capacity(n);
    for (k, w) in request.waypoints.iter().enumerate() {
        let pose = resolve(x_d, request, w).map_err(|e| format!("{}: {e}", name(k + 1, w)))?;
        let p = pose.translation();
        if let Some((axis, value, bound)) = basis.motion.outside_workspace(&p) {
            let axis = ["x", "y", "z"][axis];
            let side = if value < bound { "below" } else { "above" };
            return Err(format!(
                "{}: {axis} = {value:.4} m is {side} the workspace box's {bound} m (motion.workspace_{}_m)",
                name(k + 1, w),
                if value < bound { "min" } else { "max" }
            ));
        }
        waypoints.push(Waypoint {
            time: w.time_s.unwrap_or(f64::NAN),
            pose,
        });
    }
    // The generator's own checks, from where the RT thread will start.
    let mut generator = Generator::at_rest(x_d, &basis.motion.generator())
        .map_err(|e| format!("the desired pose cannot start a motion: {e}"))?;
    let source = request.source.source();
    generator
        .start_plan(&waypoints, source, 0, false)
        .map_err(|e| match e {
            Refusal::Plan(e) => with_lines(&e.to_string(), request),
            other => other.to_string(),
        })?;
    let duration = generator.status().duration_s;
    if duration > MAX_PLAN_S {
        return Err(format!(
            "the plan lasts {duration:.1} s; at most {MAX_PLAN_S} s is accepted"
        ));
    }
    // Without times, the plan is as fast as the limits of x_d allow; when the joints cannot
    // follow that, it is slowed down (up to 5 times) until they can.
    let untimed = timed == 0;
    let mut factor = 1.0;
    loop {
        match dry_run(basis, q, x_d, &waypoints, source, wrench) {
            Ok(report) => {
                return Ok(Plan {
                    waypoints,
                    report,
                    slowed_by: factor,
                });
            }
            Err(f) if f.speed_limited && untimed && factor < 5.0 => {
                factor *= 1.5;
                retime(&mut waypoints, x_d, basis, factor)?;
            }
            Err(f) => return Err(f.message),
        }
    }
}

/// Gives `waypoints` the times of the shortest plan the limits of `x_d` allow from `x_d`,
/// stretched by `factor`.
fn retime(
    waypoints: &mut [Waypoint],
    x_d: &DualQuaternion,
    basis: &PlanBasis,
    factor: f64,
) -> Result<(), String> {
    let mut poses = [*x_d; motion::MAX_PLAN_WAYPOINTS];
    for (slot, w) in poses[1..].iter_mut().zip(waypoints.iter()) {
        *slot = w.pose;
    }
    let shortest = motion::Trajectory::<{ motion::MAX_PLAN_WAYPOINTS }>::from_limits(
        &poses[..=waypoints.len()],
        &basis.motion.limits,
    )
    .map_err(|e| e.to_string())?;
    let mut previous = 0.0;
    for (k, w) in waypoints.iter_mut().enumerate() {
        // A waypoint where the previous one is (no motion) still needs a later time.
        let time = (shortest.time(k + 1).unwrap_or(f64::NAN) * factor).max(previous + basis.dt);
        w.time = time;
        previous = time;
    }
    Ok(())
}

/// The generator names waypoints by index (the start is 0): add the file's line.
fn with_lines(message: &str, request: &MotionRequest) -> String {
    let Some(rest) = message.strip_prefix("waypoint ") else {
        return message.to_owned();
    };
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    let Ok(k) = digits.parse::<usize>() else {
        return message.to_owned();
    };
    match k.checked_sub(1).and_then(|i| request.waypoints.get(i)) {
        Some(w) => format!("{}{}", name(k, w), &rest[digits.len()..]),
        None => message.to_owned(),
    }
}

/// The absolute pose (base frame) of waypoint `w`.
fn resolve(
    x_d: &DualQuaternion,
    request: &MotionRequest,
    w: &RequestWaypoint,
) -> Result<DualQuaternion, String> {
    let t = Vector3::from(w.translation_m);
    if !t.iter().all(|v| v.is_finite()) {
        return Err("the translation is not finite".into());
    }
    let r = match w.rotation {
        None => None,
        Some([qw, qx, qy, qz]) => {
            let r = Quaternion::new(qw, qx, qy, qz);
            let norm = r.norm();
            if norm.is_nan() || (norm - 1.0).abs() > UNIT_TOLERANCE {
                return Err(format!(
                    "the rotation's norm is {norm}, not 1 (within {UNIT_TOLERANCE})"
                ));
            }
            Some(r.scale(1.0 / norm))
        }
    };
    let current = x_d.rotation();
    Ok(match (request.frame, request.relative) {
        (Frame::Base, false) => DualQuaternion::from_rotation_translation(r.unwrap_or(current), &t),
        (Frame::Base, true) => {
            let rotation = r.map_or(current, |r| r * current);
            DualQuaternion::from_rotation_translation(rotation, &(x_d.translation() + t))
        }
        // In the tool frame `to` and `by` are the same: a pose relative to the desired one.
        (Frame::Tool, _) => {
            let delta = DualQuaternion::from_rotation_translation(r.unwrap_or(Quaternion::ONE), &t);
            let x = *x_d * delta;
            // Renormalise the product's rounding so the generator takes it as unit.
            let p = x.rotation();
            DualQuaternion::from_rotation_translation(p.scale(1.0 / p.norm()), &x.translation())
        }
    })
}

#[cfg(test)]
mod tests;
