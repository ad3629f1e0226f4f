//! One free-motion run: the closed loop (LWR4+ and inner loop) or the free-flying body (outer
//! loop alone), with the signals of section IV-D recorded along the way.
//!
//! Plant: an ideal joint position servo, `q_measured(t + Δt) = q_cmd(t)` (the LWR4+ in FRI
//! joint-position mode with its servo much faster than 5 ms, as in DQ Robotics' simulations).
//! There is no wrench (free motion), so x_r evolves under the admittance law alone and the
//! inner loop only follows it.

use control::simulation::{AnswerDelay, AnswerTiming};
use control::{
    Admittance, AdmittanceLaw, ControlInput, Controller, Dissipation, GainSpec, Gains, Wrench,
};
use dq::{DualQuaternion, Matrix6, Vector6};
use kinematics::Lwr4;

use super::desired::DesiredErrorDynamics;
use super::metrics::{PathTravel, SignalAccumulator, SignalSummary};
use super::{DissipationArg, ExperimentArgs, ExperimentError};

/// The initial configuration q0 (rad): `qstart` of DQ Robotics' LWR4 example
/// `kuka_kinematic_control.m`, elbow and shoulder bent, away from the joint limits.
pub const Q0: [f64; 7] = [0.0, 0.3770, 0.1257, -0.5655, 0.0, 0.0, 0.0];

/// Every how many control steps a point of a plotted time series is kept (50 ms at 5 ms).
pub const SERIES_DECIMATION: usize = 10;

/// What every run shares: robot, gains, timing.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    /// The robot model (DQ Robotics' LWR4 with the 0.078 m flange as effector).
    pub robot: Lwr4,
    /// The paper's gains (law and switching set per run).
    pub gains: Gains,
    /// Sample time (s).
    pub dt: f64,
    /// Length of each run (s).
    pub duration: f64,
    /// Initial joints (rad).
    pub q0: [f64; 7],
    /// x0 = FK(q0).
    pub x0: DualQuaternion,
    /// Which measurement each command is computed from (`--answer`).
    pub answer: AnswerTiming,
}

impl Setup {
    /// The paper's gains (section IV) and the arguments' timing.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidParameter`] if the control crate refuses the gains.
    pub fn paper(args: &ExperimentArgs) -> Result<Self, ExperimentError> {
        let mut spec = GainSpec::paper();
        spec.admittance.inertia = dq::Matrix3::identity() * 1.5;
        spec.admittance.mass = 1.5;
        spec.admittance.damping = Matrix6::identity() * 300.0;
        spec.admittance.k_p = dq::Matrix3::identity() * 80.0;
        spec.admittance.k_phi = dq::Matrix3::identity() * 80.0;
        spec.inner.k_p = Matrix6::identity() * 25.0;
        spec.inner.k_d = Matrix6::identity() * 10.0;
        spec.inner.k_dis = 1.0;
        spec.limits.joint_velocity = dq::Vector7::repeat(0.2);
        spec.options.dissipation = match args.dissipation {
            DissipationArg::NullSpace => Dissipation::NullSpace,
            DissipationArg::Printed => Dissipation::Printed,
        };
        let gains = Gains::new(spec).map_err(|_| ExperimentError::InvalidParameter {
            name: "gains",
            reason: "refused by the control crate",
        })?;
        let robot = Lwr4::with_flange();
        let x0 = robot.fk(&Q0.into());
        Ok(Self {
            robot,
            gains,
            dt: args.dt,
            duration: args.duration,
            q0: Q0,
            x0,
            answer: args.answer.timing(),
        })
    }

    /// Number of control steps in a run.
    pub fn steps(&self) -> usize {
        (self.duration / self.dt).round() as usize
    }

    /// The gains with the given law and outer-loop switching.
    pub fn gains_for(&self, law: AdmittanceLaw, outer_switching: bool) -> Gains {
        let mut options = *self.gains.options();
        options.law = law;
        options.outer_switching = outer_switching;
        self.gains.with_options(options)
    }

    /// `M_d`, `B_d` and `K_d = diag(K_φ, K_p)` of the desired error dynamics.
    pub fn desired_dynamics(&self, e0: &Vector6) -> Result<DesiredErrorDynamics, ExperimentError> {
        let spec = self.gains.spec().admittance;
        let mut inertia = Matrix6::zeros();
        inertia
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&spec.inertia);
        inertia
            .fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(dq::Matrix3::identity() * spec.mass));
        let mut stiffness = Matrix6::zeros();
        stiffness
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&spec.k_phi);
        stiffness.fixed_view_mut::<3, 3>(3, 3).copy_from(&spec.k_p);
        DesiredErrorDynamics::new(&inertia, &spec.damping, &stiffness, self.dt, e0)
    }
}

/// `e = 2 vec6(log x_d^r)` with `x_d^r = x_r* x_d`, logged on the short way (eq. 17).
pub fn pose_error(x_r: &DualQuaternion, x_d: &DualQuaternion) -> Vector6 {
    (x_r.conj() * *x_d).switched_log().vec6() * 2.0
}

/// Decimated time series of one run, for the figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ErrorSeries {
    /// Time (s).
    pub t: Vec<f64>,
    /// `||e(t)||` of the reference pose x_r.
    pub error_norm: Vec<f64>,
    /// `||e_d(t)||`.
    pub desired_norm: Vec<f64>,
    /// `||2 log(x* x_d)||` of the measured end-effector pose x (closed loop only).
    pub tracking_norm: Vec<f64>,
}

impl ErrorSeries {
    fn push(&mut self, t: f64, error: f64, desired: f64, tracking: f64) {
        self.t.push(t);
        self.error_norm.push(error);
        self.desired_norm.push(desired);
        self.tracking_norm.push(tracking);
    }
}

/// Outcome of one closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopRun {
    /// The discrepancy `ẽ(t) = | ||e_d(t)|| − ||e(t)|| |`.
    pub discrepancy: SignalSummary,
    /// `||vec8 ẍ_r(t)||` (outer-loop control signal).
    pub outer_effort: SignalSummary,
    /// `||u(t)||` (inner-loop control signal, rad/s²).
    pub inner_effort: SignalSummary,
    /// `||e(0)||`.
    pub initial_error_norm: f64,
    /// `||e(T)||`.
    pub final_error_norm: f64,
    /// `||2 log(x(T)* x_d)||` of the measured end-effector at the end.
    pub final_tracking_error_norm: f64,
    /// Total angle the measured end-effector turned (rad).
    pub rotation_travel_rad: f64,
    /// Length of the end-effector's path (m).
    pub translation_travel_m: f64,
    /// Steps in which the joint speed saturation was active.
    pub saturated_steps: usize,
    /// Largest excursion past a joint position limit along the run (rad; 0 if none).
    pub joint_limit_excess_rad: f64,
    /// Time series (only when asked for).
    pub series: Option<ErrorSeries>,
}

/// Accumulates the signals of one closed-loop run, step by step: the in-process loop
/// ([`closed_loop`]) and the through-stack one (`stack`, from the daemon's session log) feed
/// it the same quantities in the same order, so that both give the same [`ClosedLoopRun`].
#[derive(Debug, Clone)]
pub struct RunRecorder {
    x_d: DualQuaternion,
    limits: kinematics::JointLimits<7>,
    dt: f64,
    desired: DesiredErrorDynamics,
    discrepancy: SignalAccumulator,
    outer: SignalAccumulator,
    inner: SignalAccumulator,
    travel: PathTravel,
    series: Option<ErrorSeries>,
    initial_error_norm: f64,
    error_norm: f64,
    saturated_steps: usize,
    joint_limit_excess_rad: f64,
    x: DualQuaternion,
    steps: usize,
}

impl RunRecorder {
    /// Starts at `x_r(0) = x_r0` with the measured pose `x0`, towards `x_d`.
    ///
    /// # Errors
    /// [`ExperimentError::InvalidParameter`] from the desired dynamics.
    pub fn new(
        setup: &Setup,
        x_d: &DualQuaternion,
        x_r0: &DualQuaternion,
        x0: &DualQuaternion,
        keep_series: bool,
    ) -> Result<Self, ExperimentError> {
        let e0 = pose_error(x_r0, x_d);
        let desired = setup.desired_dynamics(&e0)?;
        let mut recorder = Self {
            x_d: *x_d,
            limits: *setup.robot.limits(),
            dt: setup.dt,
            desired,
            discrepancy: SignalAccumulator::new(setup.dt),
            outer: SignalAccumulator::new(setup.dt),
            inner: SignalAccumulator::new(setup.dt),
            travel: PathTravel::new(),
            series: keep_series.then(ErrorSeries::default),
            initial_error_norm: e0.norm(),
            error_norm: e0.norm(),
            saturated_steps: 0,
            joint_limit_excess_rad: 0.0,
            x: *x0,
            steps: 0,
        };
        recorder.travel.push(x0);
        recorder
            .discrepancy
            .push((recorder.desired.error().norm() - recorder.error_norm).abs());
        Ok(recorder)
    }

    /// Before step `k`: the decimated series point.
    pub fn before_step(&mut self) {
        let k = self.steps;
        if let Some(series) = self
            .series
            .as_mut()
            .filter(|_| k.is_multiple_of(SERIES_DECIMATION))
        {
            series.push(
                k as f64 * self.dt,
                self.error_norm,
                self.desired.error().norm(),
                pose_error(&self.x, &self.x_d).norm(),
            );
        }
    }

    /// After a step: its outer and inner effort, whether it saturated, the joints measured
    /// next (rad), the pose measured next, the pose the path length is measured on (the
    /// measured one in process; through the stack the commanded one, free of encoder noise)
    /// and the new reference pose.
    #[allow(clippy::too_many_arguments)]
    pub fn after_step(
        &mut self,
        outer_effort: f64,
        inner_effort: f64,
        saturated: bool,
        q_next: &[f64; 7],
        x_next: &DualQuaternion,
        x_path: &DualQuaternion,
        x_r: &DualQuaternion,
    ) {
        self.outer.push(outer_effort);
        self.inner.push(inner_effort);
        self.saturated_steps += usize::from(saturated);
        let limits = &self.limits;
        for (i, q) in q_next.iter().enumerate() {
            let excess = (q - limits.position_upper[i]).max(limits.position_lower[i] - q);
            self.joint_limit_excess_rad = self.joint_limit_excess_rad.max(excess);
        }
        self.x = *x_next;
        self.travel.push(x_path);
        self.desired.advance();
        self.error_norm = pose_error(x_r, &self.x_d).norm();
        self.discrepancy
            .push((self.desired.error().norm() - self.error_norm).abs());
        self.steps += 1;
    }

    /// The run's outcome.
    pub fn finish(mut self) -> ClosedLoopRun {
        let final_tracking_error_norm = pose_error(&self.x, &self.x_d).norm();
        if let Some(series) = self.series.as_mut() {
            series.push(
                self.steps as f64 * self.dt,
                self.error_norm,
                self.desired.error().norm(),
                final_tracking_error_norm,
            );
        }
        ClosedLoopRun {
            discrepancy: self.discrepancy.summary(),
            outer_effort: self.outer.summary(),
            inner_effort: self.inner.summary(),
            initial_error_norm: self.initial_error_norm,
            final_error_norm: self.error_norm,
            final_tracking_error_norm,
            rotation_travel_rad: self.travel.rotation_rad(),
            translation_travel_m: self.travel.translation_m(),
            saturated_steps: self.saturated_steps,
            joint_limit_excess_rad: self.joint_limit_excess_rad,
            series: self.series,
        }
    }
}

/// Free motion of the LWR4+ from q0 (x_r(0) = x0) towards `x_d` under `law`.
///
/// # Errors
/// [`ExperimentError::ControlFault`] if the controller faults.
pub fn closed_loop(
    setup: &Setup,
    law: AdmittanceLaw,
    x_d: &DualQuaternion,
    label: &str,
    keep_series: bool,
) -> Result<ClosedLoopRun, ExperimentError> {
    let gains = setup.gains_for(law, true);
    let fault = |time: f64, fault: String| ExperimentError::ControlFault {
        run: label.to_string(),
        time,
        fault,
    };
    let mut controller = Controller::new(setup.robot, setup.q0, Some(*x_d))
        .map_err(|f| fault(0.0, f.to_string()))?;
    let mut recorder = RunRecorder::new(setup, x_d, &controller.x_r(), &setup.x0, keep_series)?;
    let mut q_measured = setup.q0;
    let mut delay = AnswerDelay::new(setup.answer);
    for k in 0..setup.steps() {
        recorder.before_step();
        let input = delay.input(ControlInput {
            q_measured,
            wrench_base: Wrench::ZERO,
            dt: setup.dt,
        });
        let output = controller.step(&input, &gains);
        if let Some(f) = output.fault {
            return Err(fault(k as f64 * setup.dt, f.to_string()));
        }
        // Ideal servo: the command is the next measurement.
        q_measured = output.q_cmd;
        let x = setup.robot.fk(&q_measured.into());
        recorder.after_step(
            output.x_r_ddot.vec8().norm(),
            dq::Vector7::from(output.u).norm(),
            output.flags.velocity_saturated,
            &q_measured,
            &x,
            &x,
            &controller.x_r(),
        );
    }
    Ok(recorder.finish())
}

/// Outcome of one free-flying-body run.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeBodyRun {
    /// `||e(0)||` (short-way measure).
    pub initial_error_norm: f64,
    /// `||e(T)||`.
    pub final_error_norm: f64,
    /// Total angle the body turned (rad).
    pub rotation_travel_rad: f64,
    /// Length of the body origin's path (m).
    pub translation_travel_m: f64,
    /// Whether eq. 17 picked −x_d^r at the first step.
    pub switched_at_start: bool,
    /// Decimated poses of the body, starting at the identity.
    pub path: Vec<DualQuaternion>,
}

/// A free-flying body at the identity, at rest, pulled towards `x_d = x_d^r` by ACLog with
/// or without the switching of eq. 17 (the body is x_r: perfect tracking).
///
/// # Errors
/// [`ExperimentError::ControlFault`] if the outer loop produces a non-finite state.
pub fn free_body(
    setup: &Setup,
    x_dr: &DualQuaternion,
    switching: bool,
    label: &str,
) -> Result<FreeBodyRun, ExperimentError> {
    let gains = setup.gains_for(AdmittanceLaw::AcLog, switching);
    let x_d = *x_dr;
    let mut body = Admittance::at_rest(DualQuaternion::ONE);
    let mut travel = PathTravel::new();
    let mut path = vec![body.x_r];
    travel.push(&body.x_r);
    let initial_error_norm = pose_error(&body.x_r, &x_d).norm();
    let mut switched_at_start = false;
    for k in 0..setup.steps() {
        let fault = |reason: String| ExperimentError::ControlFault {
            run: label.to_string(),
            time: k as f64 * setup.dt,
            fault: reason,
        };
        let step = body
            .step(&x_d, &Wrench::ZERO, &gains, setup.dt)
            .map_err(|f| fault(f.to_string()))?;
        if k == 0 {
            switched_at_start = step.switched;
        }
        if !body.x_r.is_finite() || !body.zeta.iter().all(|v| v.is_finite()) {
            return Err(fault("non-finite free-body state".to_string()));
        }
        travel.push(&body.x_r);
        if (k + 1) % SERIES_DECIMATION == 0 {
            path.push(body.x_r);
        }
    }
    Ok(FreeBodyRun {
        initial_error_norm,
        final_error_norm: pose_error(&body.x_r, &x_d).norm(),
        rotation_travel_rad: travel.rotation_rad(),
        translation_travel_m: travel.translation_m(),
        switched_at_start,
        path,
    })
}
