//! The main package's `src/can/` module, compiled on its own for fuzzing
//! (it depends on nothing else of the crate but the bounded readers of
//! `src/bounded_io.rs`), so that the sanitizer build needs only the CAN
//! module's own dependencies.

#[path = "../../src/bounded_io.rs"]
pub mod bounded_io;
#[path = "../../src/can/mod.rs"]
pub mod can;
