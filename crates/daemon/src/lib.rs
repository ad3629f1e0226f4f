//! The dq-admittance daemon library (work in progress).
pub mod config;
pub mod demo;
pub mod experiment;
pub mod rt;
pub mod session_info;
pub mod side;
