//! Cross-crate tests live in `tests/tests/`; this library is empty on purpose (Cargo needs a
//! target to hang integration tests on).
#![deny(missing_docs)]
