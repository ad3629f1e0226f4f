//! The dq-admittance daemon library (work in progress).
pub mod config;
pub mod experiment;
pub mod rt;
pub mod side;
pub mod demo;
