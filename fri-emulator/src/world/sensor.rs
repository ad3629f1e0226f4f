//! The Mini45 transducer behind the Net F/T: contact wrench and tool gravity in the sensor
//! frame, zero offset and drift, Gaussian noise, quantisation to the resolution, saturation,
//! counts (docs/protocols.md, part 2, "Emulator side").

use dq::{Matrix3, Vector3};
use netft::{Calibration, Status, ToolLoad, Wrench};

use crate::config::SensorConfig;
use crate::random::{Stream, normals};

/// Gravity in the base frame (z up), m/s².
pub const GRAVITY: [f64; 3] = netft::conditioner::GRAVITY_Z_UP;

/// One transducer sample as the box would report it before any device bias.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSample {
    /// Raw counts [Fx, Fy, Fz, Tx, Ty, Tz].
    pub counts: [i32; 6],
    /// Status word (0 or saturation).
    pub status: Status,
    /// The noise-free load in the sensor frame (N, Nm): for tests and the report.
    pub true_load: [f64; 6],
}

/// Pose of the sensor frame S in the base frame B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorPose {
    /// `R_BS`.
    pub rotation: Matrix3,
    /// Origin of S in B, m.
    pub origin: Vector3,
}

/// The transducer model.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    calibration: Calibration,
    resolution: [f64; 6],
    limit: [f64; 6],
    noise: [f64; 6],
    offset: [f64; 6],
    drift_per_s: [f64; 3],
    tool: ToolLoad,
    quantise: bool,
    seed: u64,
}

impl SensorModel {
    /// From `[sensor]`; `seed` drives the noise.
    pub fn new(config: &SensorConfig, seed: u64) -> Self {
        let range = config.calibration.rated_range();
        let calibration = Calibration {
            counts_per_force: config.counts_per_force,
            counts_per_torque: config.counts_per_torque,
            force_unit: netft::ForceUnit::Newton,
            torque_unit: netft::TorqueUnit::NewtonMetre,
            rated_range: range,
        };
        let f = config.force_noise_n;
        let t = config.torque_noise_nm;
        let fo = config.force_offset_n;
        let to = config.torque_offset_nm;
        Self {
            calibration,
            resolution: config.calibration.resolution(),
            limit: range.map(|r| r * config.saturation_factor),
            noise: [f[0], f[1], f[2], t[0], t[1], t[2]],
            offset: [fo[0], fo[1], fo[2], to[0], to[1], to[2]],
            drift_per_s: config.force_drift_n_per_min.map(|d| d / 60.0),
            tool: ToolLoad {
                mass: config.tool_mass_kg,
                centre_of_mass: Vector3::from(config.tool_com_m),
            },
            quantise: config.quantise,
            seed,
        }
    }

    /// The calibration the box publishes (netftapi2.xml).
    pub fn calibration(&self) -> Calibration {
        self.calibration
    }

    /// The noise-free load on the sensor (sensor frame, about its origin): tool gravity plus
    /// the contact wrench `force`/`torque` (base frame, about the point `tcp`).
    pub fn load(
        &self,
        pose: &SensorPose,
        tcp: &Vector3,
        force: &Vector3,
        torque: &Vector3,
    ) -> Wrench {
        let gravity = self
            .tool
            .gravity_wrench(&pose.rotation, &Vector3::from(GRAVITY));
        let torque_at_sensor = torque + (tcp - pose.origin).cross(force);
        Wrench {
            force: gravity.force + pose.rotation.tr_mul(force),
            torque: gravity.torque + pose.rotation.tr_mul(&torque_at_sensor),
        }
    }

    /// The sample at time `t` s, `index` on the internal sample grid (noise is a function of
    /// the index). `force_saturation` rails the output as saturated whatever the load.
    pub fn sample(
        &self,
        load: &Wrench,
        t: f64,
        index: u64,
        force_saturation: bool,
    ) -> SensorSample {
        let true_load = load.to_array();
        let noise: [f64; 6] = normals(self.seed, Stream::Sensor, index);
        let mut values = [0.0; 6];
        let mut saturated = force_saturation;
        for axis in 0..6 {
            let drift = if axis < 3 {
                self.drift_per_s[axis] * t
            } else {
                0.0
            };
            let mut v =
                true_load[axis] + self.offset[axis] + drift + noise[axis] * self.noise[axis];
            if force_saturation {
                // A railed gauge: the axis sits at its limit with the sign of the load.
                v = self.limit[axis] * if true_load[axis] < 0.0 { -1.0 } else { 1.0 };
            } else if v.abs() > self.limit[axis] {
                saturated = true;
                v = v.clamp(-self.limit[axis], self.limit[axis]);
            }
            if self.quantise && self.resolution[axis] > 0.0 {
                v = (v / self.resolution[axis]).round() * self.resolution[axis];
            }
            values[axis] = v;
        }
        let counts = self
            .calibration
            .wrench_to_counts(&Wrench::from_array(values));
        let status = if saturated {
            Status::SATURATED_WORD
        } else {
            Status(0)
        };
        SensorSample {
            counts,
            status,
            true_load,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> SensorConfig {
        SensorConfig {
            force_noise_n: [0.0; 3],
            torque_noise_nm: [0.0; 3],
            quantise: false,
            ..SensorConfig::default()
        }
    }

    fn level() -> SensorPose {
        SensorPose {
            rotation: Matrix3::identity(),
            origin: Vector3::new(0.0, 0.0, 1.0),
        }
    }

    #[test]
    fn tool_gravity_and_lever_arm() {
        let cfg = SensorConfig {
            tool_mass_kg: 0.5,
            tool_com_m: [0.0, 0.0, 0.1],
            ..quiet()
        };
        let model = SensorModel::new(&cfg, 1);
        // Sensor z up: gravity is -z in the sensor frame, no torque (CoM on the axis).
        let w = model.load(
            &level(),
            &Vector3::new(0.0, 0.0, 1.1),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert!((w.force.z + 0.5 * 9.81).abs() < 1e-12);
        assert!(w.torque.norm() < 1e-12);
        // Sensor flipped about x: gravity is +z in S.
        let flipped = SensorPose {
            rotation: Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)),
            ..level()
        };
        let w = model.load(
            &flipped,
            &Vector3::zeros(),
            &Vector3::zeros(),
            &Vector3::zeros(),
        );
        assert!((w.force.z - 0.5 * 9.81).abs() < 1e-12);
        // A 10 N x force 0.1 m above the sensor gives +1 Nm about y at the sensor.
        let model = SensorModel::new(&quiet(), 1);
        let w = model.load(
            &level(),
            &Vector3::new(0.0, 0.0, 1.1),
            &Vector3::new(10.0, 0.0, 0.0),
            &Vector3::zeros(),
        );
        assert!((w.torque.y - 1.0).abs() < 1e-12, "{}", w.torque);
    }

    #[test]
    fn counts_quantisation_and_saturation() {
        let cfg = SensorConfig {
            quantise: true,
            ..quiet()
        };
        let model = SensorModel::new(&cfg, 1);
        let w = Wrench::from_array([1.03, 0.0, -2.0, 0.0, 0.0, 0.0]);
        let s = model.sample(&w, 0.0, 0, false);
        assert_eq!(
            s.counts[0], 1_000_000,
            "1.03 N rounds to 16/16 N: {:?}",
            s.counts
        );
        assert_eq!(s.counts[2], -2_000_000);
        assert_eq!(s.status, Status(0));
        let big = Wrench::from_array([200.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let s = model.sample(&big, 0.0, 0, false);
        assert!(s.status.is_saturated());
        assert_eq!(s.counts[0], 145_000_000);
        let s = model.sample(&Wrench::zero(), 0.0, 0, true);
        assert!(s.status.is_saturated());
    }

    #[test]
    fn noise_has_the_configured_sigma() {
        let cfg = SensorConfig {
            quantise: false,
            ..SensorConfig::default()
        };
        let model = SensorModel::new(&cfg, 9);
        let n = 5000;
        let mut sq = [0.0; 6];
        for k in 0..n {
            let s = model.sample(&Wrench::zero(), 0.0, k, false);
            for (a, c) in s.counts.iter().enumerate() {
                sq[a] += (f64::from(*c) / 1e6).powi(2);
            }
        }
        let sigma = sq.map(|v| (v / n as f64).sqrt());
        assert!((sigma[0] - 0.02).abs() < 0.002, "{sigma:?}");
        assert!((sigma[2] - 0.05).abs() < 0.004, "{sigma:?}");
        assert!((sigma[5] - 0.0005).abs() < 0.00005, "{sigma:?}");
    }
}
