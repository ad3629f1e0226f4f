//! netft (work in progress).
