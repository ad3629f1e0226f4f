//! The controller state the step benchmark and the `cold_step` example time: the LWR4 at a
//! bent configuration with x_d 0.4 rad and 6 cm away from its pose.

use control::Controller;
use dq::{DualQuaternion, Quaternion, Vector3, Vector7};
use kinematics::Lwr4;

/// The joint configuration, rad.
pub(crate) const Q: [f64; 7] = [0.1, 0.6, -0.2, -1.2, 0.3, 0.8, 0.2];

/// A controller at [`Q`] whose desired pose is displaced from the measured one.
pub(crate) fn displaced_controller() -> Controller {
    let robot = Lwr4::with_flange();
    let x0 = robot.fk(&Vector7::from(Q));
    let dx = DualQuaternion::from_rotation_translation(
        Quaternion::from_axis_angle(&Vector3::new(0.3, -0.5, 0.8).normalize(), 0.4),
        &Vector3::new(0.05, -0.03, 0.02),
    );
    Controller::new(robot, Q, Some(x0 * dx)).expect("finite start")
}
