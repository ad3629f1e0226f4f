//! The dq-admittance daemon library (work in progress).
pub mod experiment;
