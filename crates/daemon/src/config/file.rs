//! The file as serde reads it: one struct per section, every key a [`Key`] (absent, or its
//! span and its value read as the key's type, or why it cannot be).
//!
//! A value of the wrong type does not stop the reading (serde would stop at the first one):
//! it is kept as the reason, and the validation pass reports it with the others. Unknown and
//! missing keys are found by the key walk in `keys.rs`, against [`super::schema`].

use std::net::{IpAddr, SocketAddr};
use std::path::PathBuf;

use control::{AdmittanceLaw, Dissipation};
use dq::{Matrix3, Matrix6, Quaternion, Vector3, Vector7};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Deserializer};
use toml::{Spanned, Value};

use super::{AnswerMode, DeadbandMode, KrlChoice, Pacing, TarePolicy};

/// A quaternion read from the file must have `| ‖q‖ - 1 | ≤` this before it is normalised.
pub const QUATERNION_UNIT_TOLERANCE: f64 = 1e-6;

/// One key of a section: `None` when the file does not set it.
pub(crate) type Key<T> = Option<Spanned<Read<T>>>;

/// A value read as `T`, or what is wrong with it (a message naming neither key nor line).
#[derive(Debug)]
pub(crate) struct Read<T>(pub(crate) Result<T, String>);

impl<'de, T: Form> Deserialize<'de> for Read<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(Self(match Value::deserialize(d) {
            Ok(v) => T::read(&v),
            // Only numbers beyond the range of i64 and f64 fail here.
            Err(_) => Err("holds an integer outside the 64-bit range".to_owned()),
        }))
    }
}

/// The whole file. Sections that are not tables are dropped before reading (the key walk
/// reports them), so each is a table here, or absent (all keys `None`).
#[derive(Debug, Default, Deserialize)]
#[serde(default)]
pub(crate) struct File {
    pub(crate) network: Network,
    pub(crate) robot: Robot,
    pub(crate) sensor: Sensor,
    pub(crate) admittance: Admittance,
    pub(crate) inner_loop: InnerLoop,
    pub(crate) limits: Limits,
    pub(crate) desired_pose: DesiredPose,
    pub(crate) reload: Reload,
    pub(crate) realtime: Realtime,
    pub(crate) control_socket: ControlSocket,
    pub(crate) logging: Logging,
    pub(crate) live: Live,
    pub(crate) motion: Motion,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Network {
    pub(crate) fri_bind: Key<SocketAddr>,
    pub(crate) robot_address: Key<RobotEndpoint>,
    pub(crate) sensor_address: Key<SocketAddr>,
    pub(crate) sensor_http: Key<SocketAddr>,
    pub(crate) sensor_bind: Key<SocketAddr>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Robot {
    pub(crate) sample_time_s: Key<f64>,
    pub(crate) krl: Key<KrlChoice>,
    pub(crate) tool_translation_m: Key<Vector3>,
    pub(crate) tool_rotation: Key<Quaternion>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Sensor {
    pub(crate) calibration: Key<CalibrationMode>,
    pub(crate) counts_per_force: Key<f64>,
    pub(crate) counts_per_torque: Key<f64>,
    pub(crate) rdt_rate_hz: Key<i64>,
    pub(crate) mount_rotation: Key<Quaternion>,
    pub(crate) mount_translation_m: Key<Vector3>,
    pub(crate) tool_mass_kg: Key<f64>,
    pub(crate) tool_com_m: Key<Vector3>,
    pub(crate) tare: Key<TarePolicy>,
    pub(crate) tare_samples: Key<i64>,
    pub(crate) filter_cutoff_hz: Key<f64>,
    pub(crate) deadband_force_n: Key<f64>,
    pub(crate) deadband_torque_nm: Key<f64>,
    pub(crate) deadband_mode: Key<DeadbandMode>,
    pub(crate) stale_after_s: Key<f64>,
    pub(crate) restart_after_s: Key<f64>,
    pub(crate) over_range_ratio: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Admittance {
    pub(crate) law: Key<AdmittanceLaw>,
    pub(crate) switching: Key<bool>,
    pub(crate) inertia: Key<Matrix3>,
    pub(crate) mass_kg: Key<f64>,
    pub(crate) damping: Key<Matrix6>,
    pub(crate) stiffness_translation: Key<Matrix3>,
    pub(crate) stiffness_rotation: Key<Matrix3>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct InnerLoop {
    pub(crate) k_p: Key<Matrix6>,
    pub(crate) k_d: Key<Matrix6>,
    pub(crate) k_dis: Key<f64>,
    pub(crate) dissipation: Key<Dissipation>,
    pub(crate) switching: Key<bool>,
    pub(crate) singular_threshold: Key<f64>,
    pub(crate) max_damping: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Limits {
    pub(crate) joint_velocity: Key<PerJoint>,
    pub(crate) joint_acceleration: Key<PerJoint>,
    pub(crate) joint_position_margin: Key<f64>,
    pub(crate) max_translation_m: Key<f64>,
    pub(crate) max_rotation_rad: Key<f64>,
    pub(crate) max_force_n: Key<f64>,
    pub(crate) max_torque_nm: Key<f64>,
    pub(crate) hold_deceleration: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct DesiredPose {
    pub(crate) source: Key<PoseSource>,
    pub(crate) joints: Key<Vector7>,
    pub(crate) translation_m: Key<Vector3>,
    pub(crate) rotation: Key<Quaternion>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Reload {
    pub(crate) ramp_s: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Realtime {
    pub(crate) require: Key<bool>,
    pub(crate) priority: Key<i64>,
    pub(crate) cpu: Key<i64>,
    pub(crate) lock_memory: Key<bool>,
    pub(crate) idle_poll: Key<bool>,
    pub(crate) answer: Key<AnswerMode>,
    pub(crate) pacing: Key<Pacing>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct ControlSocket {
    pub(crate) path: Key<PathBuf>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Logging {
    pub(crate) dir: Key<PathBuf>,
    pub(crate) enabled: Key<bool>,
    pub(crate) rotate_size_mb: Key<i64>,
    pub(crate) rotate_duration_s: Key<f64>,
    pub(crate) tf_rate_hz: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Motion {
    pub(crate) translation_speed_m_s: Key<f64>,
    pub(crate) rotation_speed_rad_s: Key<f64>,
    pub(crate) translation_acceleration_m_s2: Key<f64>,
    pub(crate) rotation_acceleration_rad_s2: Key<f64>,
    pub(crate) workspace_min_m: Key<Vector3>,
    pub(crate) workspace_max_m: Key<Vector3>,
    pub(crate) stream_enabled: Key<bool>,
    pub(crate) stream_bind: Key<SocketAddr>,
    pub(crate) stream_timeout_s: Key<f64>,
    pub(crate) stream_max_age_s: Key<f64>,
    pub(crate) stream_natural_frequency_rad_s: Key<f64>,
}

#[derive(Debug, Default, Deserialize)]
pub(crate) struct Live {
    pub(crate) enabled: Key<bool>,
    pub(crate) bind: Key<SocketAddr>,
}

/// `sensor.calibration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CalibrationMode {
    Auto,
    Explicit,
}

/// `desired_pose.source`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum PoseSource {
    Start,
    Joints,
    Pose,
}

/// A number for every joint (`limits.joint_velocity = 0.2`) or 7 numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PerJoint(pub(crate) Vector7);

/// How a TOML value is read as the type of a key.
pub(crate) trait Form: Sized {
    /// The value, or what is wrong with it.
    fn read(v: &Value) -> Result<Self, String>;
}

/// How a value is described in "found ..." messages.
pub(crate) fn describe(v: &Value) -> String {
    match v {
        Value::String(s) => format!("a string ({s:?})"),
        Value::Integer(i) => format!("an integer ({i})"),
        Value::Float(f) => format!("a float ({f:?})"),
        Value::Boolean(b) => format!("a boolean ({b})"),
        Value::Datetime(d) => format!("a datetime ({d})"),
        Value::Array(a) => format!("an array of {}", a.len()),
        Value::Table(_) => "a table".to_owned(),
    }
}

/// A TOML integer or float as `f64` (`nan` and `inf` included; the caller checks finiteness).
fn number_of(v: &Value) -> Option<f64> {
    match v {
        Value::Integer(i) => Some(*i as f64),
        Value::Float(f) => Some(*f),
        _ => None,
    }
}

impl Form for f64 {
    fn read(v: &Value) -> Result<Self, String> {
        match number_of(v) {
            Some(x) if x.is_finite() => Ok(x),
            Some(x) => Err(format!("must be a finite number, found {x}")),
            None => Err(format!("expected a number, found {}", describe(v))),
        }
    }
}

impl Form for i64 {
    fn read(v: &Value) -> Result<Self, String> {
        match v {
            Value::Integer(i) => Ok(*i),
            _ => Err(format!("expected an integer, found {}", describe(v))),
        }
    }
}

impl Form for bool {
    fn read(v: &Value) -> Result<Self, String> {
        match v {
            Value::Boolean(b) => Ok(*b),
            _ => Err(format!("expected true or false, found {}", describe(v))),
        }
    }
}

impl Form for String {
    fn read(v: &Value) -> Result<Self, String> {
        match v {
            Value::String(s) => Ok(s.clone()),
            _ => Err(format!("expected a string, found {}", describe(v))),
        }
    }
}

impl Form for SocketAddr {
    fn read(v: &Value) -> Result<Self, String> {
        let s = String::read(v)?;
        s.parse().map_err(|_| {
            format!("expected an address and port like \"192.168.0.20:49938\", found \"{s}\"")
        })
    }
}

impl Form for IpAddr {
    fn read(v: &Value) -> Result<Self, String> {
        let s = String::read(v)?;
        s.parse().map_err(|_| {
            let hint = if s.parse::<SocketAddr>().is_ok() {
                " (give the address only, without a port)"
            } else {
                ""
            };
            format!("expected an IP address like \"192.168.0.20\", found \"{s}\"{hint}")
        })
    }
}

impl Form for PathBuf {
    fn read(v: &Value) -> Result<Self, String> {
        let s = String::read(v)?;
        if s.is_empty() {
            return Err("must not be empty".to_owned());
        }
        Ok(PathBuf::from(s))
    }
}

/// One of the named choices.
fn choice<T: Copy>(v: &Value, choices: &[(&str, T)]) -> Result<T, String> {
    let s = String::read(v)?;
    if let Some((_, t)) = choices.iter().find(|(n, _)| *n == s) {
        return Ok(*t);
    }
    let names: Vec<String> = choices.iter().map(|(n, _)| format!("\"{n}\"")).collect();
    Err(format!(
        "must be one of {}, found \"{s}\"",
        names.join(", ")
    ))
}

/// `network.robot_address`: `IP`, or `IP:PORT` to accept the KRC's packets from that port only.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RobotEndpoint {
    pub(crate) ip: IpAddr,
    pub(crate) port: Option<u16>,
}

impl Form for RobotEndpoint {
    fn read(v: &Value) -> Result<Self, String> {
        let s = String::read(v)?;
        if let Ok(a) = s.parse::<SocketAddr>() {
            if a.port() == 0 {
                return Err(format!(
                    "port 0 matches no sender, found \"{s}\" (give the IP only to accept any port)"
                ));
            }
            return Ok(Self {
                ip: a.ip(),
                port: Some(a.port()),
            });
        }
        let ip = IpAddr::read(v).map_err(|_| {
            format!("expected an IP address like \"192.168.0.20\" or an IP and port like \"127.0.0.1:49939\", found \"{s}\"")
        })?;
        Ok(Self { ip, port: None })
    }
}

impl Form for KrlChoice {
    fn read(v: &Value) -> Result<Self, String> {
        choice(v, &[("auto", Self::Auto), ("stanford", Self::Stanford)])
    }
}

impl Form for CalibrationMode {
    fn read(v: &Value) -> Result<Self, String> {
        choice(v, &[("auto", Self::Auto), ("explicit", Self::Explicit)])
    }
}

impl Form for TarePolicy {
    fn read(v: &Value) -> Result<Self, String> {
        choice(
            v,
            &[("on_request", Self::OnRequest), ("at_start", Self::AtStart)],
        )
    }
}

impl Form for AnswerMode {
    fn read(v: &Value) -> Result<Self, String> {
        choice(
            v,
            &[("on_arrival", Self::OnArrival), ("ahead", Self::Ahead)],
        )
    }
}

impl Form for Pacing {
    fn read(v: &Value) -> Result<Self, String> {
        choice(
            v,
            &[
                ("sample_time", Self::SampleTime),
                ("lockstep", Self::Lockstep),
            ],
        )
    }
}

impl Form for DeadbandMode {
    fn read(v: &Value) -> Result<Self, String> {
        choice(v, &[("shrink", Self::Shrink), ("zero", Self::Zero)])
    }
}

impl Form for AdmittanceLaw {
    fn read(v: &Value) -> Result<Self, String> {
        choice(v, &[("aclog", Self::AcLog), ("acim", Self::AcIm)])
    }
}

impl Form for Dissipation {
    fn read(v: &Value) -> Result<Self, String> {
        choice(
            v,
            &[("null_space", Self::NullSpace), ("printed", Self::Printed)],
        )
    }
}

impl Form for PoseSource {
    fn read(v: &Value) -> Result<Self, String> {
        let sources = [
            ("start", Self::Start),
            ("joints", Self::Joints),
            ("pose", Self::Pose),
        ];
        choice(v, &sources)
    }
}

/// The numbers of an array (each finite); `at` prefixes the index of a bad element.
fn numbers(items: &[Value], at: &str) -> Result<Vec<f64>, String> {
    let element = |(i, item): (usize, &Value)| match number_of(item) {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(format!("element {at}[{i}] must be finite, found {x}")),
        None => Err(format!(
            "element {at}[{i}] must be a number, found {}",
            describe(item)
        )),
    };
    items.iter().enumerate().map(element).collect()
}

/// Exactly `N` finite numbers.
fn exactly<const N: usize>(v: &Value) -> Result<SVector<f64, N>, String> {
    match v {
        Value::Array(items) if items.len() == N => Ok(SVector::from_iterator(numbers(items, "")?)),
        _ => Err(format!(
            "expected an array of {N} numbers, found {}",
            describe(v)
        )),
    }
}

impl Form for Vector3 {
    fn read(v: &Value) -> Result<Self, String> {
        exactly(v)
    }
}

impl Form for Vector7 {
    fn read(v: &Value) -> Result<Self, String> {
        exactly(v)
    }
}

/// A number `x` (finite; `x` for every element), or `Err(None)` when `v` is not a number.
fn scalar(v: &Value) -> Result<f64, Option<String>> {
    match number_of(v) {
        Some(x) if x.is_finite() => Ok(x),
        Some(x) => Err(Some(format!("must be finite, found {x}"))),
        None => Err(None),
    }
}

impl Form for PerJoint {
    fn read(v: &Value) -> Result<Self, String> {
        match (scalar(v), v) {
            (Ok(x), _) => Ok(Self(Vector7::repeat(x))),
            (Err(Some(e)), _) => Err(e),
            (Err(None), Value::Array(items)) if items.len() == 7 => {
                Ok(Self(SVector::from_iterator(numbers(items, "")?)))
            }
            _ => Err(format!(
                "expected a number or an array of 7 numbers, found {}",
                describe(v)
            )),
        }
    }
}

/// A square matrix: a number `s` (`s I`), `N` numbers (a diagonal) or `N` rows of `N`.
fn square<const N: usize>(v: &Value) -> Result<SMatrix<f64, N, N>, String> {
    let expected = format!("expected a {N}x{N} matrix, a {N}-element diagonal or a number");
    match scalar(v) {
        Ok(x) => return Ok(SMatrix::identity() * x),
        Err(Some(e)) => return Err(e),
        Err(None) => {}
    }
    let rows = match v {
        Value::Array(rows) if rows.len() == N => rows,
        _ => return Err(format!("{expected}, found {}", describe(v))),
    };
    if rows.iter().all(|r| !r.is_array()) {
        let d = numbers(rows, "")?;
        return Ok(SMatrix::from_diagonal(&SVector::from_iterator(d)));
    }
    let mut m = SMatrix::<f64, N, N>::zeros();
    for (r, row) in rows.iter().enumerate() {
        let cols = match row {
            Value::Array(cols) if cols.len() == N => cols,
            Value::Array(cols) => {
                let n = cols.len();
                return Err(format!(
                    "{expected}: row {r} must have {N} numbers, found an array of {n}"
                ));
            }
            _ => {
                let what = describe(row);
                return Err(format!(
                    "{expected}: row {r} must be an array of {N} numbers, found {what}"
                ));
            }
        };
        for (c, x) in numbers(cols, &format!("[{r}]"))?.into_iter().enumerate() {
            m[(r, c)] = x;
        }
    }
    Ok(m)
}

impl Form for Matrix3 {
    fn read(v: &Value) -> Result<Self, String> {
        square(v)
    }
}

impl Form for Matrix6 {
    fn read(v: &Value) -> Result<Self, String> {
        square(v)
    }
}

/// A unit quaternion `[w, x, y, z]` (to [`QUATERNION_UNIT_TOLERANCE`]), normalised.
impl Form for Quaternion {
    fn read(v: &Value) -> Result<Self, String> {
        let q = exactly::<4>(v)?;
        let norm = q.norm();
        if (norm - 1.0).abs() > QUATERNION_UNIT_TOLERANCE {
            return Err(format!(
                "must be a unit quaternion [w, x, y, z]: its norm is {norm} \
                 (tolerance {QUATERNION_UNIT_TOLERANCE:e})"
            ));
        }
        Ok(Quaternion::from_vec4(&(q / norm)))
    }
}
