//! `hvac-setpoint fleet record`: the setpoints behind a router into
//! InfluxDB 1.x. An advanced subscriber on `bus/*/hvac/setpoint` (history
//! of the publishers it finds, recovery of missed messages, a listener for
//! the ones it cannot get) feeds a bounded buffer of line-protocol points
//! ([`super::line_protocol`]), each message once ([`super::seen`]), with the
//! sample's source timestamp as the point's time. Batches go out while the
//! samples keep coming; a failed batch stays in the buffer and is sent
//! again after a backoff (100 ms doubling to 5 s), so that nothing received
//! is lost to an InfluxDB or network outage, a busy server (429) or a
//! failing one (5xx). A database that went away (404 "database not
//! found") is created again, as the recorder created it at start, and the
//! batch written after it. Only a full buffer drops (counted, logged), and
//! a batch InfluxDB refuses for good (another 4xx, counted, logged); a
//! message of a vehicle id that no Zenoh key or InfluxDB tag can carry
//! ([`crate::wire::keys::check_vehicle`]) is counted as bad rather than
//! sent (it would spoil its whole batch). A vehicle id published by two
//! daemons at once is logged and counted ([`super::publishers`]): their
//! points share one tag. At stop (SIGTERM, SIGINT, SIGHUP) the buffer is
//! flushed within a deadline and the tally printed as one JSON line.

use std::collections::VecDeque;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use serde::Serialize;
use tokio::sync::mpsc;
use tracing::{info, warn};

use super::influx::{self, Influx, WriteError};
use super::line_protocol::{StoredSetpoint, point};
use super::publishers::Publishers;
use super::seen::Seen;
use super::watch::{open_retrying, unix_now_s};
use super::{FleetError, session};
use crate::wire::Template;
use crate::wire::views::View;

/// Samples queued from Zenoh's threads at most (more are dropped, counted).
const QUEUE: usize = 4096;
/// Points per write at most.
const BATCH_POINTS: usize = 1000;
/// A batch goes out this long after its first point at the latest.
const BATCH_DELAY: Duration = Duration::from_millis(200);
const BACKOFF_MIN: Duration = Duration::from_millis(100);
const BACKOFF_MAX: Duration = Duration::from_secs(5);
/// What is still buffered at stop gets this long to reach InfluxDB.
const FLUSH_DEADLINE: Duration = Duration::from_secs(10);

/// What `fleet record` was asked for.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub connect: Vec<String>,
    pub config_file: Option<PathBuf>,
    pub influx_url: String,
    pub db: String,
    /// Points buffered at most (received, not yet written).
    pub buffer_points: usize,
}

/// What happened to the samples, printed at stop.
#[derive(Debug, Default, Clone, Serialize)]
pub struct Tally {
    /// Setpoint samples heard (live, history, recovered).
    pub received: u64,
    /// Of those, already stored once.
    pub duplicates: u64,
    /// Not a setpoint message of a schema this build reads.
    pub bad: u64,
    pub written: u64,
    /// HTTP writes that stored their batch whole, and the most points one
    /// carried.
    pub batches: u64,
    pub largest_batch: u64,
    /// Refused by InfluxDB for good (4xx).
    pub rejected: u64,
    /// Dropped: the queue or the buffer was full.
    pub dropped: u64,
    /// Writes that failed and were tried again.
    pub retries: u64,
    /// Messages the subscriber knows it missed and could not recover.
    pub missed: u64,
    /// Still buffered when the flush deadline ran out.
    pub unflushed: u64,
    /// Vehicle ids that more than one daemon published as at once (their
    /// points share one tag).
    pub shared_vehicle_ids: u64,
}

#[derive(Debug)]
enum Heard {
    Sample {
        key: String,
        payload: Vec<u8>,
        time_ns: Option<u64>,
        source: Option<zenoh::session::EntityGlobalId>,
    },
    Missed(u64),
}

/// The point of a sample, or None when it is no setpoint message this
/// build reads.
pub(crate) fn to_point(key: &str, payload: &[u8], time_ns: Option<u64>) -> Option<(String, u64, String)> {
    let vehicle = Template::SETPOINT.vehicle_of(key).ok()?;
    crate::wire::keys::check_vehicle(vehicle).ok()?;
    let m = StoredSetpoint::parse(payload).ok()?;
    if m.vehicle != vehicle {
        return None;
    }
    let t = time_ns.unwrap_or((m.time_unix_s * 1e9) as u64);
    Some((vehicle.to_owned(), m.seq, point(vehicle, &m, t)))
}

/// Record until `shutdown` resolves; the tally goes to `out` as one JSON
/// line at the end.
pub async fn run(
    opts: RecordOptions,
    mut out: impl Write,
    shutdown: impl Future<Output = ()>,
) -> Result<Tally, FleetError> {
    check(&opts)?;
    let influx = Influx::new(&opts.influx_url, &opts.db);
    tokio::pin!(shutdown);
    let Some(s) = open_retrying(&opts.connect, opts.config_file.as_deref(), &mut shutdown).await? else {
        let tally = Tally::default();
        writeln!(out, "{}", serde_json::to_string(&tally).unwrap_or_default())?;
        return Ok(tally);
    };
    let (tx, mut rx) = mpsc::channel::<Heard>(QUEUE);
    let queue_full = Arc::new(AtomicU64::new(0));
    let send = {
        let (tx, full) = (tx.clone(), queue_full.clone());
        move |h: Heard| {
            if tx.try_send(h).is_err() {
                full.fetch_add(1, Ordering::Relaxed);
            }
        }
    };
    drop(tx);
    let on_sample = send.clone();
    let sub = session::subscribe_setpoints(&s, move |sample| {
        on_sample(Heard::Sample {
            key: sample.key_expr().as_str().to_owned(),
            payload: sample.payload().to_bytes().into_owned(),
            time_ns: sample.timestamp().map(|t| t.get_time().as_nanos()),
            source: sample.source_info().map(|i| *i.source_id()),
        })
    })
    .await?;
    let _misses = sub
        .sample_miss_listener()
        .callback(move |m| send(Heard::Missed(u64::from(m.nb()))))
        .await
        .map_err(FleetError::zenoh("cannot listen for missed samples"))?;
    info!(influx = %opts.influx_url, db = %opts.db, "recording");

    let mut rec = Recorder::new();
    rec.record(&opts, &influx, &mut rx, &mut shutdown).await?;
    if let Some((_, h)) = rec.in_flight.take() {
        h.abort();
    }
    let mut tally = rec.tally;
    tally.dropped += queue_full.load(Ordering::Relaxed);
    tally.unflushed = rec.buffer.len() as u64;
    tally.shared_vehicle_ids = rec.shared.len() as u64;
    drop(sub);
    let _ = s.close().await;
    writeln!(out, "{}", serde_json::to_string(&tally).unwrap_or_default())?;
    out.flush()?;
    info!(tally = ?tally, "record stopped");
    Ok(tally)
}

/// The options checked before anything starts: an InfluxDB URL this
/// client can send to, and room for one point at least.
pub fn check(opts: &RecordOptions) -> Result<(), FleetError> {
    influx::check_url(&opts.influx_url)
        .map_err(|why| FleetError::Influx(format!("--influx {}: {why}", opts.influx_url)))?;
    if opts.buffer_points == 0 {
        return Err(FleetError::Influx(
            "--buffer-points 0: every point would be dropped; give 1 or more (the default is 100000)".into(),
        ));
    }
    Ok(())
}

/// Log the `n`th event of a kind that repeats: the first ten, then every
/// thousandth.
fn worth_logging(n: u64) -> bool {
    n <= 10 || n.is_multiple_of(1000)
}

/// A write to InfluxDB on a blocking thread: the points it carries (0 for
/// creating the database) and its outcome.
type InFlight = (usize, tokio::task::JoinHandle<Result<(), WriteError>>);

/// The recorder between events: the tally, the messages already stored,
/// the points received and not yet written, the write in flight, and when
/// the next write may go out.
struct Recorder {
    tally: Tally,
    /// Per (vehicle, publisher).
    seen: Seen<(String, Option<zenoh::session::EntityGlobalId>)>,
    buffer: VecDeque<String>,
    backoff: Duration,
    next_try: tokio::time::Instant,
    /// When the oldest buffered point arrived.
    oldest: Option<tokio::time::Instant>,
    /// Whether the database has been created (again, after it went
    /// away).
    db_ready: bool,
    /// Whether it was created once: a refusal to create it again is
    /// retried (the points wait in the buffer), not the end.
    db_created_once: bool,
    in_flight: Option<InFlight>,
    /// Who publishes as which vehicle, and the vehicles published by more
    /// than one daemon.
    publishers: Publishers<Option<zenoh::session::EntityGlobalId>>,
    shared: std::collections::HashSet<String>,
}

impl Recorder {
    /// Nothing received yet; the database is created first.
    fn new() -> Self {
        Recorder {
            tally: Tally::default(),
            seen: Seen::default(),
            buffer: VecDeque::new(),
            backoff: BACKOFF_MIN,
            next_try: tokio::time::Instant::now(),
            oldest: None,
            db_ready: false,
            db_created_once: false,
            in_flight: None,
            publishers: Publishers::default(),
            shared: Default::default(),
        }
    }

    /// Take in what `rx` hears and write it out until `shutdown` resolves
    /// (or the samples stop), then flush until the buffer is empty or the
    /// flush deadline has passed.
    async fn record(
        &mut self,
        opts: &RecordOptions,
        influx: &Influx,
        rx: &mut mpsc::Receiver<Heard>,
        shutdown: impl Future<Output = ()>,
    ) -> Result<(), FleetError> {
        tokio::pin!(shutdown);
        let mut stopping: Option<tokio::time::Instant> = None;
        loop {
            let now = tokio::time::Instant::now();
            if let Some(deadline) = stopping
                && (now >= deadline || (self.buffer.is_empty() && self.in_flight.is_none()))
            {
                break;
            }
            let due = if !self.db_ready || self.buffer.len() >= BATCH_POINTS || stopping.is_some() {
                self.next_try
            } else {
                self.oldest.map_or(now, |t| t + BATCH_DELAY).max(self.next_try)
            };
            let want_write = self.in_flight.is_none() && (!self.db_ready || !self.buffer.is_empty());
            tokio::select! {
                _ = tokio::time::sleep_until(stopping.unwrap_or(now)), if stopping.is_some() => {}
                _ = &mut shutdown, if stopping.is_none() => {
                    stopping = Some(tokio::time::Instant::now() + FLUSH_DEADLINE);
                }
                done = async { (&mut self.in_flight.as_mut().expect("guarded").1).await }, if self.in_flight.is_some() => {
                    let result = done.unwrap_or_else(|e| Err(WriteError::Unavailable { url: opts.influx_url.clone(), message: e.to_string() }));
                    self.on_written(result, &opts.db)?;
                }
                _ = tokio::time::sleep_until(due), if want_write => self.start_write(influx),
                heard = rx.recv(), if stopping.is_none() => {
                    match heard {
                        None => stopping = Some(tokio::time::Instant::now() + FLUSH_DEADLINE),
                        Some(heard) => self.on_heard(heard, opts.buffer_points),
                    }
                }
            }
        }
        Ok(())
    }

    /// The write in flight ended with `result`: written (or the database
    /// created), failed and kept for a retry after the backoff, or refused
    /// and its points dropped; a refused database `db` ends the recording.
    fn on_written(&mut self, result: Result<(), WriteError>, db: &str) -> Result<(), FleetError> {
        let (n, _) = self.in_flight.take().expect("in flight");
        match result {
            Ok(()) => {
                if !self.db_ready {
                    if self.db_created_once {
                        info!(db, "database created again");
                    }
                    self.db_ready = true;
                    self.db_created_once = true;
                } else {
                    self.buffer.drain(..n);
                    self.tally.written += n as u64;
                    self.tally.batches += 1;
                    self.tally.largest_batch = self.tally.largest_batch.max(n as u64);
                    // Only a write ends a backoff: a database created
                    // again that still refuses writes backs off too.
                    self.backoff = BACKOFF_MIN;
                }
                self.next_try = tokio::time::Instant::now();
            }
            Err(e @ WriteError::DatabaseNotFound { .. }) => {
                // Ours (created at start): created again, then the batch.
                self.tally.retries += 1;
                warn!(error = %e, buffered = self.buffer.len(), retry_in = ?self.backoff, "the database went away; creating it again, the points kept");
                self.db_ready = false;
                self.next_try = tokio::time::Instant::now() + self.backoff;
                self.backoff = (self.backoff * 2).min(BACKOFF_MAX);
            }
            Err(e) if e.retry() || (!self.db_ready && self.db_created_once) => {
                self.tally.retries += 1;
                warn!(error = %e, retry_in = ?self.backoff, buffered = self.buffer.len(), "write failed; kept, trying again");
                self.next_try = tokio::time::Instant::now() + self.backoff;
                self.backoff = (self.backoff * 2).min(BACKOFF_MAX);
            }
            Err(WriteError::PartialWrite { dropped, body }) if self.db_ready => {
                let dropped = dropped.min(n);
                warn!(
                    error = %body,
                    points = n,
                    refused = dropped,
                    "InfluxDB stored part of the batch; the refused points are counted as rejected"
                );
                self.buffer.drain(..n);
                self.tally.written += (n - dropped) as u64;
                self.tally.rejected += dropped as u64;
            }
            Err(e) => {
                warn!(error = %e, points = n, "write refused for good; those points are dropped (counted as rejected)");
                if self.db_ready {
                    self.buffer.drain(..n);
                    self.tally.rejected += n as u64;
                } else {
                    return Err(FleetError::Influx(format!("cannot create database {db}: {e}")));
                }
            }
        }
        self.oldest = (!self.buffer.is_empty()).then(tokio::time::Instant::now);
        Ok(())
    }

    /// Start the next write: the database first, then a batch of at most
    /// `BATCH_POINTS` buffered points.
    fn start_write(&mut self, influx: &Influx) {
        let influx = influx.clone();
        if !self.db_ready {
            self.in_flight = Some((0, tokio::task::spawn_blocking(move || influx.create_database())));
        } else {
            let n = self.buffer.len().min(BATCH_POINTS);
            let body: String = self.buffer.iter().take(n).map(String::as_str).collect();
            self.in_flight = Some((n, tokio::task::spawn_blocking(move || influx.write(&body))));
        }
    }

    /// A sample or a miss: counted, and a setpoint heard for the first
    /// time buffered as a point (dropped when `buffer_points` are waiting).
    fn on_heard(&mut self, heard: Heard, buffer_points: usize) {
        match heard {
            Heard::Missed(n) => self.tally.missed += n,
            Heard::Sample {
                key,
                payload,
                time_ns,
                source,
            } => {
                self.tally.received += 1;
                match to_point(&key, &payload, time_ns) {
                    None => {
                        self.tally.bad += 1;
                        if worth_logging(self.tally.bad) {
                            warn!(
                                key = %key.escape_debug(),
                                bad = self.tally.bad,
                                "not stored: no setpoint message of this schema, or a vehicle id a tag cannot carry"
                            );
                        }
                    }
                    Some((vehicle, seq, line)) => {
                        if self.publishers.heard(&vehicle, source, unix_now_s()) > 1
                            && self.shared.insert(vehicle.clone())
                        {
                            warn!(
                                vehicle = %vehicle,
                                "more than one daemon publishes as this vehicle: their points share one tag; \
                                 give every bus its own vehicle id"
                            );
                        }
                        if !self.seen.first_time((vehicle, source), seq) {
                            self.tally.duplicates += 1;
                        } else if self.buffer.len() >= buffer_points {
                            self.tally.dropped += 1;
                            if worth_logging(self.tally.dropped) {
                                warn!(
                                    dropped = self.tally.dropped,
                                    buffer_points,
                                    "the buffer is full (InfluxDB does not take the points): new points dropped"
                                );
                            }
                        } else {
                            self.buffer.push_back(line);
                            self.oldest.get_or_insert_with(tokio::time::Instant::now);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_setpoint_messages_of_this_schema_and_their_own_bus_become_points() {
        let m = r#"{"schema":"hvac-setpoint/setpoint/1","vehicle":"b1","seq":4,"time_unix_s":2.5,"status":"ok",
            "heating_setpoint_c":20.0,"cooling_setpoint_c":26.0,"t_cab_target_c":20.0,"t_cab_c":21.0,"mode":"heating",
            "t_cab_measured_c":null,"rh_measured_pct":null,"p_tot_w":3000.0,"p_baseline_w":4000.0,"pmv":0.0}"#;
        let (v, seq, line) = to_point(&Template::SETPOINT.key("b1"), m.as_bytes(), Some(7)).unwrap();
        assert_eq!((v.as_str(), seq), ("b1", 4));
        assert!(line.ends_with(" 7\n"), "{line}");
        let (_, _, line) = to_point(&Template::SETPOINT.key("b1"), m.as_bytes(), None).unwrap();
        assert!(
            line.ends_with(" 2500000000\n"),
            "the message's time without a sample timestamp: {line}"
        );
        assert!(
            to_point(&Template::SETPOINT.key("b2"), m.as_bytes(), None).is_none(),
            "another bus's key"
        );
        assert!(
            to_point(
                &Template::SETPOINT.key("b1"),
                &m.replace("/1\"", "/2\"").into_bytes(),
                None
            )
            .is_none()
        );
        assert!(to_point(&Template::SETPOINT.key("b1"), b"{", None).is_none());
    }
}
