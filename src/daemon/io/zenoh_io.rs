//! The daemon's Zenoh side: the session's configuration (the keys of
//! `[zenoh]` on top of an optional Zenoh config file, with the connection
//! limits that keep the network from holding the daemon's descriptors),
//! the input subscribers (the model inputs, the cabin feedback, and an
//! automatic passenger counting system's per-door counters; they never
//! block Zenoh's threads: a full queue drops the sample and counts it), the
//! payload parsers, and the status queryable task. Every sample it sends
//! is `application/json` with a source timestamp from the session's clock.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use crate::daemon::clock::Clock;
use crate::daemon::config::{DaemonConfig, Source, ZenohConfig};
use crate::daemon::counters::Counters;
use crate::daemon::error::DaemonError;
use crate::daemon::event::{Event, InputId, PassengerCount, Reading};
use crate::daemon::pipeline::health::SignalHealth;
use crate::daemon::status::{EnergyTally, SharedNode, StatusReply};
use crate::wire::SCHEMA;
use crate::wire::setpoint::SetpointMessage;

/// The latest published setpoint and the energy tally, shared with the
/// status queryable.
pub type Latest = Arc<Mutex<(Option<SetpointMessage>, EnergyTally, Vec<SignalHealth>)>>;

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
/// guard; see `daemon::io::guard`).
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
        // The session's hybrid logical clock: every sample the daemon
        // publishes carries a source timestamp from it (measurement time
        // for a stored series, not a router's arrival time).
        ("timestamping/enabled", "true".into()),
    ] {
        c.insert_json5(key, &value).map_err(|e| DaemonError::ZenohConfig {
            key: format!("{key} = {value}"),
            message: e.to_string(),
        })?;
    }
    Ok(c)
}

/// The setpoint publisher: zenoh-ext's advanced publisher on `key`, JSON,
/// express (no batching delay: setpoints are small and latency counts),
/// with a sequence number on every sample, a cache of the last
/// `zenoh.cache_max_samples` for late joiners and recovery, a heartbeat
/// every `zenoh.heartbeat_ms`, and its own liveliness token so that
/// advanced subscribers find it and ask for its history.
///
/// The key is declared on the session first (`declare_keyexpr`), so that
/// every sample goes to the router as a declared id with an empty suffix:
/// zenoh 1.10's router caches a sample's route only on a resource with a
/// routing context of its own (`get_data_route` and `RoutingExpr::resource`
/// in `net/routing/dispatcher/`), and computes the matches of any other
/// key on every sample (`Resource::get_matches`, a walk over every bus's
/// keys). The publisher's own interest often declares the key to the
/// router already (the client hat's `decl_key`); this makes it certain.
pub async fn declare_setpoint_publisher(
    session: &zenoh::Session,
    z: &ZenohConfig,
    key: String,
) -> zenoh::Result<zenoh_ext::AdvancedPublisher<'static>> {
    use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};
    let key = session.declare_keyexpr(key).await?;
    session
        .declare_publisher(key)
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .express(true)
        .cache(CacheConfig::default().max_samples(usize::try_from(z.cache_max_samples).unwrap_or(usize::MAX)))
        .sample_miss_detection(MissDetectionConfig::default().heartbeat(Duration::from_millis(z.heartbeat_ms)))
        .publisher_detection()
        .await
}

/// A door's in/out counts of an automatic passenger counting system:
/// JSON `{"in": n, "out": m}` (either may be left out) on a key whose last
/// chunk is the door's number (1..=255). None when it is neither.
pub fn parse_door_counts(key: &str, bytes: &[u8]) -> Option<(u8, Option<f64>, Option<f64>)> {
    let door: u8 = key.rsplit('/').next()?.parse().ok().filter(|&d| d > 0)?;
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    let o = v.as_object()?;
    let get = |k: &str| o.get(k).map(|x| x.as_f64());
    match (get("in"), get("out")) {
        // A key present but not a number: the whole sample is bad.
        (Some(None), _) | (_, Some(None)) | (None, None) => None,
        (i, out) => Some((door, i.flatten(), out.flatten())),
    }
}

/// What a subscription's samples are.
#[derive(Clone, Copy)]
enum Payload {
    /// A number for this input.
    Number(InputId),
    /// A door's in/out counts (`passenger_count.door_counts_key`).
    DoorCounts,
}

/// Subscribe to every Zenoh input of `cfg` (the model inputs, the cabin
/// feedback, the door counters); each sample becomes an event or two.
pub async fn subscribe_inputs(
    session: &zenoh::Session,
    cfg: &DaemonConfig,
    tx: &mpsc::Sender<Event>,
    counters: &Arc<Counters>,
    clock: Clock,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, DaemonError> {
    let mut wanted: Vec<(String, String, Payload)> = Vec::new();
    for (name, spec) in cfg.inputs.all() {
        if spec.source == Source::Zenoh {
            let key = spec.key.as_deref().unwrap_or_default();
            wanted.push((
                format!("inputs.{name}"),
                cfg.key(key),
                Payload::Number(InputId::of(name)),
            ));
        }
    }
    for ((name, spec), input) in cfg
        .feedback
        .all()
        .into_iter()
        .zip(crate::daemon::config::FeedbackConfig::INPUTS)
    {
        if spec.enabled && spec.source == Source::Zenoh {
            let key = spec.key.as_deref().unwrap_or_default();
            wanted.push((format!("feedback.{name}"), cfg.key(key), Payload::Number(input)));
        }
    }
    if !cfg.passenger_count.door_counts_key.is_empty() {
        let key = cfg.key(&cfg.passenger_count.door_counts_key);
        wanted.push(("passenger_count.door_counts_key".into(), key, Payload::DoorCounts));
    }
    let mut subscribers = Vec::new();
    for (name, key, payload) in wanted {
        let (tx, c) = (tx.clone(), counters.clone());
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                Counters::inc(&c.zenoh_samples);
                let bytes = sample.payload().to_bytes();
                let mut ev = Event::at(clock.now_s());
                match payload {
                    Payload::Number(input) => {
                        if let Some(v) = parse_payload(&bytes) {
                            ev.push(input, Reading::Value(v));
                        }
                    }
                    Payload::DoorCounts => {
                        if let Some((door, i, o)) = parse_door_counts(sample.key_expr().as_str(), &bytes) {
                            if let Some(v) = i {
                                ev.push(InputId::Passengers(PassengerCount::DoorIn(door)), Reading::Value(v));
                            }
                            if let Some(v) = o {
                                ev.push(InputId::Passengers(PassengerCount::DoorOut(door)), Reading::Value(v));
                            }
                        }
                    }
                }
                if ev.is_empty() {
                    Counters::inc(&c.zenoh_bad_payload);
                    return;
                }
                // Never block Zenoh's thread: a full queue drops and counts.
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

/// Which depot key a sample came on (`[depot]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DepotKey {
    PluggedIn,
    Departure,
}

impl DepotKey {
    /// Its key's name in `daemon.toml`.
    pub fn config_name(self) -> &'static str {
        match self {
            DepotKey::PluggedIn => "depot.plugged_in.key",
            DepotKey::Departure => "depot.departure_key",
        }
    }
}

/// One depot sample, its payload as it came (parsed by `daemon::depot`).
#[derive(Debug, Clone, PartialEq)]
pub struct DepotSample {
    pub key: DepotKey,
    pub payload: Vec<u8>,
}

/// The longest depot payload taken (bytes): an RFC 3339 time or a bool
/// is some 30; anything longer is counted as bad unread.
pub const DEPOT_PAYLOAD_MAX: usize = 256;

/// Subscribe to the depot's Zenoh keys (the departure, and plugged in when
/// it comes over Zenoh); samples go to `tx`, a full queue drops and counts.
pub async fn subscribe_depot(
    session: &zenoh::Session,
    cfg: &DaemonConfig,
    tx: &mpsc::Sender<DepotSample>,
    counters: &Arc<Counters>,
) -> Result<Vec<zenoh::pubsub::Subscriber<()>>, DaemonError> {
    let d = &cfg.depot;
    let mut wanted = vec![(DepotKey::Departure, cfg.key(&d.departure_key))];
    if d.plugged_in.source == Source::Zenoh {
        wanted.push((DepotKey::PluggedIn, cfg.key(&d.plugged_in.key)));
    }
    let mut subscribers = Vec::new();
    for (which, key) in wanted {
        let (tx, c) = (tx.clone(), counters.clone());
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                Counters::inc(&c.zenoh_samples);
                let payload = sample.payload().to_bytes();
                if payload.len() > DEPOT_PAYLOAD_MAX {
                    Counters::inc(&c.depot_bad_payload);
                    warn!(
                        key = which.config_name(),
                        bytes = payload.len(),
                        "depot payload too long: not used (depot_bad_payload)"
                    );
                    return;
                }
                let s = DepotSample {
                    key: which,
                    payload: payload.into_owned(),
                };
                if tx.try_send(s).is_err() {
                    Counters::inc(&c.zenoh_queue_full);
                }
            })
            .await
            .map_err(|e| DaemonError::Zenoh {
                what: format!("cannot subscribe to {key}"),
                message: e.to_string(),
            })?;
        info!(%key, input = which.config_name(), "zenoh depot input");
        subscribers.push(sub);
    }
    Ok(subscribers)
}

/// Answer the status queryable (latest setpoint and counters) until
/// `cancel` fires or the session closes.
pub async fn run_status_queryable(
    session: zenoh::Session,
    key: String,
    (latest, node): (Latest, SharedNode),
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
            let node = node.lock().unwrap_or_else(|p| p.into_inner()).clone();
            serde_json::to_string(&StatusReply {
                schema: SCHEMA,
                latest: guard.0.as_ref(),
                energy: guard.1,
                counters: counters.snapshot(),
                signals: &guard.2,
                uptime_s: clock.now_s(),
                config: config.clone(),
                j1939: node.j1939,
                commanders_seen: node.commanders_seen,
            })
            .unwrap_or_default()
        };
        let reply = query
            .reply(query.key_expr().clone(), body)
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .timestamp(session.new_timestamp());
        if let Err(e) = reply.await {
            warn!(error = %e, "status reply failed");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn door_counts_name_their_door_by_the_key() {
        let k = "bus/b/apc/door/2";
        assert_eq!(
            parse_door_counts(k, br#"{"in": 3, "out": 1}"#),
            Some((2, Some(3.0), Some(1.0)))
        );
        assert_eq!(parse_door_counts(k, br#"{"out": 4}"#), Some((2, None, Some(4.0))));
        for bad in [
            &br#"{}"#[..],
            br#"{"in": "3"}"#,
            b"3",
            br#"{"in": 1, "out": null}"#,
            b"\xff",
        ] {
            assert_eq!(parse_door_counts(k, bad), None, "{}", String::from_utf8_lossy(bad));
        }
        for key in ["bus/b/apc/door/front", "bus/b/apc/door/0", "bus/b/apc/door/300"] {
            assert_eq!(parse_door_counts(key, br#"{"in": 1}"#), None, "{key}");
        }
    }
}
