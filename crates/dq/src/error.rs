//! The crate's error type.

/// Why a dual-quaternion operation could not be carried out.
///
/// Small and `Copy`, so it can be returned from the real-time path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DqError {
    /// The primary part is zero (or not finite), so the dual quaternion has no inverse and
    /// cannot be normalised.
    #[error("dual quaternion is not invertible: its primary part is zero")]
    NotInvertible,
    /// The input was required to be a unit dual quaternion (`‖P‖ = 1`, `P·D = 0`) and is not.
    #[error("dual quaternion is not unit: |‖P‖ - 1| or |P·D| exceeds the tolerance")]
    NotUnit,
    /// A coefficient is NaN or infinite.
    #[error("dual quaternion has a non-finite coefficient")]
    NotFinite,
}
