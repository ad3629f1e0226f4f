//! Outer-loop claims: linear error dynamics, the special cases of Fig. 7, Fig. 2, apparent
//! impedance and passivity.

mod common;

use common::*;
use control::simulation::{FreeBody, WrenchProfile};
use control::{AdmittanceLaw, Gains, Options, Wrench};
use dq::{DualQuaternion, Vector3};

fn options(law: AdmittanceLaw, outer_switching: bool) -> Options {
    Options {
        law,
        outer_switching,
        ..Options::default()
    }
}

/// Free motion under ACLog, closed loop on the arm: the error `e = 2 vec6(log x_d^r)` follows
/// the desired linear dynamics `M_d ë + B_d ė + K_d e = 0` per axis.
///
/// Derived bound: the integrator maps each axis mode `(e, ė)` linearly; its slow eigenvalue
/// differs from `exp(λ₁ dt)` by a rate error `δ = |ln μ₁ / dt - λ₁| = 1.8e-4 /s` (paper gains,
/// dt = 5 ms), so the slow-mode error is at most `δ t e^{λ₁ t} ≤ δ / (e |λ₁|) = 2.5e-4 |e₀|`;
/// the fast mode has amplitude `|λ₁/(λ₂-λ₁)| = 1.3e-3 |e₀|` and decays within 0.1 s in both,
/// its discrete/continuous difference is at most 1.3e-3·0.13 = 1.7e-4 |e₀|. Bound stated:
/// discrepancy `| ‖e_d(t)‖ - ‖e(t)‖ | ≤ 5e-4 ‖e₀‖`.
#[test]
fn free_motion_follows_the_desired_linear_dynamics() {
    let x_dr = pose([0.2, -0.4, 0.9], 0.8, [0.06, -0.04, 0.03]);
    let mut sim = arm_loop(Gains::paper(), x_dr, |_, _| Wrench::ZERO);
    let e0_rot = x_dr.log().vec6().fixed_rows::<3>(0).norm() * 2.0;
    let e0_tr = x_dr.translation().norm();
    let e0 = (e0_rot * e0_rot + e0_tr * e0_tr).sqrt();
    let mut worst: f64 = 0.0;
    let mut worst_ee: f64 = 0.0;
    let mut log_tail = Vec::new();
    for k in 0..7000 {
        let out = sim.step();
        let t = k as f64 * DT;
        let (er, et) = (
            linear_mode(1.5, 300.0, 80.0, e0_rot, t),
            linear_mode(1.5, 300.0, 80.0, e0_tr, t),
        );
        let desired = (er * er + et * et).sqrt();
        let actual = error_norm(&out.y_dr);
        worst = worst.max((desired - actual).abs());
        if k > 200 {
            worst_ee = worst_ee.max((desired - ee_error(&out)).abs());
        }
        if k % 1000 == 0 && k > 0 {
            log_tail.push((t, actual));
        }
        assert!(out.fault.is_none());
    }
    eprintln!(
        "free motion: e0 {e0:.4}, outer discrepancy {worst:e}, end-effector discrepancy {worst_ee:e}"
    );
    assert!(
        worst <= 5e-4 * e0,
        "discrepancy {worst:e} > bound {:e}",
        5e-4 * e0
    );
    // Exponential decay: the log of the norm falls at the slow rate, the root of
    // m s² + d s + k = 0 nearer zero: λ₁ = (-d + √(d² - 4 m k)) / 2m = -0.26702 /s.
    let (m, d, k) = (1.5, 300.0, 80.0);
    let slow = (-d + f64::sqrt(d * d - 4.0 * m * k)) / (2.0 * m);
    for w in log_tail.windows(2) {
        let rate = (w[1].1 / w[0].1).ln() / (w[1].0 - w[0].0);
        assert!(
            (rate - slow).abs() < 0.003,
            "decay rate {rate}, expected {slow}"
        );
    }
    // The end-effector itself (through the inner loop) follows within the inner loop's lag.
    assert!(worst_ee < 0.05 * e0, "end-effector discrepancy {worst_ee}");
}

fn final_error_after(law: AdmittanceLaw, x_dr: DualQuaternion, seconds: f64) -> (f64, f64, f64) {
    let gains = Gains::paper().with_options(options(law, true));
    let mut sim = arm_loop(gains, x_dr, |_, _| Wrench::ZERO);
    let mut first = None;
    let mut last = 0.0;
    let mut ee = 0.0;
    for _ in 0..(seconds / DT) as usize {
        let out = sim.step();
        assert!(out.fault.is_none(), "{:?}", out.fault);
        first.get_or_insert(error_norm(&out.y_dr));
        last = error_norm(&out.y_dr);
        ee = ee_error(&out);
    }
    (first.unwrap_or(0.0), last, ee)
}

#[test]
fn case1_acim_is_trapped_at_pi_while_aclog_converges() {
    let x_dr = about_k(core::f64::consts::FRAC_PI_2);
    let (start, end, _) = final_error_after(AdmittanceLaw::AcIm, x_dr, 35.0);
    assert!(
        (end - start).abs() < 1e-6 * start,
        "ACIm moved: {start} -> {end}"
    );
    let (start, end, ee) = final_error_after(AdmittanceLaw::AcLog, x_dr, 35.0);
    assert!(
        end < 1e-3 * start,
        "ACLog did not converge: {start} -> {end}"
    );
    assert!(ee < 1e-2, "end-effector error {ee}");
}

#[test]
fn case2_acim_is_much_slower_near_pi() {
    let x_dr = about_k(core::f64::consts::FRAC_PI_2 - 0.002);
    let (s_im, e_im, _) = final_error_after(AdmittanceLaw::AcIm, x_dr, 10.0);
    let (s_log, e_log, _) = final_error_after(AdmittanceLaw::AcLog, x_dr, 10.0);
    eprintln!("case 2 after 10 s: ACIm {s_im:.4} -> {e_im:.4}, ACLog {s_log:.4} -> {e_log:.4}");
    assert!(e_log < 0.1 * s_log, "ACLog {s_log} -> {e_log}");
    assert!(e_im > 0.8 * s_im, "ACIm {s_im} -> {e_im}");
}

#[test]
fn case3_minus_one_nothing_moves() {
    for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
        let gains = Gains::paper().with_options(options(law, true));
        let mut sim = arm_loop(gains, -DualQuaternion::ONE, |_, _| Wrench::ZERO);
        for _ in 0..2000 {
            let out = sim.step();
            let moved = moved_from_start(&out.q_cmd);
            assert!(moved < 1e-12, "{law:?} moved {moved}");
            assert!(error_norm(&out.y_dr) < 1e-12);
        }
    }
}

#[test]
fn case4_short_way() {
    let x_dr = about_k(core::f64::consts::PI + 0.5);
    let gains = Gains::paper();
    let mut body = FreeBody::with_displacement(x_dr);
    for _ in 0..7000 {
        body.step(&Wrench::ZERO, &gains, DT).expect("finite");
    }
    assert!(
        body.rotation_travelled < 1.0 + 1e-3,
        "travelled {}",
        body.rotation_travelled
    );
    assert!((body.pose().conj() * x_dr).switched_log().vec6().norm() < 1e-3);
    // On the arm too: ACLog and ACIm both decay and the end-effector reaches x_d.
    for law in [AdmittanceLaw::AcLog, AdmittanceLaw::AcIm] {
        let (start, end, ee) = final_error_after(law, x_dr, 35.0);
        assert!(
            (start - 1.0).abs() < 0.01 && end < 2e-3,
            "{law:?}: {start} -> {end}"
        );
        assert!(ee < 1e-2);
    }
}

#[test]
fn fig2_unwinding_with_and_without_switching() {
    let x_d1 = about_k(core::f64::consts::PI + 0.1);
    let x_d2 =
        -DualQuaternion::ONE * DualQuaternion::from_translation(&Vector3::new(0.3, 0.0, 0.0));
    let run = |x_dr: DualQuaternion, switching: bool| {
        let gains = Gains::paper().with_options(options(AdmittanceLaw::AcLog, switching));
        let mut body = FreeBody::with_displacement(x_dr);
        for _ in 0..10_000 {
            body.step(&WrenchProfile::Zero.at(0.0), &gains, DT)
                .expect("finite");
        }
        let residual = (body.pose().conj() * x_dr).switched_log().vec6().norm();
        (
            body.rotation_travelled,
            body.translation_travelled,
            residual,
        )
    };
    for (x, sw) in [(x_d1, true), (x_d1, false), (x_d2, true), (x_d2, false)] {
        eprintln!(
            "fig2 switching={sw}: (rotation, translation, residual) = {:?}",
            run(x, sw)
        );
    }
    let (rot, _, res) = run(x_d1, true);
    assert!(
        (rot - 0.2).abs() < 2e-3 && res < 1e-4,
        "switched x_d1: {rot} {res}"
    );
    let (rot, _, res) = run(x_d1, false);
    assert!(
        (rot - (2.0 * core::f64::consts::PI - 0.2)).abs() < 2e-2 && res < 1e-4,
        "unswitched x_d1: {rot}"
    );
    let (rot, tr, res) = run(x_d2, true);
    assert!(
        rot < 1e-9 && (tr - 0.3).abs() < 1e-3 && res < 1e-4,
        "switched x_d2: {rot} {tr}"
    );
    let (rot, tr, res) = run(x_d2, false);
    assert!(
        (rot - 2.0 * core::f64::consts::PI).abs() < 2e-2 && res < 1e-4,
        "unswitched x_d2: {rot} {tr}"
    );
}
