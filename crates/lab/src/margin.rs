//! How much stability margin answering one cycle later (`realtime.answer = "ahead"`) costs:
//! the closed loop linearised about a rest pose, along one task axis, exactly as the
//! controller discretises it (docs/control-law.md, "Answering ahead").
//!
//! With isotropic gains (the shipped ones: `M_d = 1.5 I`, `B_d = 300 I`, `K_p = K_phi = 80 I`,
//! `K_P = 25 I`, `K_D = 10 I`) the six axes of the log-space error decouple near rest and
//! share one model; rotation reads N/m as Nm/rad. Per cycle, from the measurement `m` and
//! the wrench `F = -k_e m` of a spring-like environment of stiffness `k_e` (the controller
//! steps from the measurement `delay` cycles old: 0 on arrival, 1 ahead):
//!
//! - outer loop (eq. 15, damping implicit as in the controller):
//!   `(M + dt B) zeta_dot = F - B zeta - K e`, `zeta += dt zeta_dot`, `e += dt zeta`;
//! - inner loop (eq. 19-20 along the axis): `u = zeta_dot - K_D (v - zeta) - K_P (m - e)`,
//!   `v += dt u`, `p += dt v` (the joint command integrator, semi-implicit as in the code);
//! - the servo: measured = commanded one cycle later (the emulator's default and the
//!   simulator's servo), or the emulator's second-order servo (20 Hz, damping ratio 1).
//!
//! Nothing here is specific to a pose: near a singularity or at a saturation the linear
//! model no longer describes the arm. The sensor's low-pass filter is left out; its lag is
//! the same in both answer modes.

use nalgebra::DMatrix;

/// The gains of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisGains {
    /// Apparent inertia `M_d`, kg (or kg m²).
    pub inertia: f64,
    /// Damping `B_d`, N s/m.
    pub damping: f64,
    /// Stiffness `K_p` (or `K_phi`), N/m.
    pub stiffness: f64,
    /// Inner loop `K_P`, 1/s².
    pub k_p: f64,
    /// Inner loop `K_D`, 1/s.
    pub k_d: f64,
}

impl AxisGains {
    /// The shipped configuration's (the paper's) gains.
    pub const SHIPPED: Self = Self {
        inertia: 1.5,
        damping: 300.0,
        stiffness: 80.0,
        k_p: 25.0,
        k_d: 10.0,
    };
}

/// How the measured joints follow the command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Servo {
    /// Measured = commanded, one cycle later.
    OneCycle,
    /// `s'' = w² (c - s) - 2 z w s'` (the emulator's `second_order`), integrated as the
    /// emulator does it (semi-implicit sub-steps with `w h <= 0.05`).
    SecondOrder {
        /// Bandwidth, Hz.
        bandwidth_hz: f64,
        /// Damping ratio.
        damping_ratio: f64,
    },
}

/// Fixed part of the state: e, zeta, p, v, s, s_dot; then `delay` held measurements.
const FIXED: usize = 6;

/// The one-cycle map of the linearised loop, `x_{k+1} = A x_k`.
pub fn cycle_matrix(g: &AxisGains, servo: Servo, dt: f64, delay: usize, k_e: f64) -> DMatrix<f64> {
    let n = FIXED + delay;
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        let mut x = vec![0.0; n];
        x[j] = 1.0;
        let next = step(g, servo, dt, delay, k_e, &x);
        for (i, v) in next.into_iter().enumerate() {
            a[(i, j)] = v;
        }
    }
    a
}

/// One cycle of the loop from state `x` (see the module doc).
fn step(g: &AxisGains, servo: Servo, dt: f64, delay: usize, k_e: f64, x: &[f64]) -> Vec<f64> {
    let (e, zeta, p, v, s, s_dot) = (x[0], x[1], x[2], x[3], x[4], x[5]);
    let measured_now = s;
    // The measurement the controller steps from: this cycle's, or the oldest held one.
    let m = if delay == 0 { measured_now } else { x[FIXED] };
    let force = -k_e * m;
    let zeta_dot = (force - g.damping * zeta - g.stiffness * e) / (g.inertia + dt * g.damping);
    let zeta = zeta + dt * zeta_dot;
    let e = e + dt * zeta;
    let u = zeta_dot - g.k_d * (v - zeta) - g.k_p * (m - e);
    let v = v + dt * u;
    let p = p + dt * v;
    let (s, s_dot) = match servo {
        Servo::OneCycle => (p, (p - s) / dt),
        Servo::SecondOrder {
            bandwidth_hz,
            damping_ratio,
        } => {
            let w = std::f64::consts::TAU * bandwidth_hz;
            let steps = (w * dt / 0.05).ceil().max(1.0) as u32;
            let h = dt / f64::from(steps);
            let (mut s, mut s_dot) = (s, s_dot);
            for _ in 0..steps {
                let acc = w * w * (p - s) - 2.0 * damping_ratio * w * s_dot;
                s_dot += acc * h;
                s += s_dot * h;
            }
            (s, s_dot)
        }
    };
    let mut next = vec![e, zeta, p, v, s, s_dot];
    // The held measurements move one place; this cycle's joins at the end.
    next.extend(x[FIXED..].iter().skip(1).copied());
    if delay > 0 {
        next.push(measured_now);
    }
    next
}

/// Spectral radius of the cycle map: below 1 is asymptotically stable.
pub fn spectral_radius(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// Whether the loop is stable.
pub fn stable(g: &AxisGains, servo: Servo, dt: f64, delay: usize, k_e: f64) -> bool {
    spectral_radius(&cycle_matrix(g, servo, dt, delay, k_e)) < 1.0
}

/// The stiffest environment (N/m) the loop stays stable against, to 0.1 % (bisection in
/// log space between 1 N/m and 1e9 N/m); `None` if unstable without contact.
pub fn max_environment_stiffness(
    g: &AxisGains,
    servo: Servo,
    dt: f64,
    delay: usize,
) -> Option<f64> {
    if !stable(g, servo, dt, delay, 0.0) {
        return None;
    }
    let (mut lo, mut hi) = (1.0_f64, 1e9_f64);
    if stable(g, servo, dt, delay, hi) {
        return Some(hi);
    }
    if !stable(g, servo, dt, delay, lo) {
        return Some(0.0);
    }
    while hi / lo > 1.001 {
        let mid = (lo * hi).sqrt();
        if stable(g, servo, dt, delay, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// The most cycles of measurement delay the loop tolerates without contact (`k_e = 0`), up
/// to `limit` (the delay doubles until unstable, then bisects: the state grows by one per
/// cycle of delay, so each test costs an eigen-decomposition of that size).
pub fn delay_margin_cycles(g: &AxisGains, servo: Servo, dt: f64, limit: usize) -> usize {
    let ok = |d: usize| stable(g, servo, dt, d, 0.0);
    if !ok(0) {
        return 0;
    }
    let mut lo = 0;
    let mut hi = 1;
    while ok(hi) {
        lo = hi;
        if hi >= limit {
            return limit;
        }
        hi = (hi * 2).min(limit);
    }
    // ok(lo), !ok(hi)
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// One row of the margin table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MarginRow {
    /// Sample time, s.
    pub dt_s: f64,
    /// The servo model's name.
    pub servo: &'static str,
    /// Stiffest stable environment on arrival, N/m.
    pub k_e_on_arrival: f64,
    /// Stiffest stable environment ahead, N/m.
    pub k_e_ahead: f64,
    /// `1 - ahead / on_arrival`: the share of the stiffness margin ahead costs.
    pub k_e_cost: f64,
    /// Cycles of delay tolerated without contact (0 on arrival, 1 ahead use some of them).
    pub delay_margin_cycles: usize,
    /// Slowest pole's radius without contact, on arrival and ahead.
    pub radius_on_arrival: f64,
    /// The same, ahead.
    pub radius_ahead: f64,
}

/// The margin table for the shipped gains at each sample time of `sample_times` (s), both
/// servo models.
pub fn shipped_table(sample_times: &[f64]) -> Vec<MarginRow> {
    let g = AxisGains::SHIPPED;
    let servos = [
        ("one cycle", Servo::OneCycle),
        (
            "second order 20 Hz",
            Servo::SecondOrder {
                bandwidth_hz: 20.0,
                damping_ratio: 1.0,
            },
        ),
    ];
    let mut rows = Vec::new();
    for &dt in sample_times {
        for (name, servo) in servos {
            let on = max_environment_stiffness(&g, servo, dt, 0).unwrap_or(f64::NAN);
            let ahead = max_environment_stiffness(&g, servo, dt, 1).unwrap_or(f64::NAN);
            let limit = (2.0 / dt) as usize;
            rows.push(MarginRow {
                dt_s: dt,
                servo: name,
                k_e_on_arrival: on,
                k_e_ahead: ahead,
                k_e_cost: 1.0 - ahead / on,
                delay_margin_cycles: delay_margin_cycles(&g, servo, dt, limit),
                radius_on_arrival: spectral_radius(&cycle_matrix(&g, servo, dt, 0, 0.0)),
                radius_ahead: spectral_radius(&cycle_matrix(&g, servo, dt, 1, 0.0)),
            });
        }
    }
    rows
}

/// The table as text.
pub fn render(rows: &[MarginRow]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>5} {:<20} {:>14} {:>14} {:>8} {:>14} {:>10} {:>10}",
        "dt ms",
        "servo",
        "k_e on arrival",
        "k_e ahead",
        "cost",
        "delay margin",
        "rho on",
        "rho ahead"
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{:>5} {:<20} {:>14.0} {:>14.0} {:>7.2}% {:>7} cycles {:>10.6} {:>10.6}",
            r.dt_s * 1e3,
            r.servo,
            r.k_e_on_arrival,
            r.k_e_ahead,
            r.k_e_cost * 100.0,
            r.delay_margin_cycles,
            r.radius_on_arrival,
            r.radius_ahead
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: AxisGains = AxisGains::SHIPPED;

    #[test]
    fn the_map_is_the_step_the_controller_takes() {
        // A state pushed one cycle through the matrix equals the step itself.
        let x = [0.01, -0.02, 0.005, 0.03, 0.004, 0.1, 0.006];
        let a = cycle_matrix(&G, Servo::OneCycle, 0.005, 1, 500.0);
        let by_matrix = &a * nalgebra::DVector::from_column_slice(&x);
        let by_step = step(&G, Servo::OneCycle, 0.005, 1, 500.0, &x);
        for (m, s) in by_matrix.iter().zip(&by_step) {
            assert!((m - s).abs() < 1e-15, "{m} vs {s}");
        }
    }

    #[test]
    fn without_contact_the_slowest_pole_is_the_admittance_k_over_b() {
        // The reference relaxes at K / B = 0.267 1/s: the pole at about 1 - dt K / B.
        let rho = spectral_radius(&cycle_matrix(&G, Servo::OneCycle, 0.005, 0, 0.0));
        let expected = 1.0 - 0.005 * G.stiffness / G.damping;
        assert!((rho - expected).abs() < 2e-4, "{rho} vs {expected}");
    }

    #[test]
    fn the_continuous_delay_margin_predicts_the_discrete_one() {
        // Inner loop K_P / (s (s + K_D)): crossover w_c = 2.43 rad/s, phase margin 76.3 deg,
        // delay margin PM / w_c = 0.548 s = about 110 cycles of 5 ms.
        let cycles = delay_margin_cycles(&G, Servo::OneCycle, 0.005, 400);
        assert!((95..=125).contains(&cycles), "{cycles} cycles");
    }

    #[test]
    fn a_stiffer_environment_ends_stability_and_the_extra_cycle_lowers_the_limit() {
        for dt in [0.005, 0.001] {
            let on = max_environment_stiffness(&G, Servo::OneCycle, dt, 0).unwrap();
            let ahead = max_environment_stiffness(&G, Servo::OneCycle, dt, 1).unwrap();
            assert!(on > 100.0 && on < 1e9, "{on}");
            assert!(ahead < on, "{ahead} vs {on}");
            assert!(!stable(&G, Servo::OneCycle, dt, 1, ahead * 1.01));
            assert!(stable(&G, Servo::OneCycle, dt, 1, ahead));
        }
    }
}
