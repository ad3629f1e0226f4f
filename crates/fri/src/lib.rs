//! fri (work in progress).
