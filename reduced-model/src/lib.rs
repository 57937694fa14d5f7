//! Modal reduction.
