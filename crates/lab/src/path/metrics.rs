//! What `dq-lab path` measures in the logged cycles while the plan runs: the tracking error
//! of the measured pose x against the desired pose x_d, and under the push the apparent
//! stiffness `F_z / (z(x) − z(x_d))` with `F_z` the conditioned force the controller used.

use dq::{DualQuaternion, Vector8};
use serde::Serialize;
use telemetry::CycleRecord;

/// `output.state` of a commanding cycle.
const STATE_COMMANDING: u8 = 2;

/// One commanding cycle of the plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time from the plan's start, s (cycles times the sample time: emulated time).
    pub t_s: f64,
    /// Measured tool point, m (base frame).
    pub p: [f64; 3],
    /// Desired tool point, m.
    pub p_d: [f64; 3],
    /// Angle between the measured and the desired rotation, rad (the short way).
    pub rotation_error_rad: f64,
    /// Conditioned force the controller used, N (base frame).
    pub force_n: [f64; 3],
}

impl Sample {
    /// `p − p_d`, m.
    pub fn error(&self) -> [f64; 3] {
        [
            self.p[0] - self.p_d[0],
            self.p[1] - self.p_d[1],
            self.p[2] - self.p_d[2],
        ]
    }

    /// `|p − p_d|`, m.
    pub fn error_norm(&self) -> f64 {
        let e = self.error();
        (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt()
    }

    /// `|p − p_d|` in the base x–y plane (the path's), m.
    pub fn error_xy(&self) -> f64 {
        let e = self.error();
        e[0].hypot(e[1])
    }
}

fn pose(v: &[f64; 8]) -> DualQuaternion {
    DualQuaternion::from_vec8(&Vector8::from(*v))
}

/// The commanding cycles from `plan_cycles.0` to `plan_cycles.1` (both included).
pub fn samples(records: &[CycleRecord], plan_cycles: (u64, u64)) -> Vec<Sample> {
    let (first, last) = plan_cycles;
    records
        .iter()
        .filter(|r| (first..=last).contains(&r.cycle) && r.output.state == STATE_COMMANDING)
        .map(|r| {
            let (x, x_d) = (pose(&r.output.x), pose(&r.output.x_d));
            let angle = (x.rotation() * x_d.rotation().conj()).rotation_angle();
            let angle = if angle > std::f64::consts::PI {
                2.0 * std::f64::consts::PI - angle
            } else {
                angle
            };
            let f = &r.sensor.wrench;
            Sample {
                t_s: (r.cycle - first) as f64 * r.sample_time_s,
                p: x.translation().into(),
                p_d: x_d.translation().into(),
                rotation_error_rad: angle,
                force_n: [f[0], f[1], f[2]],
            }
        })
        .collect()
}

/// Tracking error over the plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tracking {
    /// Cycles.
    pub cycles: usize,
    /// Largest `|p(x) − p(x_d)|`, mm.
    pub max_mm: f64,
    /// Its RMS, mm.
    pub rms_mm: f64,
    /// Largest rotation error, rad.
    pub rotation_max_rad: f64,
}

/// The tracking error of `samples` with `error` (m) per sample.
pub fn tracking(samples: &[Sample], error: impl Fn(&Sample) -> f64) -> Tracking {
    let n = samples.len().max(1) as f64;
    let (max, sum2) = samples.iter().fold((0.0_f64, 0.0), |(max, sum2), s| {
        let e = error(s);
        (max.max(e), sum2 + e * e)
    });
    Tracking {
        cycles: samples.len(),
        max_mm: max * 1e3,
        rms_mm: (sum2 / n).sqrt() * 1e3,
        rotation_max_rad: samples
            .iter()
            .map(|s| s.rotation_error_rad)
            .fold(0.0, f64::max),
    }
}

/// Apparent stiffness over a set of cycles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stiffness {
    /// Cycles.
    pub cycles: usize,
    /// Mean, min and max of `F_z / d_z`, N/m.
    pub mean: f64,
    /// See `mean`.
    pub min: f64,
    /// See `mean`.
    pub max: f64,
    /// `mean / K − 1`, `min / K − 1`, `max / K − 1`.
    pub deviation: [f64; 3],
    /// Largest `|k / K − 1|` of a cycle.
    pub worst_deviation: f64,
    /// Mean conditioned force along z, N.
    pub force_mean_n: f64,
    /// Mean displacement `d_z = z(x) − z(x_d)`, mm.
    pub displacement_mean_mm: f64,
}

/// `F_z / d_z` per sample.
pub fn apparent_stiffness(s: &Sample) -> f64 {
    s.force_n[2] / (s.p[2] - s.p_d[2])
}

/// The apparent stiffness of the samples `keep` selects, against `k`.
pub fn stiffness(samples: &[Sample], k: f64, keep: impl Fn(&Sample) -> bool) -> Stiffness {
    let kept: Vec<&Sample> = samples.iter().filter(|s| keep(s)).collect();
    let n = kept.len().max(1) as f64;
    let values: Vec<f64> = kept.iter().map(|s| apparent_stiffness(s)).collect();
    let mean = values.iter().sum::<f64>() / n;
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let dev = |v: f64| v / k - 1.0;
    Stiffness {
        cycles: kept.len(),
        mean,
        min,
        max,
        deviation: [dev(mean), dev(min), dev(max)],
        worst_deviation: values.iter().map(|v| dev(*v).abs()).fold(0.0, f64::max),
        force_mean_n: kept.iter().map(|s| s.force_n[2]).sum::<f64>() / n,
        displacement_mean_mm: kept.iter().map(|s| s.p[2] - s.p_d[2]).sum::<f64>() / n * 1e3,
    }
}

/// The mean of `f` over `samples` (zeros when there are none).
pub fn mean(samples: &[Sample], f: impl Fn(&Sample) -> [f64; 3]) -> [f64; 3] {
    let n = samples.len().max(1) as f64;
    samples.iter().fold([0.0; 3], |acc, s| {
        let v = f(s);
        [acc[0] + v[0] / n, acc[1] + v[1] / n, acc[2] + v[2] / n]
    })
}

/// The angle of the tool's z axis (of the pose `x`, a logged `vec8`) from base −z, degrees.
pub fn tool_z_from_down_deg(x: &[f64; 8]) -> f64 {
    let r = pose(x).rotation().rotation_matrix();
    (-r[(2, 2)]).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Whether `t_s` lies within `window_s` after one of the `corners` (s).
pub fn near_corner(t_s: f64, corners: &[f64], window_s: f64) -> bool {
    corners.iter().any(|c| t_s >= *c && t_s < c + window_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, dz: f64, fz: f64) -> Sample {
        Sample {
            t_s,
            p: [0.003, 0.004, 0.5 + dz],
            p_d: [0.0, 0.0, 0.5],
            rotation_error_rad: t_s * 1e-3,
            force_n: [0.0, 0.0, fz],
        }
    }

    #[test]
    fn tracking_and_stiffness_statistics() {
        let s = [sample(0.0, 0.1, 8.0), sample(1.0, 0.1, 7.6)];
        assert!((s[0].error_xy() - 0.005).abs() < 1e-15);
        let t = tracking(&s, Sample::error_xy);
        assert!((t.max_mm - 5.0).abs() < 1e-9 && (t.rms_mm - 5.0).abs() < 1e-9);
        assert_eq!(t.rotation_max_rad, 1e-3);
        let k = stiffness(&s, 80.0, |_| true);
        assert!((k.mean - 78.0).abs() < 1e-9, "{k:?}");
        assert!((k.min - 76.0).abs() < 1e-9 && (k.max - 80.0).abs() < 1e-9);
        assert!((k.worst_deviation - 0.05).abs() < 1e-9);
        let m = mean(&s, |s| s.force_n);
        assert!((m[2] - 7.8).abs() < 1e-12 && m[0] == 0.0);
        // The flange pointing down (half a turn about x): 0 degrees; about y by 150: 30.
        assert!(tool_z_from_down_deg(&[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).abs() < 1e-6);
        let (c, sn) = (75f64.to_radians().cos(), 75f64.to_radians().sin());
        let tilted = tool_z_from_down_deg(&[c, 0.0, -sn, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((tilted - 30.0).abs() < 1e-9, "{tilted}");
        let late = stiffness(&s, 80.0, |s| !near_corner(s.t_s, &[0.0], 0.5));
        assert_eq!(late.cycles, 1);
        assert!((late.mean - 76.0).abs() < 1e-9);
    }
}
