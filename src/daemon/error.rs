//! The daemon's errors: what stops `serve` from starting (or a reload from
//! taking effect), each naming the file, key or resource and what to do.
//! Faults while running (bad frames, stale inputs, a bus that goes away)
//! are not errors: they are counted and logged, and the daemon goes on.

use std::path::PathBuf;

use thiserror::Error;

use crate::can::DbcError;
use crate::daemon::config::DaemonConfigError;
use crate::table::TableError;

#[derive(Debug, Error)]
pub enum DaemonError {
    #[error(transparent)]
    Config(#[from] DaemonConfigError),
    #[error("{config}: table: {source}")]
    Table { config: PathBuf, source: TableError },
    #[error("{config}: window: {source}")]
    Window { config: PathBuf, source: TableError },
    #[error("{config}: DBC: {source}")]
    Dbc { config: PathBuf, source: DbcError },
    #[error("{config}: {message}")]
    Mapping { config: PathBuf, message: String },
    #[error("{config}: {source}")]
    Baseline {
        config: PathBuf,
        source: crate::daemon::pipeline::baseline::BaselineError,
    },
    /// `[depot]`: a planner file that cannot be read or used.
    #[error("{config}: {message}")]
    Depot { config: PathBuf, message: String },
    #[error("cannot read zenoh.config_file {path}: {source}")]
    ZenohFile { path: PathBuf, source: std::io::Error },
    #[error("Zenoh setting {key}: {message}")]
    ZenohConfig { key: String, message: String },
    #[error("{what}: {message}")]
    Zenoh { what: String, message: String },
    #[error("zenoh.listen {endpoint:?}: {message}")]
    Guard { endpoint: String, message: String },
    #[error("{config}: a reload cannot change {keys}; restart the daemon to apply them")]
    RestartOnly { config: PathBuf, keys: String },
    #[error("the reload task failed: {0}")]
    Reload(String),
    #[error("cannot start the daemon: {what}: {source}")]
    Os { what: &'static str, source: std::io::Error },
}
