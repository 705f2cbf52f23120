//! Finite elements.
