//! Per-run signal statistics of section IV-D (Table I, Figs. 5 and 6) and the rotation
//! travel used by the special and unwinding cases.

use dq::DualQuaternion;

/// Summary of a non-negative signal f(t) sampled every `dt` over `[0, T]`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SignalSummary {
    /// `sqrt(∫_0^T f(t)² dt)` (trapezoidal rule): the paper's "total" or "effort".
    pub integral: f64,
    /// `max_t f(t)`.
    pub max: f64,
    /// Time average `(1/T) ∫_0^T f(t) dt` (trapezoidal rule; the sample itself if T = 0).
    pub mean: f64,
}

/// Accumulates a [`SignalSummary`] one sample at a time, without storing the signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalAccumulator {
    dt: f64,
    previous: Option<f64>,
    first: f64,
    integral_of_square: f64,
    integral: f64,
    max: f64,
    intervals: usize,
}

impl SignalAccumulator {
    /// A new accumulator for samples `dt` seconds apart.
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            previous: None,
            first: 0.0,
            integral_of_square: 0.0,
            integral: 0.0,
            max: f64::NEG_INFINITY,
            intervals: 0,
        }
    }

    /// Adds the next sample.
    pub fn push(&mut self, value: f64) {
        match self.previous {
            Some(previous) => {
                self.integral_of_square += 0.5 * self.dt * (previous * previous + value * value);
                self.integral += 0.5 * self.dt * (previous + value);
                self.intervals += 1;
            }
            None => self.first = value,
        }
        self.max = self.max.max(value);
        self.previous = Some(value);
    }

    /// The statistics so far (all zero before the first sample).
    pub fn summary(&self) -> SignalSummary {
        if self.previous.is_none() {
            return SignalSummary {
                integral: 0.0,
                max: 0.0,
                mean: 0.0,
            };
        }
        let mean = if self.intervals == 0 {
            self.first
        } else {
            self.integral / (self.intervals as f64 * self.dt)
        };
        SignalSummary {
            integral: self.integral_of_square.sqrt(),
            max: self.max,
            mean,
        }
    }
}

/// The rotation angle (rad, in [0, π]) of a unit dual quaternion's rotation, the sign of the
/// quaternion ignored (r and −r are the same rotation).
pub fn rotation_angle_short(x: &DualQuaternion) -> f64 {
    let r = x.primary();
    let im = (r.x * r.x + r.y * r.y + r.z * r.z).sqrt();
    2.0 * im.atan2(r.w.abs())
}

/// Total angle a frame turns along a sampled path: Σ angle(x_k* x_{k+1}), plus the distance
/// its origin travels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathTravel {
    previous: Option<DualQuaternion>,
    rotation_rad: f64,
    translation_m: f64,
}

impl Default for PathTravel {
    fn default() -> Self {
        Self::new()
    }
}

impl PathTravel {
    /// No travel yet.
    pub fn new() -> Self {
        Self {
            previous: None,
            rotation_rad: 0.0,
            translation_m: 0.0,
        }
    }

    /// Adds the next pose of the path.
    pub fn push(&mut self, pose: &DualQuaternion) {
        if let Some(previous) = self.previous {
            self.rotation_rad += rotation_angle_short(&(previous.conj() * *pose));
            self.translation_m += (pose.translation() - previous.translation()).norm();
        }
        self.previous = Some(*pose);
    }

    /// Total rotation so far (rad).
    pub fn rotation_rad(&self) -> f64 {
        self.rotation_rad
    }

    /// Total origin path length so far (m).
    pub fn translation_m(&self) -> f64 {
        self.translation_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dq::{Quaternion, Vector3};

    #[test]
    fn summary_of_a_ramp_matches_the_integrals() {
        // f(t) = t on [0, 1]: ∫f² = 1/3, mean 1/2, max 1.
        let dt = 1e-3;
        let mut acc = SignalAccumulator::new(dt);
        for k in 0..=1000 {
            acc.push(k as f64 * dt);
        }
        let s = acc.summary();
        assert!((s.integral - (1.0_f64 / 3.0).sqrt()).abs() < 1e-6);
        assert!((s.mean - 0.5).abs() < 1e-12);
        assert_eq!(s.max, 1.0);
    }

    #[test]
    fn single_sample_and_empty() {
        let mut acc = SignalAccumulator::new(0.005);
        assert_eq!(
            acc.summary(),
            SignalSummary {
                integral: 0.0,
                max: 0.0,
                mean: 0.0
            }
        );
        acc.push(2.0);
        assert_eq!(
            acc.summary(),
            SignalSummary {
                integral: 0.0,
                max: 2.0,
                mean: 2.0
            }
        );
    }

    #[test]
    fn travel_of_a_full_turn_is_two_pi_and_of_a_translation_is_its_length() {
        let mut travel = PathTravel::new();
        for k in 0..=400 {
            let angle = 2.0 * std::f64::consts::PI * k as f64 / 400.0;
            let r = Quaternion::from_axis_angle(&Vector3::z(), angle);
            travel.push(&DualQuaternion::from_rotation_translation(
                r,
                &Vector3::new(0.3 * k as f64 / 400.0, 0.0, 0.0),
            ));
        }
        assert!((travel.rotation_rad() - 2.0 * std::f64::consts::PI).abs() < 1e-9);
        assert!((travel.translation_m() - 0.3).abs() < 1e-12);
        // −x is the same rotation: no travel.
        let mut same = PathTravel::new();
        same.push(&DualQuaternion::ONE);
        same.push(&(-DualQuaternion::ONE));
        assert_eq!(same.rotation_rad(), 0.0);
    }
}
