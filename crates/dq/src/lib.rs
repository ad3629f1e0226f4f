//! Dual-quaternion algebra for rigid-body poses, twists and wrenches.
//!
//! Conventions follow DQ Robotics (the library the ACLog paper's experiments ran on):
//! a dual quaternion is `x = P + ε D`, stored as `vec8(x) = [P.w, P.x, P.y, P.z, D.w, D.x, D.y, D.z]`;
//! a unit dual quaternion representing a pose is `x = r + ε ½ p r`, with `r` the rotation and
//! `p` the translation expressed in the frame the pose is measured from; pure dual quaternions
//! (twists, wrenches, logarithms) use `vec6 = [P.x, P.y, P.z, D.x, D.y, D.z]`.
//!
//! Everything here is `Copy`, fixed-size and free of heap allocation, so it can run in a
//! hard-real-time loop.

mod dual_quaternion;
mod quaternion;
pub mod types;

pub use dual_quaternion::DualQuaternion;
pub use quaternion::Quaternion;
pub use types::*;

/// Re-export of the linear-algebra crate used in every public signature.
pub use nalgebra;
