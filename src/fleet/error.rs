//! Why a fleet command cannot run: each error names the file, key or
//! endpoint and says what to do.

use std::path::PathBuf;

use thiserror::Error;

#[derive(Debug, Error)]
pub enum FleetError {
    #[error("{path}: cannot load it as a Zenoh configuration (JSON5): {message}; fix the file or leave out --config")]
    ConfigFile { path: PathBuf, message: String },
    #[error("Zenoh configuration key {key}: {message}")]
    ConfigKey { key: String, message: String },
    #[error("{what}: {message}")]
    Zenoh { what: String, message: String },
    #[error("{0}")]
    Influx(String),
    #[error("--http {addr}: cannot listen there: {message}; give a free address (the default is loopback)")]
    Http { addr: String, message: String },
    /// `fleet load` cannot run as asked (limits, endpoints, its table).
    #[error("{0}")]
    Load(String),
    #[error("writing the output: {0}")]
    Output(#[from] std::io::Error),
}

impl FleetError {
    /// A Zenoh error while doing `what`.
    pub fn zenoh(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> FleetError {
        let what = what.into();
        move |e| FleetError::Zenoh {
            what,
            message: e.to_string(),
        }
    }
}
