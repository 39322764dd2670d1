//! Cross-crate regression tests live in tests/; this library holds what they share.

pub mod vtu;
