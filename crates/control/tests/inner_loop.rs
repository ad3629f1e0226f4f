//! Inner loop: the log-space solution equals eq. 20's pseudo-inverse solution, Theorem 4's
//! error dynamics, dissipation forms, determinism, faults and bumpless start.

mod common;

use common::*;
use control::{
    ControlFault, ControlInput, Controller, Dissipation, GainSpec, Gains, InnerState, InputField,
    Kinematics, Options, Reference, Wrench, inner_step,
};
use dq::{DualQuaternion, Matrix8, Vector3, Vector6, Vector7, c8, q8, q8_dot};
use kinematics::Lwr4;
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// eq. 20 written out with 8×8 Hamilton matrices as printed (with `x_r` for `x_d`) and an
/// SVD pseudo-inverse of the 8×7 `N` (rank 6) — independent of the crate's 6-D formulation.
fn eq20_reference(kin: &Kinematics, r: &Reference, q_dot: &Vector7, gains: &Gains) -> Vector7 {
    let x_tilde = kin.x.conj() * r.x;
    let sigma = if x_tilde.p.w < 0.0 { -1.0 } else { 1.0 };
    let a = x_tilde.scale(sigma);
    let y = a.log().vec6();
    let q = q8(&a);
    let n = r.x.haminus8() * c8() * kin.j * sigma;
    let a_mat: Matrix8 = r.x_dot.haminus8() * c8() * sigma;
    let a_dot: Matrix8 = r.x_ddot.haminus8() * c8() * sigma;
    let n_dot = (r.x_dot.haminus8() * c8() * kin.j + r.x.haminus8() * c8() * kin.j_dot) * sigma;
    let a_vec = n * q_dot + a_mat * kin.x.vec8();
    let q_pinv = (q.transpose() * q).try_inverse().expect("Q8 full rank") * q.transpose();
    let y_dot: Vector6 = q_pinv * a_vec;
    let a_y = -(gains.spec().inner.k_d * y_dot) - gains.spec().inner.k_p * y;
    let z =
        q8_dot(&a, &y_dot) * y_dot - a_dot * kin.x.vec8() - a_mat * kin.j * q_dot - n_dot * q_dot;
    let n_dyn = DMatrix::from_column_slice(8, 7, n.as_slice());
    let pinv = n_dyn.pseudo_inverse(1e-10 * n.norm()).expect("SVD");
    let rhs = q * a_y + z;
    let u = pinv * DMatrix::from_column_slice(8, 1, rhs.as_slice());
    Vector7::from_column_slice(u.as_slice())
}

#[test]
fn log_space_solution_equals_the_pseudo_inverse_of_eq_20() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let gains = Gains::paper();
    let robot = Lwr4::with_flange();
    let mut checked = 0;
    let mut sig_min = f64::INFINITY;
    for _ in 0..300 {
        let q = Vector7::from_fn(|i, _| Q0[i] + rng.random_range(-0.5..0.5));
        let q_dot = Vector7::from_fn(|_, _| rng.random_range(-0.2..0.2));
        let (x, j, j_dot) = robot.fk_jacobians(&q, &q_dot);
        let offset = pose(
            [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                1.0,
            ],
            rng.random_range(0.0..2.5),
            [rng.random_range(-0.1..0.1), 0.05, -0.02],
        );
        let reference = Reference {
            x: x * offset,
            x_dot: DualQuaternion::from_vec8(&dq::Vector8::from_fn(|_, _| {
                rng.random_range(-0.3..0.3)
            })),
            x_ddot: DualQuaternion::from_vec8(&dq::Vector8::from_fn(|_, _| {
                rng.random_range(-0.3..0.3)
            })),
        };
        // Make ẋ_r tangent: ẋ_r = ½ (ω + ε v) x_r style twist.
        let twist =
            DualQuaternion::from_vec6(&Vector6::from_fn(|_, _| rng.random_range(-0.2..0.2)));
        let reference = Reference {
            x_dot: (twist * reference.x).scale(0.5),
            ..reference
        };
        let kin = Kinematics { x, j, j_dot };
        let state = InnerState {
            q_cmd: q,
            q_dot,
            singular_direction: Vector6::repeat(0.4),
        };
        let (_, step) = inner_step(&state, &kin, &reference, &gains, DT).expect("finite");
        sig_min = sig_min.min(step.sigma_min);
        if step.lambda_sq > 0.0 {
            continue;
        }
        let expected = eq20_reference(&kin, &reference, &q_dot, &gains);
        let err = (step.u_nom - expected).norm() / expected.norm().max(1.0);
        assert!(err < 1e-8, "u_nom differs from eq. 20 by {err:e}");
        checked += 1;
    }
    eprintln!("eq. 20 check: {checked} samples, smallest sigma_min {sig_min:.4}");
    assert!(checked > 250, "only {checked} non-singular samples");
}

/// Theorem 4: with a fixed reference offset and no limits active, `‖ỹ‖` follows
/// `ỹ̈ + 10 ẏ̃ + 25 ỹ = 0`, i.e. `e₀ (1 + 5t) e^{-5t}`. Euler at dt = 5 ms (ω dt = 0.025)
/// keeps the discrepancy below 2 % of `e₀`.
#[test]
fn inner_loop_error_follows_theorem_4() {
    let mut spec = GainSpec::paper();
    spec.limits.joint_velocity = Vector7::repeat(10.0);
    spec.limits.joint_acceleration = Vector7::repeat(1e3);
    let gains = Gains::new(spec).expect("valid");
    let robot = Lwr4::with_flange();
    let mut q = Vector7::from(Q0);
    let target = robot.fk(&q) * pose([0.3, 0.2, 1.0], 0.2, [0.02, -0.01, 0.015]);
    let reference = Reference {
        x: target,
        x_dot: DualQuaternion::ZERO,
        x_ddot: DualQuaternion::ZERO,
    };
    let mut state = InnerState::at_rest(q);
    let mut e0 = None;
    let mut worst: f64 = 0.0;
    for k in 0..600 {
        let (x, j, j_dot) = robot.fk_jacobians(&q, &state.q_dot);
        let (next, step) = inner_step(&state, &Kinematics { x, j, j_dot }, &reference, &gains, DT)
            .expect("finite");
        let e = step.y_tilde.norm();
        let e0 = *e0.get_or_insert(e);
        let t = k as f64 * DT;
        worst = worst.max((e - e0 * (1.0 + 5.0 * t) * (-5.0 * t).exp()).abs());
        state = next;
        q = state.q_cmd;
    }
    let e0 = e0.unwrap_or(1.0);
    eprintln!("theorem 4: e0 {e0:e}, worst discrepancy {worst:e}");
    assert!(worst < 0.02 * e0, "discrepancy {worst:e} of e0 {e0:e}");
}

#[test]
fn null_space_dissipation_does_not_disturb_the_task_and_stops_self_motion() {
    let robot = Lwr4::with_flange();
    for dissipation in [Dissipation::NullSpace, Dissipation::Printed] {
        let gains = Gains::paper().with_options(Options {
            dissipation,
            ..Options::default()
        });
        let q = Vector7::from(Q0);
        let x = robot.fk(&q);
        // Start with a self-motion velocity (in the null space of J, so the pose does not move).
        let (_, j) = robot.fk_jacobian(&q);
        let jd = DMatrix::from_column_slice(8, 7, j.as_slice());
        let svd = jd.svd(false, true);
        let v_t = svd.v_t.expect("V");
        let null = Vector7::from_fn(|i, _| v_t[(6, i)]) * 0.1;
        let mut state = InnerState {
            q_cmd: q,
            q_dot: null,
            singular_direction: Vector6::repeat(0.4),
        };
        // A small pose offset so that ‖ỹ‖ > 0 (the printed form's 1ₙ‖ỹ‖ term acts then).
        let target = x * pose([0.0, 1.0, 0.0], 0.05, [0.01, 0.0, 0.0]);
        let reference = Reference {
            x: target,
            x_dot: DualQuaternion::ZERO,
            x_ddot: DualQuaternion::ZERO,
        };
        let mut qm = q;
        let mut task_kick: f64 = 0.0;
        for k in 0..2000 {
            let (xm, j, j_dot) = robot.fk_jacobians(&qm, &state.q_dot);
            let (next, step) = inner_step(
                &state,
                &Kinematics { x: xm, j, j_dot },
                &reference,
                &gains,
                DT,
            )
            .expect("finite");
            if k == 0 {
                task_kick = (j * step.u_dis).norm();
            }
            state = next;
            qm = state.q_cmd;
        }
        let residual = state.q_dot.norm();
        match dissipation {
            Dissipation::NullSpace => {
                assert!(
                    task_kick < 1e-9,
                    "null-space u_dis moved the task: {task_kick:e}"
                );
                assert!(residual < 1e-3, "self-motion not damped: {residual}");
                let reached = (robot.fk(&qm).conj() * target).switched_log().vec6().norm();
                assert!(reached < 1e-6, "task not reached: {reached:e}");
            }
            Dissipation::Printed => {
                assert!(task_kick > 1e-3, "printed form should act in task space")
            }
        }
    }
}

fn input(q: [f64; 7], t: f64) -> ControlInput {
    let f = Vector3::new(5.0 * (0.7 * t).sin(), -3.0, 2.0 * (1.3 * t).cos());
    ControlInput {
        q_measured: q,
        wrench_base: Wrench::new(f, Vector3::new(0.2, -0.1 * t.cos(), 0.3)),
        dt: DT,
    }
}

#[test]
fn two_runs_are_bit_identical() {
    let run = || {
        let mut sim = arm_loop(
            Gains::paper(),
            pose([1.0, 1.0, 0.0], 0.5, [0.05, 0.0, -0.02]),
            |t, _| input(Q0, t).wrench_base,
        );
        let mut bits = Vec::with_capacity(2000 * 24);
        for _ in 0..2000 {
            let out = sim.step();
            bits.extend(
                out.q_cmd
                    .iter()
                    .chain(out.qdot_cmd.iter())
                    .chain(out.u.iter())
                    .map(|v| v.to_bits()),
            );
            bits.extend(
                out.x_r
                    .vec8()
                    .iter()
                    .chain(out.zeta.iter())
                    .map(|v| v.to_bits()),
            );
            bits.push(out.energy.total.to_bits());
        }
        bits
    };
    assert_eq!(run(), run());
}

#[test]
fn non_finite_input_is_a_typed_fault_and_changes_nothing() {
    let gains = Gains::paper();
    let mut c = Controller::new(Lwr4::with_flange(), Q0, None).expect("valid");
    let mut reference = c;
    for k in 0..20 {
        let good = input(c.q_cmd(), k as f64 * DT);
        let before = c;
        let last = c.step(&good, &gains);
        reference.step(&good, &gains);
        let mut bad_q = good;
        bad_q.q_measured[3] = f64::NAN;
        let mut bad_f = good;
        bad_f.wrench_base.force.y = f64::INFINITY;
        let mut bad_t = good;
        bad_t.wrench_base.torque.z = f64::NAN;
        let cases = [
            (
                bad_q,
                ControlFault::NonFiniteInput {
                    field: InputField::JointPosition,
                },
            ),
            (
                bad_f,
                ControlFault::NonFiniteInput {
                    field: InputField::Force,
                },
            ),
            (
                bad_t,
                ControlFault::NonFiniteInput {
                    field: InputField::Torque,
                },
            ),
            (
                ControlInput { dt: 0.0, ..good },
                ControlFault::InvalidTimeStep,
            ),
            (
                ControlInput {
                    dt: f64::NAN,
                    ..good
                },
                ControlFault::InvalidTimeStep,
            ),
        ];
        for (bad, fault) in cases {
            let after_good = c;
            let out = c.step(&bad, &gains);
            assert_eq!(out.fault, Some(fault));
            assert_eq!(
                out.q_cmd, last.q_cmd,
                "fault output must hold the last good command"
            );
            assert_eq!(c, after_good, "state changed on a fault");
        }
        assert_ne!(before, c);
        assert_eq!(c, reference, "faulty cycles must not perturb later cycles");
    }
    let nan_pose = DualQuaternion::from_vec8(&dq::Vector8::repeat(f64::NAN));
    assert_eq!(
        c.set_desired(nan_pose),
        Err(ControlFault::NonFiniteInput {
            field: InputField::DesiredPose
        })
    );
    assert_eq!(
        c.set_desired(DualQuaternion::ONE.scale(2.0)),
        Err(ControlFault::NotUnit {
            field: InputField::DesiredPose
        })
    );
    let mut q_bad = Q0;
    q_bad[0] = f64::NEG_INFINITY;
    assert!(Controller::new(Lwr4::with_flange(), q_bad, None).is_err());
}

#[test]
fn start_is_bumpless() {
    let gains = Gains::paper();
    let mut c = Controller::new(Lwr4::with_flange(), Q0, None).expect("valid");
    let x0 = c.x_r();
    for _ in 0..1000 {
        let out = c.step(
            &ControlInput {
                q_measured: c.q_cmd(),
                wrench_base: Wrench::ZERO,
                dt: DT,
            },
            &gains,
        );
        let moved = moved_from_start(&out.q_cmd);
        assert!(moved < 1e-12, "start not bumpless: {moved:e}");
        assert!(out.x_r.max_abs_diff(&x0) < 1e-12);
    }
    // Reset at a new measured configuration is bumpless too.
    let q1 = [0.0, 0.5, 0.0, -1.0, 0.0, 0.5, 0.0];
    c.reset(q1, None).expect("valid");
    let out = c.step(
        &ControlInput {
            q_measured: q1,
            wrench_base: Wrench::ZERO,
            dt: DT,
        },
        &gains,
    );
    assert!(
        out.q_cmd
            .iter()
            .zip(q1.iter())
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    assert!(out.qdot_cmd.iter().all(|v| v.abs() < 1e-9));
}
