//! InfluxDB 1.x over HTTP: `CREATE DATABASE` and batches of line protocol
//! to `/write?db=…&precision=ns`. Blocking (ureq, no TLS: plain `http://`,
//! an InfluxDB on the same host or depot network); the recorder runs it on
//! a blocking thread. Whether a failure is worth retrying is the caller's
//! question, answered by [`WriteError::retry`].

use std::time::Duration;

use thiserror::Error;

/// One request's limit.
const TIMEOUT: Duration = Duration::from_secs(10);

#[derive(Debug, Error)]
pub enum WriteError {
    /// Refused for good (4xx: a malformed point, a missing database):
    /// sending it again would fail again.
    #[error("InfluxDB refused the write ({status}): {body}")]
    Rejected { status: u16, body: String },
    /// Not reached, timed out, or a server error (5xx): try again later.
    #[error("InfluxDB at {url}: {message}")]
    Unavailable { url: String, message: String },
}

impl WriteError {
    pub fn retry(&self) -> bool {
        matches!(self, WriteError::Unavailable { .. })
    }
}

/// An InfluxDB 1.x server and database.
#[derive(Debug, Clone)]
pub struct Influx {
    base: String,
    db: String,
    agent: ureq::Agent,
}

impl Influx {
    /// The server at `url` (`http://host:port`), database `db`.
    pub fn new(url: &str, db: &str) -> Influx {
        let agent = ureq::Agent::config_builder()
            .timeout_global(Some(TIMEOUT))
            .http_status_as_error(false)
            .build()
            .into();
        Influx {
            base: url.trim_end_matches('/').to_owned(),
            db: db.to_owned(),
            agent,
        }
    }

    fn answer(&self, url: &str, r: Result<ureq::http::Response<ureq::Body>, ureq::Error>) -> Result<(), WriteError> {
        let mut resp = r.map_err(|e| WriteError::Unavailable {
            url: url.to_owned(),
            message: e.to_string(),
        })?;
        let status = resp.status().as_u16();
        if (200..300).contains(&status) {
            return Ok(());
        }
        let body = resp.body_mut().read_to_string().unwrap_or_default();
        if (400..500).contains(&status) {
            Err(WriteError::Rejected { status, body })
        } else {
            Err(WriteError::Unavailable {
                url: url.to_owned(),
                message: format!("status {status}: {body}"),
            })
        }
    }

    /// `CREATE DATABASE` (nothing happens if it exists).
    pub fn create_database(&self) -> Result<(), WriteError> {
        let url = format!("{}/query", self.base);
        let q = format!("CREATE DATABASE \"{}\"", self.db.replace('"', "\\\""));
        let r = self.agent.post(&url).query("q", &q).send_empty();
        self.answer(&url, r)
    }

    /// Write `lines` (line protocol, ns timestamps).
    pub fn write(&self, lines: &str) -> Result<(), WriteError> {
        let url = format!("{}/write", self.base);
        let r = self
            .agent
            .post(&url)
            .query("db", &self.db)
            .query("precision", "ns")
            .header("Content-Type", "text/plain; charset=utf-8")
            .send(lines);
        self.answer(&url, r)
    }
}
