//! The dq-admittance daemon library.
pub mod args;
pub mod config;
pub mod output;
pub mod plan;
pub mod progress;
pub mod replay;
pub mod rt;
pub mod session_info;
pub mod side;
pub mod waypoint_file;
