//! Alignment tests.
