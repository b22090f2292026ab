//! The fleet under a city's load, small enough for the suite: `fleet
//! load` (200 simulated buses at 1 Hz for 40 s, each on its own Zenoh
//! session) → `fleet router` on loopback → `fleet watch --json`, `fleet
//! record` into an influxd of its own and `fleet serve` with one client
//! of its event stream. Needs `--features fleet-tests` (influxd:
//! `tests/fleet/setup.sh`).
//! What the load says each bus sent is compared with what arrived, bus by
//! bus and sequence number by sequence number: a single sample lost, at
//! the watcher, in InfluxDB or at the event stream, fails the test. The full figure (1,000
//! buses for 10 min, a router restart) is `benches/fleet_load.rs`.
//! `HVAC_LOAD_BUSES` and `HVAC_LOAD_SECONDS` change the size.
//! The reconnect storm, small: the same 200 buses with the router killed
//! 10 s into the run and started again 3 s later: every bus alive again
//! and its row complete again (the samples of the outage fetched from the
//! publishers' caches) within 60 s of the router's return (the moment it
//! is started again: it listens, and the buses' sessions come back,
//! before it logs that it is ready), nothing lost at the watcher or in
//! InfluxDB. The two tests take turns (a lock): on
//! 2 cores, two fleets at once would measure each other.

mod common;

use std::time::Duration;

use common::load::{Spec, run};

/// One fleet at a time.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

#[test]
fn two_hundred_buses_for_a_while_lose_no_sample() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let spec = Spec {
        buses: env_or("HVAC_LOAD_BUSES", 200),
        rate_hz: 1.0,
        seconds: env_or("HVAC_LOAD_SECONDS", 40.0),
        record: true,
        serve: true,
        restart: None,
        router_config: None,
        zenohd: None,
        sessions: None,
        settle: Duration::from_secs(30),
    };
    let o = run(&spec);
    o.print(&spec);
    let r = &o.report;
    assert_eq!(r["buses"], spec.buses, "{r}");
    assert_eq!(r["failed"], 0, "puts refused: {r}");
    assert_eq!(
        r["sessions_opened"], spec.buses,
        "one session per bus: {}",
        r["session_limit"]
    );
    let per_bus = spec.rate_hz * spec.seconds;
    for b in r["per_bus"].as_array().unwrap() {
        let n = b["sent"].as_f64().unwrap();
        assert!(
            (n - per_bus - 1.0).abs() <= 1.0,
            "{b}: about {per_bus} messages and the stopped one"
        );
    }
    assert!(
        o.lost_at_watch.is_empty() && o.short_at_watch.is_empty(),
        "lost at the watcher (seqs not shown): {:?}; rows short (sent, messages, missed): {:?}",
        o.lost_at_watch.iter().take(5).collect::<Vec<_>>(),
        o.short_at_watch.iter().take(5).collect::<Vec<_>>()
    );
    assert_eq!(
        o.seen.latency_ms.len() as u64,
        r["sent"].as_u64().unwrap(),
        "one line per message"
    );
    let served = o.served.as_ref().expect("the page server's stream");
    assert!(
        served.lost.is_empty() && served.short.is_empty() && served.seen.dropped == 0,
        "lost at fleet serve's event stream: {:?}; rows short (sent, messages, missed): {:?}; updates it skipped: {}",
        served.lost.iter().take(5).collect::<Vec<_>>(),
        served.short.iter().take(5).collect::<Vec<_>>(),
        served.seen.dropped
    );
    let t = o.tally.as_ref().expect("the recorder's tally");
    {
        assert!(
            o.lost_at_store.is_empty(),
            "lost in InfluxDB: {:?}",
            o.lost_at_store.iter().take(5).collect::<Vec<_>>()
        );
        for k in ["dropped", "rejected", "missed", "unflushed", "bad"] {
            assert_eq!(t[k], 0, "{k}: {t}");
        }
        assert_eq!(t["written"], r["sent"], "{t}");
    }
}

#[test]
fn after_a_router_restart_every_bus_is_back_with_its_history_within_a_minute() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let spec = Spec {
        buses: env_or("HVAC_LOAD_BUSES", 200),
        rate_hz: 1.0,
        seconds: env_or("HVAC_LOAD_SECONDS", 40.0),
        record: true,
        serve: false,
        restart: Some((Duration::from_secs(10), Duration::from_secs(3))),
        router_config: None,
        zenohd: None,
        sessions: None,
        settle: Duration::from_secs(60),
    };
    let o = run(&spec);
    o.print(&spec);
    let r = &o.report;
    assert_eq!(r["buses"], spec.buses, "{r}");
    let alive = o.back_alive_s.unwrap_or_else(|| {
        panic!(
            "not every bus's token seen appearing again after the restart: {} buses, the first {:?}",
            o.not_back_alive.len(),
            o.not_back_alive.iter().take(5).collect::<Vec<_>>()
        )
    });
    let complete = o
        .back_complete_s
        .expect("every bus's row complete again after the restart");
    assert!(
        alive <= 60.0,
        "the last bus alive again {alive:.1} s after the router's return"
    );
    assert!(
        complete <= 60.0,
        "the last bus's history recovered {complete:.1} s after the router's return"
    );
    assert!(
        o.lost_at_watch.is_empty() && o.short_at_watch.is_empty(),
        "lost at the watcher (seqs not shown): {:?}; rows short (sent, messages, missed): {:?}",
        o.lost_at_watch.iter().take(5).collect::<Vec<_>>(),
        o.short_at_watch.iter().take(5).collect::<Vec<_>>()
    );
    assert!(
        o.lost_at_store.is_empty(),
        "lost in InfluxDB: {:?}",
        o.lost_at_store.iter().take(5).collect::<Vec<_>>()
    );
    let t = o.tally.as_ref().expect("the recorder's tally");
    for k in ["dropped", "rejected", "missed", "unflushed", "bad"] {
        assert_eq!(t[k], 0, "{k}: {t}");
    }
}
