//! Stiffness terms of the two admittance laws (paper eq. 8, 10, 12, 13, 26).
//!
//! Everything takes the representative `a` of `x_d^r` actually used (the short-way one when
//! switching), with rotation `r = P(a)` and translation `p` (in `F_r`). The per-cycle path
//! uses the matrix-free `*_wrench` forms; the matrices are for tests and logs.

use dq::{DualQuaternion, Matrix3, Matrix6, Quaternion, Vector3, Vector6, cross_matrix, stack6};

use crate::gains::Gains;

/// `K_p' = ½ K_p + ½ R K_p Rᵀ` (eq. 8), `R` the rotation matrix of `r_d^r`.
pub fn k_p_prime(r: &Quaternion, k_p: &Matrix3) -> Matrix3 {
    let rot = r.rotation_matrix();
    (k_p + rot * k_p * rot.transpose()) * 0.5
}

/// `K_p'' = S(p)ᵀ R K_p Rᵀ` (eq. 10).
pub fn k_p_double_prime(r: &Quaternion, p: &Vector3, k_p: &Matrix3) -> Matrix3 {
    let rot = r.rotation_matrix();
    cross_matrix(p).transpose() * rot * k_p * rot.transpose()
}

/// `K_φ' = 4 W⁻ᵀ(r) K_φ` (eq. 13 by Lemma 1), from `dq::w_matrix_inv`.
pub fn k_phi_prime(r: &Quaternion, k_phi: &Matrix3) -> Matrix3 {
    dq::w_matrix_inv(r).transpose() * k_phi * 4.0
}

/// `K_d'` (eq. 12) = `[[K_φ', K_p''], [0, 2 K_p']]` of ACLog.
pub fn stiffness_matrix(a: &DualQuaternion, gains: &Gains) -> Matrix6 {
    let s = &gains.spec().admittance;
    let (r, p) = (a.p, a.translation());
    let mut k = Matrix6::zeros();
    k.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&k_phi_prime(&r, &s.k_phi));
    k.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&k_p_double_prime(&r, &p, &s.k_p));
    k.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(k_p_prime(&r, &s.k_p) * 2.0));
    k
}

/// `K_d''` (eq. 26) = `[[2 E'ᵀ K_φ, ½ K_p''], [0, K_p']]` of ACIm, `E' = Re(r) I - S(Im r)`.
pub fn acim_stiffness_matrix(a: &DualQuaternion, gains: &Gains) -> Matrix6 {
    let s = &gains.spec().admittance;
    let (r, p) = (a.p, a.translation());
    let e_prime = Matrix3::identity() * r.w - cross_matrix(&r.vec3());
    let mut k = Matrix6::zeros();
    k.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(e_prime.transpose() * s.k_phi * 2.0));
    k.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(k_p_double_prime(&r, &p, &s.k_p) * 0.5));
    k.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&k_p_prime(&r, &s.k_p));
    k
}

/// `W⁻ᵀ(r) w` without forming `W⁻¹`, in the closed form
/// `½ [(c/θ)(w - n nᵀw) + n nᵀw + v × w]` (`c = cos h`, `θ = sin h / h`, `v = h n = vec3(log r)`).
///
/// Unlike the matrix, this stays finite at `r = -1` (angle 2π, `θ = 0`) when `w` is along
/// the axis, which is the only case the unswitched law meets there with isotropic `K_φ`;
/// a component across the axis there is genuinely infinite (W is singular at 2π).
pub fn w_inv_transpose_times(r: &Quaternion, w: &Vector3) -> Vector3 {
    let s = r.im_norm();
    let c = r.w;
    let (h, n, theta) = if s == 0.0 {
        let h = if c < 0.0 { core::f64::consts::PI } else { 0.0 };
        (
            h,
            Vector3::new(0.0, 0.0, 1.0),
            if c < 0.0 { 0.0 } else { 1.0 },
        )
    } else {
        let h = s.atan2(c);
        (h, r.vec3() / s, s / h)
    };
    let along = n * n.dot(w);
    let across = w - along;
    let across_term = if across.iter().all(|&x| x == 0.0) {
        Vector3::zeros()
    } else {
        across * (c / theta)
    };
    (across_term + along + (n * h).cross(w)) * 0.5
}

/// `K_d' y` of ACLog (eq. 15) for `y = vec6(log a)`, without forming `K_d'`.
pub fn aclog_stiffness_wrench(a: &DualQuaternion, y: &Vector6, gains: &Gains) -> Vector6 {
    let s = &gains.spec().admittance;
    let r = a.p;
    let p = a.translation();
    let y_phi = Vector3::new(y[0], y[1], y[2]);
    let y_p = Vector3::new(y[3], y[4], y[5]);
    let rot = r.rotation_matrix();
    let rk = rot * (s.k_p * (rot.transpose() * y_p));
    let rotational = w_inv_transpose_times(&r, &(s.k_phi * y_phi)) * 4.0 + (-p).cross(&rk);
    let translational = s.k_p * y_p + rk;
    stack6(&rotational, &translational)
}

/// `K_d'' h` of ACIm (eq. 25), `h = [Im r; p]`, without forming `K_d''`.
pub fn acim_stiffness_wrench(a: &DualQuaternion, gains: &Gains) -> Vector6 {
    let s = &gains.spec().admittance;
    let r = a.p;
    let p = a.translation();
    let eps = r.vec3();
    let k_eps = s.k_phi * eps;
    let rot = r.rotation_matrix();
    let rk = rot * (s.k_p * (rot.transpose() * p));
    // E'ᵀ w = Re(r) w + Im(r) × w.
    let rotational = (k_eps * r.w + eps.cross(&k_eps)) * 2.0 + (-p).cross(&rk) * 0.5;
    let translational = (s.k_p * p + rk) * 0.5;
    stack6(&rotational, &translational)
}

/// Potential energy (J) of ACLog, eq. 7: `yᵀ K_d y`, `K_d = 2 diag(K_φ, K_p')`.
pub fn aclog_potential(a: &DualQuaternion, y: &Vector6, gains: &Gains) -> f64 {
    let s = &gains.spec().admittance;
    let y_phi = Vector3::new(y[0], y[1], y[2]);
    let y_p = Vector3::new(y[3], y[4], y[5]);
    2.0 * y_phi.dot(&(s.k_phi * y_phi)) + 2.0 * y_p.dot(&(k_p_prime(&a.p, &s.k_p) * y_p))
}

/// Potential energy (J) of ACIm: `2 Im(r)ᵀ K_φ Im(r) + ½ pᵀ K_p' p`, whose rate is
/// `ζᵀ K_d'' h` (derivation in docs/control-law.md).
pub fn acim_potential(a: &DualQuaternion, gains: &Gains) -> f64 {
    let s = &gains.spec().admittance;
    let eps = a.p.vec3();
    let p = a.translation();
    2.0 * eps.dot(&(s.k_phi * eps)) + 0.5 * p.dot(&(k_p_prime(&a.p, &s.k_p) * p))
}
