//! Deterministic closed-loop simulation (no clock, no threads): the LWR4+ as a
//! position-controlled plant, a free-flying rigid body driven by the admittance law alone
//! (paper Fig. 2), and external wrench inputs. Used by the tests, the experiment CLI and the
//! emulator.

mod answer_delay;
mod closed_loop;
mod free_body;
mod plant;
mod wrench_profile;

pub use answer_delay::{AnswerDelay, AnswerTiming};
pub use closed_loop::ClosedLoop;
pub use free_body::FreeBody;
pub use plant::{Lwr4Plant, ServoModel};
pub use wrench_profile::WrenchProfile;
