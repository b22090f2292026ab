//! `hvac-setpoint fleet watch`: the fleet's live view. An advanced
//! subscriber on every bus's setpoints (`bus/*/hvac/setpoint`, the wire
//! contract's [`Template::SETPOINT`]) (the publishers' cached history
//! when they are found, recovery of missed messages by their sequence
//! numbers and heartbeats, and a listener for the ones it cannot get back)
//! and a liveliness subscriber on `bus/*/hvac/alive` (with the tokens
//! already there) feed one row per bus ([`super::row`]). On a terminal the
//! table is redrawn in place; otherwise (or with `--json`) every update is
//! one JSON line, and updates the view could not keep up with (its queue
//! full) are said in a line of their own (`{"event":"dropped",
//! "dropped":N}`, N in all so far) as they happen.
//!
//! The command waits for its router: while nothing listens at its
//! endpoints it tries again with a backoff (0.25 s doubling to 10 s), as
//! the daemon does; a router that is up and refuses the session
//! (credentials, TLS) is an error at once. A vehicle
//! published by two daemons at once (two publishers interleaving on one
//! key, [`super::publishers`]) is reported: `publishers` in its row, a
//! warning in the log.
//!
//! The redraw is two plain ANSI sequences (cursor home, clear screen): the
//! view reads no keys and needs no raw mode, which is what a terminal
//! crate (crossterm) would bring.

use std::collections::HashMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, UNIX_EPOCH};

use tokio::sync::mpsc;
use tracing::warn;

use super::publishers::Publishers;
use super::row::{Change, Fleet, Row, json_line};
use super::{FleetError, session};
use crate::wire::Template;

/// Updates queued from Zenoh's threads at most (more are dropped and
/// counted: the view never blocks Zenoh).
const QUEUE: usize = 4096;
/// The terminal is redrawn at most this often, and at least every second
/// (the ages move).
const REDRAW: Duration = Duration::from_millis(250);
/// Waiting for the router: the first retry after this, doubling up to
/// [`CONNECT_BACKOFF_MAX`].
const CONNECT_BACKOFF_MIN: Duration = Duration::from_millis(250);
const CONNECT_BACKOFF_MAX: Duration = Duration::from_secs(10);

/// What `fleet watch` was asked for.
#[derive(Debug, Clone)]
pub struct WatchOptions {
    pub connect: Vec<String>,
    pub config_file: Option<PathBuf>,
    /// JSON lines (else a table redrawn in place).
    pub json: bool,
}

/// What Zenoh's callbacks hand the view.
#[derive(Debug)]
pub enum Heard {
    Setpoint {
        key: String,
        payload: Vec<u8>,
        source_unix_s: Option<f64>,
        source: Option<zenoh::session::EntityGlobalId>,
    },
    Alive {
        key: String,
        present: bool,
    },
    Missed {
        source: zenoh::session::EntityGlobalId,
        n: u64,
    },
}

/// Unix seconds now.
pub fn unix_now_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// A sample's source timestamp in Unix seconds.
pub fn timestamp_unix_s(ts: &zenoh::time::Timestamp) -> f64 {
    ts.get_time()
        .to_system_time()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The subscriptions of a fleet view, alive while this is.
pub struct Listening {
    _sub: zenoh_ext::AdvancedSubscriber<()>,
    _misses: zenoh_ext::SampleMissListener<()>,
    _alive: zenoh::pubsub::Subscriber<()>,
    /// Updates dropped because the view fell behind.
    pub dropped: Arc<AtomicU64>,
}

/// Subscribe on `s` to the setpoints (advanced), their misses and the
/// tokens; what is heard arrives on the returned queue.
pub async fn listen(s: &zenoh::Session) -> Result<(Listening, mpsc::Receiver<Heard>), FleetError> {
    let (tx, rx) = mpsc::channel::<Heard>(QUEUE);
    let dropped = Arc::new(AtomicU64::new(0));
    let send = {
        let dropped = dropped.clone();
        move |h: Heard| {
            if tx.try_send(h).is_err() {
                dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    };
    let on_sample = send.clone();
    let sub = session::subscribe_setpoints(s, move |sample| {
        on_sample(Heard::Setpoint {
            key: sample.key_expr().as_str().to_owned(),
            payload: sample.payload().to_bytes().into_owned(),
            source_unix_s: sample.timestamp().map(timestamp_unix_s),
            source: sample.source_info().map(|i| *i.source_id()),
        })
    })
    .await?;
    let on_miss = send.clone();
    let misses = sub
        .sample_miss_listener()
        .callback(move |m| {
            on_miss(Heard::Missed {
                source: m.source(),
                n: u64::from(m.nb()),
            })
        })
        .await
        .map_err(FleetError::zenoh("cannot listen for missed samples"))?;
    let on_alive = send;
    let alive = s
        .liveliness()
        .declare_subscriber(Template::ALIVE.all())
        .history(true)
        .callback(move |sample| {
            on_alive(Heard::Alive {
                key: sample.key_expr().as_str().to_owned(),
                present: sample.kind() == zenoh::sample::SampleKind::Put,
            })
        })
        .await
        .map_err(FleetError::zenoh(format!(
            "cannot subscribe to the tokens {}",
            Template::ALIVE.all()
        )))?;
    Ok((
        Listening {
            _sub: sub,
            _misses: misses,
            _alive: alive,
            dropped,
        },
        rx,
    ))
}

/// The rows, and which publisher is which bus (for the misses).
#[derive(Debug, Default)]
pub struct View {
    pub fleet: Fleet,
    vehicles: HashMap<zenoh::session::EntityGlobalId, String>,
    publishers: Publishers<zenoh::session::EntityGlobalId>,
}

impl View {
    /// Apply what was heard: the change and the row after it, or None
    /// (logged) when it shows nothing.
    pub fn apply(&mut self, heard: Heard) -> Option<(Change, &Row)> {
        match heard {
            Heard::Setpoint {
                key,
                payload,
                source_unix_s,
                source,
            } => match self.fleet.on_setpoint(&key, &payload, source_unix_s) {
                Ok(row) => {
                    let (vehicle, before) = (row.vehicle.clone(), row.publishers);
                    let n = match source {
                        Some(id) => {
                            self.vehicles.insert(id, vehicle.clone());
                            self.publishers.heard(&vehicle, id, unix_now_s())
                        }
                        None => before.max(1),
                    };
                    if n > 1 && before < n {
                        warn!(
                            vehicle = %vehicle.escape_debug(),
                            publishers = n,
                            "more than one daemon publishes as this vehicle (their messages interleave): \
                             give every bus its own vehicle id"
                        );
                    }
                    Some((Change::Setpoint, self.fleet.set_publishers(&vehicle, n)))
                }
                Err(e) => {
                    warn!(error = %e, "message not shown");
                    None
                }
            },
            Heard::Alive { key, present } => match self.fleet.on_alive(&key, present) {
                Ok(x) => Some(x),
                Err(e) => {
                    warn!(error = %e, "token not shown");
                    None
                }
            },
            Heard::Missed { source, n } => {
                let vehicle = self
                    .vehicles
                    .get(&source)
                    .cloned()
                    .unwrap_or_else(|| format!("?{}", source.zid()));
                Some((Change::Missed, self.fleet.on_missed(&vehicle, n)))
            }
        }
    }
}

/// Open a client session for `connect` / `config_file`.
pub async fn open(connect: &[String], config_file: Option<&std::path::Path>) -> Result<zenoh::Session, FleetError> {
    let c = session::config("client", config_file, connect)?;
    zenoh::open(c)
        .await
        .map_err(FleetError::zenoh(format!("cannot connect to {connect:?}")))
}

/// Whether anything accepts a TCP connection at one of the `tcp/` or
/// `tls/` endpoints of `connect` (within 1 s each).
async fn some_endpoint_listens(connect: &[String]) -> bool {
    for ep in connect {
        let Some(addr) = ep.strip_prefix("tcp/").or_else(|| ep.strip_prefix("tls/")) else {
            continue;
        };
        // Zenoh's endpoint metadata (`?…`) and configuration (`#…`) are
        // no part of the address.
        let addr = addr.split(['?', '#']).next().unwrap_or_default();
        let probe = tokio::time::timeout(Duration::from_secs(1), tokio::net::TcpStream::connect(addr));
        if matches!(probe.await, Ok(Ok(_))) {
            return true;
        }
    }
    false
}

/// [`open`], tried again with a backoff while no router answers, until
/// `shutdown` resolves (then None). A configuration that cannot load fails
/// at once, and so does a session that a router which is up refuses
/// (credentials, TLS, its session limit): waiting would not help. With
/// several endpoints the client session uses the first that answers
/// (said at start).
pub async fn open_retrying(
    connect: &[String],
    config_file: Option<&std::path::Path>,
    shutdown: &mut (impl Future<Output = ()> + Unpin),
) -> Result<Option<zenoh::Session>, FleetError> {
    if connect.len() > 1 {
        tracing::info!(
            connect = ?connect,
            "several --connect endpoints: a client session uses the first endpoint that answers, the others are fallbacks"
        );
    }
    let mut backoff = CONNECT_BACKOFF_MIN;
    loop {
        // Checked first: a bad file is no reason to wait.
        session::config("client", config_file, connect)?;
        match open(connect, config_file).await {
            Ok(s) => return Ok(Some(s)),
            Err(FleetError::Zenoh { what, message }) if some_endpoint_listens(connect).await => {
                return Err(FleetError::Zenoh {
                    what: format!(
                        "{what} (a router is up there and refused the session: check the credentials and TLS of --config, \
                         and the router's session limit)"
                    ),
                    message,
                });
            }
            Err(e) => warn!(error = %e, retry_in = ?backoff, "no router answers yet; trying again"),
        }
        tokio::select! {
            _ = &mut *shutdown => return Ok(None),
            _ = tokio::time::sleep(backoff) => {}
        }
        backoff = (backoff * 2).min(CONNECT_BACKOFF_MAX);
    }
}

/// Watch until `shutdown` resolves, writing to `out`.
pub async fn run(
    opts: WatchOptions,
    mut out: impl Write,
    shutdown: impl Future<Output = ()>,
) -> Result<(), FleetError> {
    tokio::pin!(shutdown);
    let Some(s) = open_retrying(&opts.connect, opts.config_file.as_deref(), &mut shutdown).await? else {
        return Ok(());
    };
    let (listening, mut rx) = listen(&s).await?;
    let dropped = listening.dropped.clone();
    let mut view = View::default();
    let mut redraw = tokio::time::interval(REDRAW);
    redraw.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let (mut dirty, mut last_draw) = (true, tokio::time::Instant::now());
    let mut dropped_said = 0;
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = redraw.tick(), if !opts.json => {
                if dirty || last_draw.elapsed() >= Duration::from_secs(1) {
                    let table = view.fleet.render(unix_now_s());
                    let lost = dropped.load(Ordering::Relaxed);
                    write!(out, "\x1b[H\x1b[2J{table}")?;
                    if lost > 0 {
                        writeln!(out, "({lost} updates dropped: the view fell behind)")?;
                    }
                    out.flush()?;
                    (dirty, last_draw) = (false, tokio::time::Instant::now());
                }
            }
            heard = rx.recv() => {
                let Some(heard) = heard else { break };
                let now = unix_now_s();
                let line = view.apply(heard).map(|(change, row)| json_line(change, row, now));
                if let Some(line) = line {
                    dirty = true;
                    if opts.json {
                        writeln!(out, "{line}")?;
                        // Updates the view could not take (its queue was
                        // full) are said as they happen: a line reader
                        // must know that the lines are not all there.
                        let lost = dropped.load(Ordering::Relaxed);
                        if lost > dropped_said {
                            writeln!(out, "{{\"event\":\"dropped\",\"dropped\":{lost}}}")?;
                            dropped_said = lost;
                        }
                        out.flush()?;
                    }
                }
            }
        }
    }
    drop(listening);
    s.close().await.map_err(FleetError::zenoh("closing the session"))?;
    Ok(())
}
