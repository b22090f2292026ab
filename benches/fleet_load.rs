//! A city's fleet through one router, measured (not a timed test): `fleet
//! load` (1,000 buses at 1 Hz for 10 min, each on its own Zenoh session)
//! → one `fleet router` on loopback → `fleet watch --json` and, with
//! `HVAC_LOAD_RECORD=1`, `fleet record` into an influxd of its own
//! (`tests/fleet/setup.sh` installs it), and with `HVAC_LOAD_SERVE=1`
//! `fleet serve` with one client of its event stream. It prints the
//! samples lost at the watcher, in InfluxDB and at the event stream (per
//! bus and sequence number), the latency
//! from each sample's source timestamp to its watch line (p50, p99, max),
//! the CPU and peak memory of the router, the watcher, the recorder (and
//! its InfluxDB batches) and the load itself, and the machine's load
//! average; with `HVAC_LOAD_RESTART_AT_S` the router is killed that far
//! into the run and started again `HVAC_LOAD_DOWN_S` later (default 5 s),
//! and it prints how long until every bus was alive again and every
//! bus's row complete again (the missed samples recovered from the
//! publishers' caches). It exits non-zero if a sample was lost. With
//! `HVAC_LOAD_ZENOHD=PATH` Eclipse Zenoh's own router (`cargo install
//! zenohd`) takes the place of `fleet router`, with the same
//! configuration.
//!
//! Run with `cargo bench --bench fleet_load`; `HVAC_LOAD_BUSES`,
//! `HVAC_LOAD_RATE_HZ`, `HVAC_LOAD_SECONDS`, `HVAC_LOAD_SESSIONS` change
//! the run. The router runs with `HVAC_LOAD_ROUTER_CONFIG` (a JSON5 file),
//! by default the shipped `config/fleet/router.json5`'s session and
//! accept limits and its queues' wait before a drop, without its
//! credentials and access control (the
//! simulated buses have no users of their own), `max_sessions` raised to
//! the buses and 16 more where the shipped depot router's is lower.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::Duration;

use common::load::{Spec, run};

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// The shipped router configuration's `transport/unicast` limits and
/// its wait before a drop, on their own (see the module's comment), its `max_sessions` raised to
/// the buses and the back end's clients where they need more (the shipped
/// file is a depot router's).
fn limits_only(buses: usize) -> String {
    let text = std::fs::read_to_string(format!("{}/config/fleet/router.json5", common::ROOT)).unwrap();
    let c = zenoh::Config::from_json5(&text).expect("the shipped router config loads");
    let get = |k: &str| c.get_json(k).unwrap();
    let path = std::env::temp_dir().join(format!("hvac-fleet-load-router-{}.json5", std::process::id()));
    std::fs::write(
        &path,
        format!(
            "{{ mode: \"router\", scouting: {{ multicast: {{ enabled: false }} }}, transport: {{ unicast: {{ \
             max_sessions: {}, accept_pending: {}, accept_timeout: {}, max_links: {} }}, \
             link: {{ tx: {{ queue: {{ congestion_control: {{ drop: {{ wait_before_drop: {} }} }} }} }} }} }} }}",
            get("transport/unicast/max_sessions")
                .parse::<usize>()
                .unwrap()
                .max(buses + 16),
            get("transport/unicast/accept_pending"),
            get("transport/unicast/accept_timeout"),
            get("transport/unicast/max_links"),
            get("transport/link/tx/queue/congestion_control/drop/wait_before_drop"),
        ),
    )
    .unwrap();
    path.display().to_string()
}

fn main() {
    // `cargo bench` passes --bench; nothing else is taken.
    let restart_at: f64 = env_or("HVAC_LOAD_RESTART_AT_S", 0.0);
    let buses = env_or("HVAC_LOAD_BUSES", 1000);
    let spec = Spec {
        buses,
        rate_hz: env_or("HVAC_LOAD_RATE_HZ", 1.0),
        seconds: env_or("HVAC_LOAD_SECONDS", 600.0),
        record: env_or("HVAC_LOAD_RECORD", 0) == 1,
        serve: env_or("HVAC_LOAD_SERVE", 0) == 1,
        restart: (restart_at > 0.0).then(|| {
            (
                Duration::from_secs_f64(restart_at),
                Duration::from_secs_f64(env_or("HVAC_LOAD_DOWN_S", 5.0)),
            )
        }),
        router_config: Some(std::env::var("HVAC_LOAD_ROUTER_CONFIG").unwrap_or_else(|_| limits_only(buses))),
        zenohd: std::env::var("HVAC_LOAD_ZENOHD").ok(),
        sessions: std::env::var("HVAC_LOAD_SESSIONS").ok().and_then(|s| s.parse().ok()),
        settle: Duration::from_secs(env_or("HVAC_LOAD_SETTLE_S", 120)),
    };
    println!("{spec:?}; load average at the start: {}", common::load::load_avg());
    let o = run(&spec);
    o.print(&spec);
    let lost = !o.lost_at_watch.is_empty()
        || !o.short_at_watch.is_empty()
        || !o.lost_at_store.is_empty()
        || o.served
            .as_ref()
            .is_some_and(|s| !s.lost.is_empty() || !s.short.is_empty());
    if lost {
        eprintln!("samples were lost");
        std::process::exit(1);
    }
}
