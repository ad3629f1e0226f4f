//! Apparent impedance (constant wrench → static displacement), passivity (Theorem 2) and the
//! stiffness algebra (Lemma 1, eq. 13).

mod common;

use common::*;
use control::simulation::{FreeBody, WrenchProfile};
use control::stiffness::{
    acim_stiffness_matrix, acim_stiffness_wrench, aclog_stiffness_wrench, k_phi_prime,
    stiffness_matrix, w_inv_transpose_times,
};
use control::{AdmittanceLaw, GainSpec, Gains, Options, Wrench};
use dq::{DualQuaternion, Matrix3, Quaternion, Vector3, Vector6, i_bar, q4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_pose(rng: &mut ChaCha8Rng, max_angle: f64, max_t: f64) -> DualQuaternion {
    let axis = Vector3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let t = Vector3::new(
        rng.random_range(-max_t..max_t),
        rng.random_range(-max_t..max_t),
        rng.random_range(-max_t..max_t),
    );
    pose(axis.into(), rng.random_range(0.0..max_angle), t.into())
}

/// Settling after 40 s leaves `e^{-0.267·40} ≈ 2e-5` of the transient; the discrete
/// equilibrium is exact (ζ = 0 gives K_d' y = -I#ς). Tolerance: 5e-4 relative.
const SETTLE_STEPS: usize = 8000;
const STATIC_TOL: f64 = 5e-4;

#[test]
fn constant_force_settles_at_f_over_k_along_each_principal_axis() {
    // Full (rotated) translational stiffness with principal stiffnesses 60, 120, 240 N/m.
    let u = Quaternion::from_axis_angle(&Vector3::new(1.0, 2.0, -0.5).normalize(), 0.7)
        .rotation_matrix();
    let gammas = [60.0, 120.0, 240.0];
    let mut spec = GainSpec::paper();
    spec.admittance.k_p = u * Matrix3::from_diagonal(&Vector3::from(gammas)) * u.transpose();
    let gains = Gains::new(spec).expect("SPD");
    for (axis, gamma) in gammas.iter().enumerate() {
        let f_r = u.column(axis) * 6.0;
        let r0 = kinematics::Lwr4::with_flange()
            .fk(&dq::Vector7::from(Q0))
            .p
            .rotation_matrix();
        let f_base: Vector3 = r0 * f_r;
        let mut sim = arm_loop(gains, DualQuaternion::ONE, move |_, _| {
            Wrench::new(f_base, Vector3::zeros())
        });
        let mut out = sim.step();
        for _ in 0..SETTLE_STEPS {
            out = sim.step();
        }
        let expected = r0 * (f_r / *gamma);
        let moved = out.x_r.translation() - out.x_d.translation();
        assert!(
            (moved - expected).norm() < STATIC_TOL * expected.norm(),
            "axis {axis}: {moved} vs {expected}"
        );
        let ee_moved = out.x.translation() - out.x_d.translation();
        assert!(
            (ee_moved - expected).norm() < 1e-3 * expected.norm(),
            "end-effector {ee_moved}"
        );
        assert!(
            DualQuaternion::from_rotation(out.x_r.p.conj() * out.x_d.p)
                .short_way()
                .rotation_angle()
                < 1e-9,
            "a force along a principal axis rotated x_r"
        );
    }
}

#[test]
fn constant_torque_settles_at_tau_over_k_phi() {
    // ACLog's rotational stiffness is linear in the angle (Remark 1), so even a large torque
    // gives exactly τ / K_φ: 40 Nm / 80 → 0.5 rad.
    for (axis, magnitude) in [([0.0, 0.0, 1.0], 8.0), ([0.6, -0.8, 0.0], 40.0)] {
        let a = Vector3::from(axis);
        let mut body = FreeBody::with_displacement(DualQuaternion::ONE);
        let torque = WrenchProfile::Constant(Wrench::new(Vector3::zeros(), a * magnitude));
        for k in 0..SETTLE_STEPS {
            body.step(&torque.at(k as f64 * DT), &Gains::paper(), DT)
                .expect("finite");
        }
        let rel = body.pose().conj() * body.x_d; // x_d^r
        let angle_axis = rel.switched_log().vec6().fixed_rows::<3>(0) * 2.0;
        let expected = -a * (magnitude / 80.0);
        assert!(
            (angle_axis - expected).norm() < STATIC_TOL * expected.norm(),
            "{angle_axis} vs {expected}"
        );
    }
}

#[test]
fn energy_never_grows_in_free_motion() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
        let gains = Gains::paper().with_options(Options {
            law,
            ..Options::default()
        });
        for _ in 0..20 {
            let mut body = FreeBody::with_displacement(random_pose(&mut rng, 3.0, 0.3));
            let mut previous = f64::INFINITY;
            for _ in 0..3000 {
                let e = body
                    .step(&Wrench::ZERO, &gains, DT)
                    .expect("finite")
                    .energy
                    .total;
                assert!(e <= previous, "{law:?}: energy grew {previous} -> {e}");
                previous = e;
            }
        }
    }
}

/// Under a wrench, `E_{k+1} - E_k ≤ dt·P_in,k + tol` per step, with `P_in = -ζ_{k+1}ᵀ I# ς^r`.
/// The scheme's energy balance differs from the continuous one by `O(dt²)` per step; the
/// tolerance stated is `1e-3 · dt · (|P_in| + P_dissipated) + 1e-12` J.
#[test]
fn energy_growth_is_bounded_by_the_power_put_in() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
        let gains = Gains::paper().with_options(Options {
            law,
            ..Options::default()
        });
        for _ in 0..10 {
            let mut body = FreeBody::with_displacement(random_pose(&mut rng, 1.0, 0.1));
            let f = Vector3::new(
                rng.random_range(-20.0..20.0),
                rng.random_range(-20.0..20.0),
                rng.random_range(-20.0..20.0),
            );
            let tau = Vector3::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
            );
            let profile = WrenchProfile::Window {
                start: 1.0,
                end: 6.0,
                wrench: Wrench::new(f, tau),
            };
            let mut prev = body.step(&profile.at(0.0), &gains, DT).expect("finite");
            let mut worst: f64 = 0.0;
            let (mut total_in, e0) = (0.0, prev.energy.total);
            for k in 1..3000 {
                let step = body
                    .step(&profile.at(k as f64 * DT), &gains, DT)
                    .expect("finite");
                let grown = step.energy.total - prev.energy.total;
                let tol = 1e-3 * DT * (prev.power_in.abs() + prev.power_dissipated) + 1e-12;
                worst = worst.max(grown - DT * prev.power_in - tol);
                total_in += DT * prev.power_in;
                prev = step;
            }
            eprintln!(
                "{law:?}: worst excess {worst:e} J, total in {total_in:.4} J, E change {:.4} J",
                prev.energy.total - e0
            );
            assert!(
                worst <= 0.0,
                "{law:?}: energy grew by {worst:e} J more than the power put in"
            );
            assert!(prev.energy.total - e0 <= total_in + 1e-9);
        }
    }
}

#[test]
fn k_d_prime_is_invertible_and_lemma_1_forms_agree() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut spec = GainSpec::paper();
    spec.admittance.k_phi = Matrix3::new(90.0, 10.0, -5.0, 10.0, 60.0, 3.0, -5.0, 3.0, 40.0);
    spec.admittance.k_p = Matrix3::new(200.0, -30.0, 0.0, -30.0, 100.0, 20.0, 0.0, 20.0, 50.0);
    let gains = Gains::new(spec).expect("SPD");
    let s = gains.spec().admittance;
    for _ in 0..1000 {
        let a = random_pose(&mut rng, core::f64::consts::PI, 1.0).short_way();
        let r = a.p;
        // eq. 13: K_φ' = 2 Ī H⁻4(r*) Q4⁺ᵀ K_φ.
        let q = q4(&r);
        let q_pinv = (q.transpose() * q)
            .try_inverse()
            .expect("Q4 full column rank")
            * q.transpose();
        let eq13 = i_bar() * r.conj().haminus4() * q_pinv.transpose() * s.k_phi * 2.0;
        let lemma = k_phi_prime(&r, &s.k_phi);
        assert!(
            (eq13 - lemma).amax() < 1e-10 * lemma.amax(),
            "eq. 13 vs 4 W^-T K_phi"
        );
        let w = Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        assert!(
            (w_inv_transpose_times(&r, &w) - dq::w_matrix_inv(&r).transpose() * w).amax() < 1e-12
        );
        let k = stiffness_matrix(&a, &gains);
        let sv = k.singular_values();
        assert!(sv.min() > 1e-3 * sv.max(), "K_d' near singular: {sv}");
        let y: Vector6 = a.log().vec6();
        assert!((aclog_stiffness_wrench(&a, &y, &gains) - k * y).amax() < 1e-9);
        let h = Vector6::new(
            r.x,
            r.y,
            r.z,
            a.translation().x,
            a.translation().y,
            a.translation().z,
        );
        assert!(
            (acim_stiffness_wrench(&a, &gains) - acim_stiffness_matrix(&a, &gains) * h).amax()
                < 1e-9
        );
    }
}
