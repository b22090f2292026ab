//! The one error of every configuration file the physics reads (the bus
//! file and its sections): a file that cannot be read, cannot be parsed, or
//! holds a value out of its range, each naming the file and the key. Its
//! own file, so that each section's validation (bus, dynamics, local
//! comfort) can return it without importing the bus file's whole parser.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ConfigError {
    /// `hint` says where the path came from (a flag, a key of another
    /// file), so the message says what to change.
    #[error("cannot read {path}: {source}; {hint}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
        hint: &'static str,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{path}: key `{key}` = {value}: {problem}")]
    Invalid {
        path: PathBuf,
        key: String,
        value: String,
        problem: String,
    },
}
