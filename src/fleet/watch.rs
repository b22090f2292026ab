//! `hvac-setpoint fleet watch`: the fleet's live view. An advanced
//! subscriber on `bus/*/hvac/setpoint` (the publishers' cached history
//! when they are found, recovery of missed messages by their sequence
//! numbers and heartbeats, and a listener for the ones it cannot get back)
//! and a liveliness subscriber on `bus/*/hvac/alive` (with the tokens
//! already there) feed one row per bus ([`super::row`]). On a terminal the
//! table is redrawn in place; otherwise (or with `--json`) every update is
//! one JSON line.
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
use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};

use super::row::{Change, Fleet, json_line};
use super::{FleetError, session};

/// The key expressions watched.
pub const SETPOINTS: &str = "bus/*/hvac/setpoint";
pub const ALIVE: &str = "bus/*/hvac/alive";
/// Updates queued from Zenoh's threads at most (more are dropped and
/// counted: the view never blocks Zenoh).
const QUEUE: usize = 4096;
/// The terminal is redrawn at most this often, and at least every second
/// (the ages move).
const REDRAW: Duration = Duration::from_millis(250);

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
enum Heard {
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

/// Watch until `shutdown` resolves, writing to `out`.
pub async fn run(
    opts: WatchOptions,
    mut out: impl Write,
    shutdown: impl Future<Output = ()>,
) -> Result<(), FleetError> {
    let c = session::config("client", opts.config_file.as_deref(), &opts.connect)?;
    let s = zenoh::open(c)
        .await
        .map_err(FleetError::zenoh(format!("cannot connect to {:?}", opts.connect)))?;
    let (tx, mut rx) = mpsc::channel::<Heard>(QUEUE);
    let dropped = Arc::new(AtomicU64::new(0));
    let send = {
        let (tx, dropped) = (tx.clone(), dropped.clone());
        move |h: Heard| {
            if tx.try_send(h).is_err() {
                dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    };
    let on_sample = send.clone();
    let sub = s
        .declare_subscriber(SETPOINTS)
        .history(HistoryConfig::default().detect_late_publishers())
        .recovery(RecoveryConfig::default().heartbeat())
        .callback(move |sample| {
            on_sample(Heard::Setpoint {
                key: sample.key_expr().as_str().to_owned(),
                payload: sample.payload().to_bytes().into_owned(),
                source_unix_s: sample.timestamp().map(timestamp_unix_s),
                source: sample.source_info().map(|i| *i.source_id()),
            })
        })
        .await
        .map_err(FleetError::zenoh(format!("cannot subscribe to {SETPOINTS}")))?;
    let on_miss = send.clone();
    let _misses = sub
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
    let _alive = s
        .liveliness()
        .declare_subscriber(ALIVE)
        .history(true)
        .callback(move |sample| {
            on_alive(Heard::Alive {
                key: sample.key_expr().as_str().to_owned(),
                present: sample.kind() == zenoh::sample::SampleKind::Put,
            })
        })
        .await
        .map_err(FleetError::zenoh(format!("cannot subscribe to the tokens {ALIVE}")))?;
    drop(tx);

    let mut fleet = Fleet::default();
    let mut vehicles: HashMap<zenoh::session::EntityGlobalId, String> = HashMap::new();
    let mut redraw = tokio::time::interval(REDRAW);
    redraw.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let (mut dirty, mut last_draw) = (true, tokio::time::Instant::now());
    tokio::pin!(shutdown);
    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            _ = redraw.tick(), if !opts.json => {
                if dirty || last_draw.elapsed() >= Duration::from_secs(1) {
                    let table = fleet.render(unix_now_s());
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
                let line = match heard {
                    Heard::Setpoint { key, payload, source_unix_s, source } => {
                        match fleet.on_setpoint(&key, &payload, source_unix_s) {
                            Ok(row) => {
                                if let Some(id) = source {
                                    vehicles.insert(id, row.vehicle.clone());
                                }
                                Some(json_line(Change::Setpoint, row, now))
                            }
                            Err(e) => {
                                warn!(error = %e, "message not shown");
                                None
                            }
                        }
                    }
                    Heard::Alive { key, present } => match fleet.on_alive(&key, present) {
                        Ok((change, row)) => Some(json_line(change, row, now)),
                        Err(e) => {
                            warn!(error = %e, "token not shown");
                            None
                        }
                    },
                    Heard::Missed { source, n } => {
                        let vehicle = vehicles.get(&source).cloned().unwrap_or_else(|| format!("?{}", source.zid()));
                        Some(json_line(Change::Missed, fleet.on_missed(&vehicle, n), now))
                    }
                };
                if let Some(line) = line {
                    dirty = true;
                    if opts.json {
                        writeln!(out, "{line}")?;
                        out.flush()?;
                    }
                }
            }
        }
    }
    drop(sub);
    s.close().await.map_err(FleetError::zenoh("closing the session"))?;
    Ok(())
}
