//! The daemon's Zenoh side: the session's configuration (the keys of
//! `[zenoh]` on top of an optional Zenoh config file, with the connection
//! limits that keep the network from holding the daemon's descriptors),
//! the input subscribers (which never block Zenoh's threads: a full queue
//! drops the sample and counts it), the payload parser, and the status
//! queryable task.

use std::sync::{Arc, Mutex};

use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use super::clock::Clock;
use super::config::{DaemonConfig, Source};
use super::counters::Counters;
use super::error::DaemonError;
use super::event::{Event, InputId, Reading};
use super::message::{EnergyTally, SCHEMA, SetpointMessage, StatusReply};

/// The latest published setpoint and the energy tally, shared with the
/// status queryable.
pub type Latest = Arc<Mutex<(Option<SetpointMessage>, EnergyTally)>>;

/// Parse a Zenoh input payload: a plain number, or JSON (a number or an
/// object with a numeric "value").
pub fn parse_payload(bytes: &[u8]) -> Option<f64> {
    let text = std::str::from_utf8(bytes).ok()?.trim();
    if let Ok(v) = text.parse::<f64>() {
        return Some(v);
    }
    match serde_json::from_str::<serde_json::Value>(text).ok()? {
        serde_json::Value::Number(n) => n.as_f64(),
        serde_json::Value::Object(o) => o.get("value")?.as_f64(),
        _ => None,
    }
}

/// The Zenoh configuration of a daemon config, listening on `listen`
/// (the configured endpoints, with guarded TLS ones moved behind the
/// guard; see `daemon::guard`).
pub fn zenoh_config(cfg: &DaemonConfig, listen: &[String]) -> Result<zenoh::Config, DaemonError> {
    let z = &cfg.zenoh;
    let mut c = match &z.config_file {
        Some(f) => zenoh::Config::from_file(f).map_err(|e| DaemonError::ZenohConfig {
            key: format!("zenoh.config_file {}", f.display()),
            message: e.to_string(),
        })?,
        None => zenoh::Config::default(),
    };
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    for (key, value) in [
        ("mode", format!("\"{}\"", z.mode)),
        ("listen/endpoints", json(listen)),
        ("connect/endpoints", json(&z.connect)),
        ("scouting/multicast/enabled", z.multicast_scouting.to_string()),
        ("transport/unicast/accept_timeout", z.accept_timeout_ms.to_string()),
        ("transport/unicast/accept_pending", z.accept_pending.to_string()),
        ("transport/unicast/max_sessions", z.max_sessions.to_string()),
        ("transport/unicast/max_links", z.max_links.to_string()),
    ] {
        c.insert_json5(key, &value).map_err(|e| DaemonError::ZenohConfig {
            key: format!("{key} = {value}"),
            message: e.to_string(),
        })?;
    }
    Ok(c)
}

/// Subscribe to every Zenoh input of `cfg`; each sample becomes an event.
pub async fn subscribe_inputs(
    session: &zenoh::Session,
    cfg: &DaemonConfig,
    tx: &mpsc::Sender<Event>,
    counters: &Arc<Counters>,
    clock: Clock,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, DaemonError> {
    let mut subscribers = Vec::new();
    for (name, spec) in cfg.inputs.all() {
        if spec.source != Source::Zenoh {
            continue;
        }
        let input = InputId::of(name);
        let key = cfg.key(spec.key.as_deref().unwrap_or_default());
        let (tx, c) = (tx.clone(), counters.clone());
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                Counters::inc(&c.zenoh_samples);
                let Some(v) = parse_payload(&sample.payload().to_bytes()) else {
                    Counters::inc(&c.zenoh_bad_payload);
                    return;
                };
                // Never block Zenoh's thread: a full queue drops and counts.
                let ev = Event {
                    t_s: clock.now_s(),
                    input,
                    reading: Reading::Value(v),
                };
                if tx.try_send(ev).is_err() {
                    Counters::inc(&c.zenoh_queue_full);
                }
            })
            .await
            .map_err(|e| DaemonError::Zenoh {
                what: format!("cannot subscribe to {key}"),
                message: e.to_string(),
            })?;
        info!(%key, input = %name, "zenoh input");
        subscribers.push(sub);
    }
    Ok(subscribers)
}

/// Answer the status queryable (latest setpoint and counters) until
/// `cancel` fires or the session closes.
pub async fn run_status_queryable(
    session: zenoh::Session,
    key: String,
    latest: Latest,
    counters: Arc<Counters>,
    clock: Clock,
    config: String,
    cancel: CancellationToken,
) -> Result<(), DaemonError> {
    let zenoh = |what: String| {
        move |e: zenoh::Error| DaemonError::Zenoh {
            what,
            message: e.to_string(),
        }
    };
    let queryable = session
        .declare_queryable(key.clone())
        .await
        .map_err(zenoh(format!("cannot declare the queryable on {key}")))?;
    loop {
        let query = tokio::select! {
            _ = cancel.cancelled() => return Ok(()),
            q = queryable.recv_async() => q.map_err(zenoh(format!("status queryable {key} closed")))?,
        };
        let body = {
            let guard = latest.lock().unwrap_or_else(|p| p.into_inner());
            serde_json::to_string(&StatusReply {
                schema: SCHEMA,
                latest: guard.0.as_ref(),
                energy: guard.1,
                counters: counters.snapshot(),
                uptime_s: clock.now_s(),
                config: config.clone(),
            })
            .unwrap_or_default()
        };
        if let Err(e) = query.reply(query.key_expr().clone(), body).await {
            warn!(error = %e, "status reply failed");
        }
    }
}
