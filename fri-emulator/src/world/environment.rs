//! Contact wrenches of a scenario: scripted segments, a spring to a moving target, a wall.
//! All in the base frame, acting at the TCP (torques about the TCP).

use dq::Vector3;

use crate::scenario::{SpringScenario, WallScenario, WorldScenario, WrenchSegment};

/// The scripted world around the TCP.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    segments: Vec<WrenchSegment>,
    spring: Option<SpringScenario>,
    wall: Option<WallScenario>,
    /// TCP position at start-up, base frame, m: origin of spring targets and wall offsets.
    origin: Vector3,
}

/// A contact wrench: force (N) and torque about the TCP (Nm), base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Force, N.
    pub force: Vector3,
    /// Torque about the TCP, Nm.
    pub torque: Vector3,
}

impl Contact {
    /// No contact.
    pub fn zero() -> Self {
        Self {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        }
    }
}

/// Trapezoid weight of a segment at `t`: 0 outside, ramps of `ramp_s` at both ends.
fn segment_weight(seg: &WrenchSegment, t: f64) -> f64 {
    if t < seg.start_s || t >= seg.end_s {
        return 0.0;
    }
    if seg.ramp_s <= 0.0 {
        return 1.0;
    }
    let up = (t - seg.start_s) / seg.ramp_s;
    let down = (seg.end_s - t) / seg.ramp_s;
    up.min(down).min(1.0)
}

/// Piecewise-linear interpolation of `[t, x, y, z]` rows, held at both ends.
fn waypoint_offset(rows: &[[f64; 4]], t: f64) -> Vector3 {
    let at = |r: &[f64; 4]| Vector3::new(r[1], r[2], r[3]);
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Vector3::zeros();
    };
    if t <= first[0] {
        return at(first);
    }
    for pair in rows.windows(2) {
        let (a, b) = (&pair[0], &pair[1]);
        if t < b[0] {
            let span = b[0] - a[0];
            let s = if span > 0.0 { (t - a[0]) / span } else { 1.0 };
            return at(a) + (at(b) - at(a)) * s;
        }
    }
    at(last)
}

impl Environment {
    /// From the scenario and the TCP position at start-up.
    pub fn new(world: &WorldScenario, origin: Vector3) -> Self {
        Self {
            segments: world.wrench.clone(),
            spring: world.spring.clone(),
            wall: world.wall.clone(),
            origin,
        }
    }

    /// The spring's target position at `t` (base frame, m), if a spring is configured.
    pub fn spring_target(&self, t: f64) -> Option<Vector3> {
        self.spring
            .as_ref()
            .map(|s| self.origin + waypoint_offset(&s.waypoints, t))
    }

    /// The contact wrench at time `t` s with the TCP at `p` (m) moving at `v` (m/s).
    pub fn contact(&self, t: f64, p: &Vector3, v: &Vector3) -> Contact {
        let mut c = Contact::zero();
        for seg in &self.segments {
            let w = segment_weight(seg, t);
            if w > 0.0 {
                c.force += Vector3::from(seg.force_n) * w;
                c.torque += Vector3::from(seg.torque_nm) * w;
            }
        }
        if let Some(s) = &self.spring {
            let active = t >= s.start_s && s.end_s.is_none_or(|end| t < end);
            if active {
                let target = self.origin + waypoint_offset(&s.waypoints, t);
                let mut f = (target - p) * s.stiffness_n_per_m - v * s.damping_n_s_per_m;
                if let Some(max) = s.max_force_n {
                    let n = f.norm();
                    if n > max {
                        f *= max / n;
                    }
                }
                c.force += f;
            }
        }
        if let Some(w) = &self.wall {
            let n = Vector3::from(w.normal);
            let plane = self.origin + Vector3::from(w.offset_m);
            let depth = -(p - plane).dot(&n);
            if depth > 0.0 {
                // A wall pushes, it never pulls (damping only while it still pushes).
                let push = (w.stiffness_n_per_m * depth - w.damping_n_s_per_m * v.dot(&n)).max(0.0);
                c.force += n * push;
            }
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg() -> WrenchSegment {
        WrenchSegment {
            start_s: 1.0,
            end_s: 3.0,
            ramp_s: 0.5,
            force_n: [10.0, 0.0, 0.0],
            torque_nm: [0.0, 0.0, 1.0],
        }
    }

    #[test]
    fn trapezoid() {
        assert_eq!(segment_weight(&seg(), 0.5), 0.0);
        assert!((segment_weight(&seg(), 1.25) - 0.5).abs() < 1e-12);
        assert_eq!(segment_weight(&seg(), 2.0), 1.0);
        assert!((segment_weight(&seg(), 2.75) - 0.5).abs() < 1e-12);
        assert_eq!(segment_weight(&seg(), 3.0), 0.0);
    }

    #[test]
    fn spring_and_wall() {
        let world = WorldScenario {
            wrench: vec![seg()],
            spring: Some(SpringScenario {
                stiffness_n_per_m: 100.0,
                damping_n_s_per_m: 0.0,
                start_s: 0.0,
                end_s: None,
                max_force_n: Some(5.0),
                waypoints: vec![
                    [0.0, 0.0, 0.0, 0.0],
                    [1.0, 0.02, 0.0, 0.0],
                    [2.0, 0.2, 0.0, 0.0],
                ],
            }),
            wall: Some(WallScenario {
                offset_m: [0.0, 0.0, -0.01],
                normal: [0.0, 0.0, 1.0],
                stiffness_n_per_m: 1000.0,
                damping_n_s_per_m: 0.0,
            }),
        };
        let env = Environment::new(&world, Vector3::new(0.5, 0.0, 0.5));
        let p = Vector3::new(0.5, 0.0, 0.5);
        let c = env.contact(0.5, &p, &Vector3::zeros());
        assert!((c.force.x - 1.0).abs() < 1e-12, "{}", c.force);
        let c = env.contact(2.0, &p, &Vector3::zeros());
        assert!(
            (c.force.x - 15.0).abs() < 1e-9,
            "spring capped at 5 N plus the 10 N segment: {}",
            c.force
        );
        let below = Vector3::new(0.5, 0.0, 0.485);
        let c = env.contact(0.0, &below, &Vector3::zeros());
        // Wall 1000 N/m x 5 mm, plus the spring pulling back up to its target 15 mm above.
        assert!((c.force.z - 6.5).abs() < 1e-9, "{}", c.force);
    }
}
