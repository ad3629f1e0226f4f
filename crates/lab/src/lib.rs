//! The lab bench around the dq-admittance service: everything a researcher or developer runs
//! next to it and that the robot PC's service binary must not carry (plotting, fonts, random
//! sampling, the in-process emulator).
//!
//! - [`demo`]: the daemon against the emulator on loopback, with a summary;
//! - [`experiment`]: the paper's section IV-A and IV-D in simulation;
//! - [`export`]: a session log as one CSV row per cycle and as PNG figures;
//! - [`path`]: a square path through the stack, in free motion and under a push;
//! - [`latency_bench`]: the bare UDP echo (the end-to-end benchmark's floor) and the response
//!   time of every logged cycle.
pub mod demo;
pub mod experiment;
pub mod export;
pub mod latency_bench;
pub mod margin;
pub mod path;
mod scratch;
