//! The dq-admittance daemon library (work in progress).
pub mod config;
pub mod experiment;
