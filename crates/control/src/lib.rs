//! The ACLog admittance controller of the paper (outer loop, eq. 5-17), Caccavale et al.'s
//! ACIm for comparison (appendix, eq. 25-26), the log-space kinematic inner loop
//! (eq. 18-24) with its integration into LWR4+ joint position commands, and a deterministic
//! closed-loop simulator.
//!
//! Pure: no I/O, no clock, no threads, no heap. Every state is `Copy`; one
//! [`Controller::step`] per cycle takes the measured joints, the external wrench (base frame)
//! and `dt`, and returns the joint command and everything worth logging. Gains are validated
//! once ([`Gains::new`]) and passed in each cycle, so they can be swapped between cycles.
//! Equations, frames and every choice the paper leaves open: `docs/control-law.md`.
//!
//! Conventions: `vec6` of twists and logs is `[rotation; translation]`; `ζ = [ω; v]` in `F_r`;
//! wrenches are force `f` (N) and torque `τ` (Nm) at the end-effector, with
//! `I# vec6(ς) = [τ; f]` lining up with `ζ`.

mod admittance;
mod controller;
mod error;
mod gains;
mod inner;
mod pinv;
pub mod safety;
pub mod simulation;
mod spd6;
pub mod stiffness;
mod wrench;

pub use admittance::{Admittance, DesiredMotion, Energy, OuterStep, energy_of, representative};
pub use controller::{ControlInput, ControlOutput, Controller, Flags, POSE_UNIT_TOLERANCE};
pub use error::{ControlFault, GainError, InputField, Stage};
pub use gains::{
    AdmittanceLaw, AdmittanceSpec, Dissipation, GainSpec, Gains, InnerSpec, LimitSpec, Options,
    SYMMETRY_TOLERANCE, SingularitySpec,
};
pub use inner::{InnerState, InnerStep, Kinematics, Reference, inner_step, q8_pinv};
pub use pinv::{DampedInverse, Matrix6x7};
pub use wrench::Wrench;
