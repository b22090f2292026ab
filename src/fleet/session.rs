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

/// Subscribe on `s` to every bus's setpoints through zenoh-ext's advanced
/// subscriber: the publishers' caches for late joiners
/// (`detect_late_publishers`) and recovery of missed samples by heartbeat,
/// each query given [`QUERY_TIMEOUT`].
/// `on_sample` gets each sample, recovered ones included.
pub async fn subscribe_setpoints(
    s: &zenoh::Session,
    on_sample: impl Fn(zenoh::sample::Sample) + Send + Sync + 'static,
) -> Result<zenoh_ext::AdvancedSubscriber<()>, FleetError> {
    use zenoh_ext::{AdvancedSubscriberBuilderExt, HistoryConfig, RecoveryConfig};
    let key = crate::wire::Template::SETPOINT.all();
    s.declare_subscriber(&key)
        .history(HistoryConfig::default().detect_late_publishers())
        .recovery(RecoveryConfig::default().heartbeat())
        .query_timeout(QUERY_TIMEOUT)
        .callback(on_sample)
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
