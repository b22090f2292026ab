//! The Zenoh configuration of a fleet command: an optional JSON5 file (a
//! client's credentials, TLS; `config/fleet/backend-client.json5`), then
//! the mode and the endpoints of the command line on top, and never
//! multicast scouting (fleet routers are found by address; scouting would
//! open a UDP port).

use std::path::Path;

use super::FleetError;

/// A configuration in `mode` ("client" or "router") from `file` (if
/// given), with `endpoints` to connect to (a client) or listen on (a
/// router) when any are given.
pub fn config(mode: &str, file: Option<&Path>, endpoints: &[String]) -> Result<zenoh::Config, FleetError> {
    let mut c = match file {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| FleetError::ConfigFile {
            path: path.to_owned(),
            message: e.to_string(),
        })?,
        None => zenoh::Config::default(),
    };
    let json = serde_json::to_string(endpoints).unwrap_or_else(|_| "[]".into());
    let mut keys = vec![
        ("mode", format!("\"{mode}\"")),
        ("scouting/multicast/enabled", "false".to_owned()),
    ];
    if !endpoints.is_empty() {
        let key = if mode == "router" {
            "listen/endpoints"
        } else {
            "connect/endpoints"
        };
        keys.push((key, json));
    }
    if mode != "router" {
        // A client listens on nothing.
        keys.push(("listen/endpoints", "[]".to_owned()));
    }
    for (key, value) in keys {
        c.insert_json5(key, &value).map_err(|e| FleetError::ConfigKey {
            key: format!("{key} = {value}"),
            message: e.to_string(),
        })?;
    }
    Ok(c)
}

/// How long a history or recovery query of the advanced subscriber may
/// take (zenoh-ext's default is 10 s; the router applies the query's own
/// timeout). When a whole fleet reconnects at once (a router restart, a
/// depot's buses all starting), every bus's cache is queried in the same
/// few seconds; replies that came after 10 s were measured there, and a
/// query that ends before its reply counts its samples as missed.
pub const QUERY_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(60);

/// Most bus keys one session declares (see [`KeyDeclarer`]); past it the
/// samples of further buses still arrive, by Zenoh's slower path.
pub const MAX_DECLARED_KEYS: usize = 50_000;

/// Declares on a fleet client's session the key expression of every bus
/// it hears from, once, the first time a sample of that bus arrives.
///
/// Why: a client session has routing tables of its own, holding a node
/// per bus (its liveliness tokens, its advanced publisher's token and
/// cache) under `bus/`. A sample the router forwards to this session
/// carries the key as a suffix of `bus` (the prefix this session declared
/// when it subscribed), and its route (which of this session's
/// subscribers get it) is cached only on a resource that has a routing
/// context of its own: zenoh 1.10's `RoutingExpr::resource`
/// (`net/routing/dispatcher/tables.rs`) finds the node of
/// `bus/{vehicle}/hvac/setpoint`, but that node is only the parent of the
/// advanced publisher's keys and has none, so `compute_data_route`
/// (`net/routing/hat/client/pubsub.rs`) calls `Resource::get_matches`
/// (`net/routing/dispatcher/resource.rs`) for every sample, which visits
/// every bus's node under `bus/`: per sample a cost that grows with the
/// fleet, in all a cost with its square (measured: half of `fleet
/// watch`'s CPU at 1,000 buses). A declared key expression
/// (`register_expr` there) gets the context, its matches computed once,
/// and its route cached; the session then also tells its own subscribers
/// apart by id rather than by matching the key against each of them.
/// The declarations are made by a task of the caller's runtime (not in
/// Zenoh's callback) and live as long as the subscriber's callback does.
struct KeyDeclarer {
    asked: std::sync::Mutex<std::collections::HashSet<String>>,
    tx: tokio::sync::mpsc::UnboundedSender<String>,
}

impl KeyDeclarer {
    fn new(s: &zenoh::Session) -> KeyDeclarer {
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel::<String>();
        let s = s.clone();
        tokio::spawn(async move {
            let mut held = Vec::new();
            while let Some(key) = rx.recv().await {
                match s.declare_keyexpr(key).await {
                    Ok(k) => held.push(k),
                    Err(e) => tracing::debug!(error = %e, "cannot declare a bus's key expression"),
                }
            }
        });
        KeyDeclarer {
            asked: std::sync::Mutex::new(std::collections::HashSet::new()),
            tx,
        }
    }

    /// A sample on `key` arrived.
    fn heard(&self, key: &str) {
        let Ok(mut asked) = self.asked.lock() else { return };
        if asked.len() < MAX_DECLARED_KEYS && !asked.contains(key) {
            asked.insert(key.to_owned());
            let _ = self.tx.send(key.to_owned());
        }
    }
}

/// Subscribe on `s` to every bus's setpoints through zenoh-ext's advanced
/// subscriber: the publishers' caches for late joiners
/// (`detect_late_publishers`) and recovery of missed samples by heartbeat,
/// each query given [`QUERY_TIMEOUT`]; each bus's key is declared on `s`
/// once heard ([`KeyDeclarer`]). Call it within a Tokio runtime.
/// `on_sample` gets each sample, recovered ones included.
pub async fn subscribe_setpoints(
    s: &zenoh::Session,
    on_sample: impl Fn(zenoh::sample::Sample) + Send + Sync + 'static,
) -> Result<zenoh_ext::AdvancedSubscriber<()>, FleetError> {
    use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};
    let key = crate::wire::Template::SETPOINT.all();
    let declarer = KeyDeclarer::new(s);
    s.declare_subscriber(&key)
        .history(HistoryConfig::default().detect_late_publishers())
        .recovery(RecoveryConfig::default().heartbeat())
        .query_timeout(QUERY_TIMEOUT)
        .callback(move |sample| {
            declarer.heard(sample.key_expr().as_str());
            on_sample(sample);
        })
        .await
        .map_err(FleetError::zenoh(format!("cannot subscribe to {key}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_go_where_the_mode_wants_them() {
        let c = config("client", None, &["tcp/127.0.0.1:1".into()]).unwrap();
        assert_eq!(c.get_json("connect/endpoints").unwrap(), r#"["tcp/127.0.0.1:1"]"#);
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        let r = config("router", None, &["tcp/127.0.0.1:2".into()]).unwrap();
        assert_eq!(r.get_json("listen/endpoints").unwrap(), r#"["tcp/127.0.0.1:2"]"#);
        let e = config("client", Some(Path::new("/nonexistent/z.json5")), &[]).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/z.json5"), "{e}");
    }
}
