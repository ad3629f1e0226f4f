//! The safety supervisor: checks every cycle's inputs and the controller's
//! command against fixed bounds, latches the first violation as a [`Fault`], and brings the
//! command to a hold ([`Hold`]) until the operator clears it.
//!
//! Pure like the rest of the crate: no clock (time is `dt` and the cycle index), no heap,
//! `Copy` state, no panic on any input (a non-finite value is a fault, never a crash).

mod hold;

pub use hold::Hold;

use dq::DualQuaternion;

use crate::{ControlOutput, Wrench};

/// What was violated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultKind {
    /// Joint position (plus braking distance) beyond the limit minus the margin; the joint index.
    JointPosition(u8),
    /// Commanded joint speed beyond its limit; the joint index.
    JointVelocity(u8),
    /// Commanded joint acceleration beyond its limit; the joint index.
    JointAcceleration(u8),
    /// `‖p_r − p_d‖` beyond the workspace bound (m).
    Translation,
    /// Rotation angle between `x_r` and `x_d` beyond the bound (rad).
    Rotation,
    /// Conditioned force norm beyond the limit (N).
    Force,
    /// Conditioned torque norm beyond the limit (Nm).
    Torque,
    /// A measured value or the command is NaN or infinite, or the controller reported a fault.
    NonFinite,
    /// No new force/torque sample for too long.
    SensorStale,
    /// The sensor reports saturation or over-range.
    SensorSaturated,
    /// The sensor reports another error.
    SensorError,
    /// FRI quality fell below OK while commanding.
    FriQuality,
    /// The KRC left command mode without our request.
    Fallback,
    /// The KRC's measurement sample time (`intf.desiredMsrSampleTime`, s) differs from the
    /// configured `robot.sample_time_s`: the controller's dt would be wrong.
    SampleTime,
    /// The force/torque sensor came back with another calibration than the one in use (its
    /// counts per unit would scale the wrench wrongly).
    Calibration,
    /// A measured joint position (rad) outside the arm's range by more than
    /// [`MEASURED_RANGE_TOLERANCE_RAD`]: no arm can be there; the measurement is corrupt.
    MeasuredPosition(u8),
    /// A measured joint moved faster (rad/s, over the time between the two measurements)
    /// than the command can make it: [`MEASURED_SPEED_FACTOR`] times its speed limit plus
    /// [`MEASURED_STEP_SLACK_RAD`] per step.
    MeasuredVelocity(u8),
    /// A measured joint is farther (rad) from the last command than the KRC's joint control
    /// leaves it ([`TRACKING_TOLERANCE_RAD`]).
    MeasuredTracking(u8),
    /// Measurements arrive at another rate than the sample time they announce (the mean
    /// period, s, against the announced one): the controller's steps are per sample time, so
    /// faster arrivals would move the arm faster than its limits per second.
    ArrivalRate,
}

impl FaultKind {
    /// A stable bit per kind (the log's `fault_flags`).
    pub fn bit(self) -> u32 {
        match self {
            Self::JointPosition(_) => 1 << 0,
            Self::JointVelocity(_) => 1 << 1,
            Self::JointAcceleration(_) => 1 << 2,
            Self::Translation => 1 << 3,
            Self::Rotation => 1 << 4,
            Self::Force => 1 << 5,
            Self::Torque => 1 << 6,
            Self::NonFinite => 1 << 7,
            Self::SensorStale => 1 << 8,
            Self::SensorSaturated => 1 << 9,
            Self::SensorError => 1 << 10,
            Self::FriQuality => 1 << 11,
            Self::Fallback => 1 << 12,
            Self::SampleTime => 1 << 13,
            Self::Calibration => 1 << 14,
            Self::MeasuredPosition(_) => 1 << 15,
            Self::MeasuredVelocity(_) => 1 << 16,
            Self::MeasuredTracking(_) => 1 << 17,
            Self::ArrivalRate => 1 << 18,
        }
    }

    /// The joint of a joint fault (0-based).
    pub fn joint(self) -> Option<u8> {
        match self {
            Self::JointPosition(j)
            | Self::JointVelocity(j)
            | Self::JointAcceleration(j)
            | Self::MeasuredPosition(j)
            | Self::MeasuredVelocity(j)
            | Self::MeasuredTracking(j) => Some(j),
            _ => None,
        }
    }

    /// Short snake-case name (status output, logs).
    pub fn name(self) -> &'static str {
        match self {
            Self::JointPosition(_) => "joint_position",
            Self::JointVelocity(_) => "joint_velocity",
            Self::JointAcceleration(_) => "joint_acceleration",
            Self::Translation => "translation",
            Self::Rotation => "rotation",
            Self::Force => "force",
            Self::Torque => "torque",
            Self::NonFinite => "non_finite",
            Self::SensorStale => "sensor_stale",
            Self::SensorSaturated => "sensor_saturated",
            Self::SensorError => "sensor_error",
            Self::FriQuality => "fri_quality",
            Self::Fallback => "fallback",
            Self::SampleTime => "sample_time",
            Self::Calibration => "calibration",
            Self::MeasuredPosition(_) => "measured_position",
            Self::MeasuredVelocity(_) => "measured_velocity",
            Self::MeasuredTracking(_) => "measured_tracking",
            Self::ArrivalRate => "arrival_rate",
        }
    }

    /// Every kind once (joint kinds with joint 0), in bit order: the table status, the
    /// journal and replay name fault bits by. A kind added above and not here fails the test
    /// `every_kind_is_listed_once_in_bit_order`.
    pub const ALL: [FaultKind; 19] = [
        Self::JointPosition(0),
        Self::JointVelocity(0),
        Self::JointAcceleration(0),
        Self::Translation,
        Self::Rotation,
        Self::Force,
        Self::Torque,
        Self::NonFinite,
        Self::SensorStale,
        Self::SensorSaturated,
        Self::SensorError,
        Self::FriQuality,
        Self::Fallback,
        Self::SampleTime,
        Self::Calibration,
        Self::MeasuredPosition(0),
        Self::MeasuredVelocity(0),
        Self::MeasuredTracking(0),
        Self::ArrivalRate,
    ];

    /// The kind whose bit is `bit` (joint kinds with joint 0).
    pub fn from_bit(bit: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.bit() == bit)
    }
}

/// How far outside the arm's joint range (rad) a measured joint may be before the measurement
/// is taken as corrupt: the arm's own limit switches stop it at the range, so beyond it by
/// this much no arm can be.
pub const MEASURED_RANGE_TOLERANCE_RAD: f64 = 0.05;
/// A measured joint may move up to this many times its configured speed limit between two
/// measurements: the command never exceeds the limit, and the KRC's joint control catching up
/// on a lag does not double it.
pub const MEASURED_SPEED_FACTOR: f64 = 2.0;
/// Plus this much per step, rad: encoder noise and quantisation (the LWR4+ resolves far finer).
pub const MEASURED_STEP_SLACK_RAD: f64 = 0.002;
/// Largest distance (rad) of a measured joint from the command sent before it: the KRC's
/// joint position control follows within milliradians at the speed limits; 0.1 rad (5.7°)
/// leaves room for a slow servo and a joint that was pushed, and none for a corrupt value.
pub const TRACKING_TOLERANCE_RAD: f64 = 0.1;

/// Builds the faults of cycle `cycle`: `(kind, value, limit)` to a [`Fault`].
fn fault_at(cycle: u64) -> impl Fn(FaultKind, f64, f64) -> Fault {
    move |kind, value, limit| Fault {
        kind,
        cycle,
        value,
        limit,
    }
}

/// A latched violation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// What.
    pub kind: FaultKind,
    /// Cycle it was detected in.
    pub cycle: u64,
    /// The offending value (unit of the kind; NaN for non-finite and boolean faults).
    pub value: f64,
    /// The bound it crossed (same unit; NaN where there is none).
    pub limit: f64,
}

/// The supervisor's bounds. Units: rad, rad/s, rad/s², m, N, Nm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Lower joint position limits of the arm.
    pub position_lower: [f64; 7],
    /// Upper joint position limits of the arm.
    pub position_upper: [f64; 7],
    /// Margin kept inside the limits (before the braking distance), ≥ 0.
    pub position_margin: f64,
    /// Joint speed limits, > 0.
    pub joint_velocity: [f64; 7],
    /// Joint acceleration limits, > 0.
    pub joint_acceleration: [f64; 7],
    /// Largest `‖p_r − p_d‖`, > 0.
    pub max_translation: f64,
    /// Largest rotation angle of `x_r* x_d`, > 0.
    pub max_rotation: f64,
    /// Largest conditioned force norm, > 0.
    pub max_force: f64,
    /// Largest conditioned torque norm, > 0.
    pub max_torque: f64,
    /// Deceleration to a hold and for the braking distance, > 0.
    pub hold_deceleration: f64,
}

/// A bound of [`SafetyConfig`] is not finite or out of range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("safety limit {field} must be finite and {requirement}")]
pub struct SafetyConfigError {
    /// The field.
    pub field: &'static str,
    /// What it must be.
    pub requirement: &'static str,
}

impl SafetyConfig {
    /// Checks every bound.
    ///
    /// # Errors
    /// The first bad field.
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let bad = |field, requirement| Err(SafetyConfigError { field, requirement });
        for (lo, hi) in self.position_lower.iter().zip(&self.position_upper) {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad("position limits", "lower < upper");
            }
        }
        if !(self.position_margin.is_finite() && self.position_margin >= 0.0) {
            return bad("position_margin", ">= 0");
        }
        if !self.joint_velocity.iter().all(|v| positive(*v)) {
            return bad("joint_velocity", "> 0");
        }
        if !self.joint_acceleration.iter().all(|v| positive(*v)) {
            return bad("joint_acceleration", "> 0");
        }
        let scalars = [
            ("max_translation", self.max_translation),
            ("max_rotation", self.max_rotation),
            ("max_force", self.max_force),
            ("max_torque", self.max_torque),
            ("hold_deceleration", self.hold_deceleration),
        ];
        for (field, v) in scalars {
            if !positive(v) {
                return bad(field, "> 0");
            }
        }
        Ok(())
    }
}

/// Health of the force/torque input this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorHealth {
    /// A usable wrench.
    Ok,
    /// No new sample for too long.
    Stale,
    /// Saturated or over range.
    Saturated,
    /// Device error, or a non-finite conditioned value.
    Error,
}

/// The inputs checked before the controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PreCheck {
    /// Measured joints, rad.
    pub q_measured: [f64; 7],
    /// Conditioned wrench at the effector, base frame.
    pub wrench: Wrench,
    /// Sensor state.
    pub sensor: SensorHealth,
    /// FRI quality is OK or better.
    pub quality_ok: bool,
    /// The KRC left command mode without being asked.
    pub fallback: bool,
    /// The measurement before and the command sent since, to check that the arm moved as a
    /// real arm can (`None`: no measurement before, e.g. the first of a stream).
    pub motion: Option<MeasuredMotion>,
}

/// What the measured joints are checked against: the previous measurement, the last command
/// and the time between the two measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasuredMotion {
    /// The previous fresh measurement, rad.
    pub q_previous: [f64; 7],
    /// The joint command sent in answer to the previous measurement, rad (`None` when none
    /// was: the first cycle of command mode, monitor mode).
    pub q_commanded: Option<[f64; 7]>,
    /// Time between the two measurements, s (> 0).
    pub elapsed_s: f64,
}

/// Relative slack on rate limits: the controller saturates exactly at the limit, so only a
/// real excess (not rounding) is a fault.
const RATE_SLACK: f64 = 1e-6;

/// Latches the first violation; see the module doc.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supervisor {
    config: SafetyConfig,
    fault: Option<Fault>,
}

impl Supervisor {
    /// A supervisor with no fault.
    ///
    /// # Errors
    /// A bad bound.
    pub fn new(config: SafetyConfig) -> Result<Self, SafetyConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            fault: None,
        })
    }

    /// Bounds in use.
    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    /// New bounds (a reload); a latched fault stays.
    ///
    /// # Errors
    /// A bad bound (the old ones stay).
    pub fn set_config(&mut self, config: SafetyConfig) -> Result<(), SafetyConfigError> {
        config.validate()?;
        self.config = config;
        Ok(())
    }

    /// The latched fault.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// Clears the latched fault (an operator action).
    pub fn clear(&mut self) -> Option<Fault> {
        self.fault.take()
    }

    /// Latches `fault` unless one is latched already; returns the latched one.
    pub fn latch(&mut self, fault: Fault) -> Fault {
        *self.fault.get_or_insert(fault)
    }

    /// Checks the measured inputs; latches and returns the first violation.
    pub fn check_inputs(&mut self, cycle: u64, input: &PreCheck) -> Option<Fault> {
        let fault = fault_at(cycle);
        let found = if input.fallback {
            Some(fault(FaultKind::Fallback, f64::NAN, f64::NAN))
        } else if !input.quality_ok {
            Some(fault(FaultKind::FriQuality, f64::NAN, f64::NAN))
        } else if input.q_measured.iter().any(|q| !q.is_finite()) {
            Some(fault(FaultKind::NonFinite, f64::NAN, f64::NAN))
        } else if let Some(f) = self.check_measured_joints(cycle, input) {
            Some(f)
        } else {
            match input.sensor {
                SensorHealth::Stale => Some(fault(FaultKind::SensorStale, f64::NAN, f64::NAN)),
                SensorHealth::Saturated => {
                    Some(fault(FaultKind::SensorSaturated, f64::NAN, f64::NAN))
                }
                SensorHealth::Error => Some(fault(FaultKind::SensorError, f64::NAN, f64::NAN)),
                SensorHealth::Ok => self.check_wrench(cycle, &input.wrench),
            }
        };
        found.map(|f| self.latch(f))
    }

    /// Plausibility of finite measured joints: inside the range, moved no faster than the
    /// command can move them, near the last command.
    fn check_measured_joints(&self, cycle: u64, input: &PreCheck) -> Option<Fault> {
        let c = &self.config;
        let fault = fault_at(cycle);
        // j indexes several parallel per-joint arrays and names the joint in the fault.
        #[allow(clippy::needless_range_loop)]
        for j in 0..7 {
            let q = input.q_measured[j];
            let lo = c.position_lower[j] - MEASURED_RANGE_TOLERANCE_RAD;
            let hi = c.position_upper[j] + MEASURED_RANGE_TOLERANCE_RAD;
            if q < lo {
                return Some(fault(FaultKind::MeasuredPosition(j as u8), q, lo));
            }
            if q > hi {
                return Some(fault(FaultKind::MeasuredPosition(j as u8), q, hi));
            }
        }
        let m = input.motion?;
        let dt = m.elapsed_s;
        if !(dt.is_finite() && dt > 0.0) {
            return None;
        }
        #[allow(clippy::needless_range_loop)]
        for j in 0..7 {
            let q = input.q_measured[j];
            let speed = (q - m.q_previous[j]).abs() / dt;
            let bound = MEASURED_SPEED_FACTOR * c.joint_velocity[j] + MEASURED_STEP_SLACK_RAD / dt;
            // A non-finite previous value (NaN speed) must fault too.
            if speed > bound || speed.is_nan() {
                return Some(fault(FaultKind::MeasuredVelocity(j as u8), speed, bound));
            }
            let Some(q_commanded) = m.q_commanded else {
                continue;
            };
            let off = (q - q_commanded[j]).abs();
            if off > TRACKING_TOLERANCE_RAD || off.is_nan() {
                return Some(fault(
                    FaultKind::MeasuredTracking(j as u8),
                    off,
                    TRACKING_TOLERANCE_RAD,
                ));
            }
        }
        None
    }

    fn check_wrench(&self, cycle: u64, w: &Wrench) -> Option<Fault> {
        let f = w.force.norm();
        let t = w.torque.norm();
        let fault = fault_at(cycle);
        if !(f.is_finite() && t.is_finite()) {
            Some(fault(FaultKind::NonFinite, f64::NAN, f64::NAN))
        } else if f > self.config.max_force {
            Some(fault(FaultKind::Force, f, self.config.max_force))
        } else if t > self.config.max_torque {
            Some(fault(FaultKind::Torque, t, self.config.max_torque))
        } else {
            None
        }
    }

    /// Checks the controller's command against the previous command's joint velocity
    /// `qdot_previous` (rad/s) over `dt` (s); latches and returns the first violation.
    pub fn check_command(
        &mut self,
        cycle: u64,
        out: &ControlOutput,
        qdot_previous: &[f64; 7],
        dt: f64,
    ) -> Option<Fault> {
        let found = self.command_violation(cycle, out, qdot_previous, dt);
        found.map(|f| self.latch(f))
    }

    fn command_violation(
        &self,
        cycle: u64,
        out: &ControlOutput,
        qdot_previous: &[f64; 7],
        dt: f64,
    ) -> Option<Fault> {
        let c = &self.config;
        let fault = fault_at(cycle);
        let finite = out.q_cmd.iter().chain(&out.qdot_cmd).all(|v| v.is_finite())
            && out.x_r.is_finite()
            && out.x_d.is_finite();
        if out.fault.is_some() || !finite || !(dt.is_finite() && dt > 0.0) {
            return Some(fault(FaultKind::NonFinite, f64::NAN, f64::NAN));
        }
        // j indexes several parallel per-joint arrays and names the joint in the fault.
        #[allow(clippy::needless_range_loop)]
        for j in 0..7 {
            let (q, v) = (out.q_cmd[j], out.qdot_cmd[j]);
            let braking = v * v.abs() / (2.0 * c.hold_deceleration);
            let stop = q + braking;
            let lo = c.position_lower[j] + c.position_margin;
            let hi = c.position_upper[j] - c.position_margin;
            if stop < lo {
                return Some(fault(FaultKind::JointPosition(j as u8), stop, lo));
            }
            if stop > hi {
                return Some(fault(FaultKind::JointPosition(j as u8), stop, hi));
            }
            let v_lim = c.joint_velocity[j];
            if v.abs() > v_lim * (1.0 + RATE_SLACK) {
                return Some(fault(FaultKind::JointVelocity(j as u8), v.abs(), v_lim));
            }
            let a = (v - qdot_previous[j]).abs() / dt;
            let a_lim = c.joint_acceleration[j];
            if a > a_lim * (1.0 + RATE_SLACK) + 1e-9 {
                return Some(fault(FaultKind::JointAcceleration(j as u8), a, a_lim));
            }
        }
        let (translation, rotation) = displacement(&out.x_r, &out.x_d);
        if translation > c.max_translation {
            return Some(fault(
                FaultKind::Translation,
                translation,
                c.max_translation,
            ));
        }
        if rotation > c.max_rotation {
            return Some(fault(FaultKind::Rotation, rotation, c.max_rotation));
        }
        None
    }
}

/// `(‖p_a − p_b‖, rotation angle from a to b)`, m and rad in `[0, π]`.
pub fn displacement(a: &DualQuaternion, b: &DualQuaternion) -> (f64, f64) {
    let translation = (a.translation() - b.translation()).norm();
    let angle = (a.conj() * *b).rotation_angle();
    let tau = core::f64::consts::TAU;
    let angle = angle.rem_euclid(tau);
    (translation, angle.min(tau - angle))
}

#[cfg(test)]
mod tests;
