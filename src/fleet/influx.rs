//! InfluxDB 1.x over HTTP: `CREATE DATABASE` and batches of line protocol
//! to `/write?db=…&precision=ns`. Blocking (ureq, no TLS: plain `http://`,
//! an InfluxDB on the same host or depot network); the recorder runs it on
//! a blocking thread. Whether a failure is worth retrying is the caller's
//! question, answered by [`WriteError::retry`]: a server that is busy
//! (429, 408) or failing (5xx) is asked again, a missing database is
//! [`WriteError::DatabaseNotFound`] (the recorder creates it again), and
//! only the other 4xx are final.

use std::time::Duration;

use thiserror::Error;

/// One request's limit.
const TIMEOUT: Duration = Duration::from_secs(10);

#[derive(Debug, Error)]
pub enum WriteError {
    /// Refused for good (a 4xx other than the ones below: a malformed
    /// point, no permission): sending it again would fail again.
    #[error("InfluxDB refused the write ({status}): {body}")]
    Rejected { status: u16, body: String },
    /// Not reached, timed out, busy (429, 408) or a server error (5xx):
    /// try again later.
    #[error("InfluxDB at {url}: {message}")]
    Unavailable { url: String, message: String },
    /// Some points of the batch stored, `dropped` of them refused (400
    /// "partial write": a field of another type than before, a line it
    /// could not parse); at least one, as InfluxDB 1.x reports 0 for a
    /// line it could not parse.
    #[error("InfluxDB stored part of the batch, {dropped} points refused: {body}")]
    PartialWrite { dropped: usize, body: String },
    /// The database is not there (dropped, or another server behind the
    /// address): create it, then write again.
    #[error("InfluxDB: database {db} not found: {body}")]
    DatabaseNotFound { db: String, body: String },
}

impl WriteError {
    /// Worth sending again (after creating the database, for
    /// [`WriteError::DatabaseNotFound`]).
    pub fn retry(&self) -> bool {
        !matches!(self, WriteError::Rejected { .. } | WriteError::PartialWrite { .. })
    }
}

/// What an InfluxDB answer with `status` and `body` to a request at `url`
/// on database `db` means.
pub fn classify(url: &str, db: &str, status: u16, body: String) -> Result<(), WriteError> {
    match status {
        200..=299 => Ok(()),
        404 if body.contains("database not found") => Err(WriteError::DatabaseNotFound {
            db: db.to_owned(),
            body,
        }),
        408 | 429 | 500..=599 => Err(WriteError::Unavailable {
            url: url.to_owned(),
            message: format!("status {status}: {body}"),
        }),
        400 if body.contains("partial write") => {
            let dropped = body
                .rsplit("dropped=")
                .next()
                .filter(|_| body.contains("dropped="))
                .and_then(|rest| {
                    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                    digits.parse::<usize>().ok()
                })
                .unwrap_or(0)
                .max(1);
            Err(WriteError::PartialWrite { dropped, body })
        }
        _ => Err(WriteError::Rejected { status, body }),
    }
}

/// Whether `url` is one this client can send to: `http://` with a host
/// (and an optional port), parsed as a URI. The error says what is wrong.
pub fn check_url(url: &str) -> Result<(), String> {
    if !url.starts_with("http://") {
        return Err("give an http:// URL (this build speaks plain HTTP to InfluxDB)".into());
    }
    let uri: ureq::http::Uri = url
        .parse()
        .map_err(|e| format!("not a URL ({e}); e.g. http://127.0.0.1:8086"))?;
    if uri.host().is_none_or(str::is_empty) {
        return Err("no host in it; e.g. http://127.0.0.1:8086".into());
    }
    if uri.query().is_some() {
        return Err("give the server's base URL without a query (the database is --db)".into());
    }
    Ok(())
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
        classify(url, &self.db, status, body)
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
