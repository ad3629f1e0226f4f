//! A lumped-mass model of the LWR4+ for the measurement's `gravity`, `massMatrix` and
//! `msrJntTrq` fields. Not KUKA's dynamic model (which is not public): one point mass per
//! link at the origin of the DH frame that ends the link, plus the tool, plus a reflected
//! rotor inertia per joint. Masses follow the open-source LWR4 models (about 16 kg in all).

use dq::{Matrix3, Vector3, Vector7};
use kinematics::LWR4_DH;
use nalgebra::SMatrix;

/// Link masses, kg (link i ends at DH frame i+1).
pub const LINK_MASSES_KG: [f64; 7] = [2.7, 2.7, 2.7, 2.7, 1.7, 1.6, 0.3];

/// Reflected rotor inertia per joint, kg m².
pub const ROTOR_INERTIA_KGM2: [f64; 7] = [0.2, 0.2, 0.1, 0.1, 0.05, 0.02, 0.02];

/// Joint-space mass matrix, kg m² (7x7).
pub type MassMatrix = SMatrix<f64, 7, 7>;

/// Frames 0..=7 of the standard-DH chain: rotation and origin in the base frame.
fn dh_frames(q: &Vector7) -> [(Matrix3, Vector3); 8] {
    let mut frames = [(Matrix3::identity(), Vector3::zeros()); 8];
    for (i, dh) in LWR4_DH.iter().enumerate() {
        let (r, p) = frames[i];
        let (st, ct) = (dh.theta + q[i]).sin_cos();
        let (sa, ca) = dh.alpha.sin_cos();
        // A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)
        let rot = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
        let trans = Vector3::new(dh.a * ct, dh.a * st, dh.d);
        frames[i + 1] = (r * rot, p + r * trans);
    }
    frames
}

/// Adds `m J_vᵀ J_v` and `m J_vᵀ (-g)` for a point mass at `point` moved by joints `0..=last`.
fn add_point_mass(
    frames: &[(Matrix3, Vector3); 8],
    point: &Vector3,
    mass: f64,
    last: usize,
    gravity: &Vector3,
    m: &mut MassMatrix,
    g: &mut Vector7,
) {
    let mut jv = SMatrix::<f64, 3, 7>::zeros();
    for (j, (r, o)) in frames.iter().enumerate().take(last.min(6) + 1) {
        let axis = r.column(2).into_owned();
        jv.set_column(j, &axis.cross(&(point - o)));
    }
    *m += jv.transpose() * jv * mass;
    *g += jv.transpose() * (-gravity * mass);
}

/// Gravity holding torques (Nm) and the mass matrix at `q`, with a tool of `tool_mass` kg
/// whose centre of mass is at `tool_com` (base frame, m).
pub fn gravity_and_mass(
    q: &Vector7,
    tool_mass: f64,
    tool_com: &Vector3,
    gravity: &Vector3,
) -> (Vector7, MassMatrix) {
    let frames = dh_frames(q);
    let mut m = MassMatrix::from_diagonal(&Vector7::from(ROTOR_INERTIA_KGM2));
    let mut g = Vector7::zeros();
    for (link, mass) in LINK_MASSES_KG.iter().enumerate() {
        let point = frames[link + 1].1;
        add_point_mass(&frames, &point, *mass, link, gravity, &mut m, &mut g);
    }
    if tool_mass > 0.0 {
        add_point_mass(&frames, tool_com, tool_mass, 6, gravity, &mut m, &mut g);
    }
    (g, m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinematics::Lwr4;

    #[test]
    fn frames_match_kinematics() {
        let q = Vector7::from([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]);
        let wrist = dh_frames(&q)[7].1;
        let expected = Lwr4::dqrobotics().fk(&q).translation();
        assert!((wrist - expected).amax() < 1e-12, "{wrist} vs {expected}");
    }

    #[test]
    fn upright_arm_needs_no_gravity_torque_and_mass_matrix_is_spd() {
        let gz = Vector3::new(0.0, 0.0, -9.81);
        let (g, m) = gravity_and_mass(&Vector7::zeros(), 0.0, &Vector3::zeros(), &gz);
        assert!(g.amax() < 1e-9, "{g}");
        assert!((m - m.transpose()).amax() < 1e-12);
        let q = Vector7::from([0.0, 0.5, 0.0, -1.0, 0.0, 0.7, 0.0]);
        let (g, m) = gravity_and_mass(&q, 0.5, &Vector3::new(0.3, 0.0, 0.8), &gz);
        assert!(m.cholesky().is_some());
        // A2 tilted forward: it must hold the arm up; A1 (vertical axis) carries nothing.
        assert!(g[1].abs() > 10.0, "{g}");
        assert!(g[0].abs() < 1e-9, "{g}");
    }
}
