//! `fleet watch` behind a real router: two bus daemons (the shipped
//! config, candump lines on their stdin) in client mode → `fleet router`
//! → `fleet watch --json`. Both buses appear with plausible values; a
//! watcher that starts late gets the publishers' cached history at once;
//! a daemon stopped is shown "stopped" and then gone, in that order, while
//! the other stays alive.

mod common;

use std::time::{Duration, Instant};

use common::SLOW;
use common::fleet::{Router, Watch, bus_daemon};
use hvac_setpoint::wire::Template;
use serde_json::Value;
use zenoh::Wait;

const A: &str = "bus-4201";
const B: &str = "bus-4202";

fn is(v: &Value, event: &str, vehicle: &str) -> bool {
    v["event"] == event && v["vehicle"] == vehicle
}

#[test]
fn two_buses_behind_a_router_appear_and_one_goes() {
    let router = Router::start(&[]);
    let mut a = bus_daemon(A, &router.endpoint, &[]);
    let mut b = bus_daemon(B, &router.endpoint, &[]);
    let mut w = Watch::start(&["--connect", &router.endpoint]);

    // Both buses, with setpoints from their frames: the ambient and the
    // cabin's 21.0 °C of the AMB frame.
    for v in [A, B] {
        let row = w.wait_for(&format!("{v} has a measured cabin"), SLOW, |x| {
            is(x, "setpoint", v) && x["t_cab_measured_c"].is_number()
        });
        println!("{v}: {row}");
        assert!(matches!(row["status"].as_str(), Some("ok" | "degraded")), "{row}");
        assert!(
            matches!(row["mode"].as_str(), Some("heating" | "cooling" | "passive")),
            "{row}"
        );
        let (heat, cool) = (
            row["heating_setpoint_c"].as_f64().unwrap(),
            row["cooling_setpoint_c"].as_f64().unwrap(),
        );
        assert!(
            (15.0..=30.0).contains(&heat) && heat <= cool && cool <= 30.0,
            "setpoints {heat} / {cool}"
        );
        let cab = row["t_cab_measured_c"].as_f64().unwrap();
        assert!(
            (cab - 21.0).abs() < 0.05,
            "measured cabin {cab} °C, the frames say 21.0"
        );
        assert!(row["p_tot_w"].as_f64().unwrap() > 0.0, "{row}");
        assert!(row["p_baseline_w"].as_f64().unwrap() > 0.0, "baseline power: {row}");
        let age = row["age_s"].as_f64().unwrap();
        assert!((0.0..2.0).contains(&age), "age {age} s of a live message");
        assert_eq!(row["gone"], false);
    }
    for v in [A, B] {
        w.wait_for(&format!("{v} alive"), SLOW, |x| x["vehicle"] == v && x["alive"] == true);
    }

    // A watcher that starts late: the cached messages of both buses at once
    // (history), far more than the one a second they publish live.
    std::thread::sleep(Duration::from_secs(3));
    let t0 = Instant::now();
    let mut late = Watch::start(&["--connect", &router.endpoint]);
    late.wait_for("a first line", SLOW, |_| true);
    let first = t0.elapsed();
    std::thread::sleep(Duration::from_millis(700));
    while let Ok(v) = late.lines.try_recv() {
        late.seen.push(v);
    }
    for v in [A, B] {
        let seqs: Vec<u64> = late
            .seen
            .iter()
            .filter(|x| is(x, "setpoint", v))
            .map(|x| x["seq"].as_u64().unwrap())
            .collect();
        println!(
            "late watcher: {} messages of {v} within {:?} of its first line ({first:?} after start)",
            seqs.len(),
            Duration::from_millis(700)
        );
        assert!(seqs.len() >= 4, "history of {v}: {seqs:?}");
        assert!(
            late.seen.iter().any(|x| x["vehicle"] == v && x["alive"] == true),
            "{v}'s token in the history"
        );
    }

    // B stops: its "stopped" message, then its token goes; A stays.
    let t_stop = Instant::now();
    b.terminate();
    let stopped = w.wait_for("B stopped", SLOW, |x| is(x, "setpoint", B) && x["status"] == "stopped");
    assert!(
        !w.seen.iter().any(|x| is(x, "gone", B)),
        "{B} went before its stopped message"
    );
    let gone = w.wait_for("B gone", SLOW, |x| is(x, "gone", B));
    println!("{B} stopped then gone {:?} after SIGTERM: {gone}", t_stop.elapsed());
    assert_eq!(gone["status"], "stopped", "{gone}");
    assert_eq!(gone["seq"], stopped["seq"]);
    assert_eq!(gone["alive"], false);
    // A goes on publishing, alive.
    let later = w.wait_for("A after B went", SLOW, |x| is(x, "setpoint", A));
    assert_eq!(
        (later["alive"].clone(), later["gone"].clone()),
        (Value::Bool(true), Value::Bool(false)),
        "{later}"
    );
    a.terminate();
}

/// A setpoint message of `vehicle` as the daemon writes it (the fields the
/// fleet reads), with `status` and `mode` as given.
fn message(vehicle: &str, seq: u64, status: &str, mode: &str) -> Vec<u8> {
    serde_json::json!({
        "schema": "hvac-setpoint/setpoint/1", "vehicle": vehicle, "seq": seq,
        "time_unix_s": common::unix_now(), "status": status, "mode": mode,
        "heating_setpoint_c": 20.0, "cooling_setpoint_c": 26.0, "t_cab_target_c": 20.0,
        "t_cab_measured_c": 21.0, "p_tot_w": 3000.0, "p_baseline_w": 4000.0,
    })
    .to_string()
    .into_bytes()
}

#[test]
fn control_characters_in_messages_do_not_reach_the_terminal() {
    use hvac_setpoint::fleet::row::Fleet;
    let mut f = Fleet::default();
    let evil = "\u{1b}[2J\u{1b}]0;PWNED\u{7}";
    let key = Template::SETPOINT.key(&format!("x{evil}"));
    f.on_setpoint(&key, &message("x", 1, evil, &format!("heat{evil}\r")), None)
        .unwrap();
    let table = f.render(common::unix_now());
    println!("{table}");
    let raw: Vec<char> = table.chars().filter(|c| c.is_control() && *c != '\n').collect();
    assert!(
        raw.is_empty(),
        "control characters reach the terminal: {raw:?} in {table:?}"
    );
    assert!(table.contains("PWNED"), "the text itself is shown, escaped: {table}");
    assert_eq!(table.lines().count(), 2, "one header, one bus: {table}");
}

#[test]
fn watch_waits_for_a_router_that_is_not_up_yet() {
    let port = common::free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut w = Watch::start(&["--connect", &ep]);
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        w.child.try_wait().unwrap().is_none(),
        "fleet watch gave up on a router that is not up yet: {:?}",
        w.child.try_wait()
    );
    let _router = Router::start_on(port, &[]);
    let s = common::fleet::client(&ep, None).unwrap();
    let t0 = Instant::now();
    let mut seq = 0;
    let key = Template::SETPOINT.key(A);
    loop {
        seq += 1;
        s.put(&key, message(A, seq, "ok", "heating")).wait().unwrap();
        if let Ok(v) = w.lines.recv_timeout(Duration::from_millis(300)) {
            println!("after the router came up ({:?}): {v}", t0.elapsed());
            assert!(is(&v, "setpoint", A), "{v}");
            break;
        }
        assert!(
            t0.elapsed() < SLOW,
            "fleet watch never connected to the router once it was up"
        );
    }
}

#[test]
fn two_daemons_with_the_same_vehicle_id_are_reported() {
    let router = Router::start(&[]);
    let _a1 = bus_daemon(A, &router.endpoint, &[]);
    let _a2 = bus_daemon(A, &router.endpoint, &[]);
    let mut w = Watch::start(&["--connect", &router.endpoint]);
    let row = w.wait_for("A published by two daemons", SLOW, |x| {
        is(x, "setpoint", A) && x["publishers"].as_u64() == Some(2)
    });
    println!("{row}");
}

#[test]
fn help_says_what_several_connect_endpoints_do() {
    for cmd in ["watch", "serve", "record"] {
        let out = std::process::Command::new(common::bin())
            .args(["fleet", cmd, "--help"])
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).replace('\n', " ");
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(
            text.contains("the first endpoint that answers"),
            "fleet {cmd} --help does not say which --connect is used: {text}"
        );
    }
}

#[test]
fn a_restarted_daemon_is_one_publisher_and_two_at_once_are_two() {
    use hvac_setpoint::fleet::publishers::{FORGET_AFTER_S, Publishers};
    let mut p = Publishers::default();
    // One daemon, then its restart (a new source, the old one silent).
    for t in 0..5 {
        assert_eq!(p.heard("b1", 1, f64::from(t)), 1);
    }
    for t in 6..10 {
        assert_eq!(p.heard("b1", 2, f64::from(t)), 1, "a restart at 6 s");
    }
    // A second daemon joins at 10 s (its first message could still be a
    // restart's); then both interleave.
    assert_eq!(p.heard("b1", 3, 10.0), 1);
    assert_eq!(p.heard("b1", 2, 10.5), 2);
    assert_eq!(p.heard("b1", 3, 11.0), 2);
    assert_eq!(p.heard("b2", 3, 11.0), 1, "another vehicle");
    // The second one stops: after FORGET_AFTER_S it no longer counts.
    assert_eq!(p.heard("b1", 2, 12.0 + FORGET_AFTER_S), 1);
}

#[test]
fn sighup_stops_watch_and_the_router_cleanly() {
    let mut router = Router::start(&[]);
    let mut w = Watch::start(&["--connect", &router.endpoint]);
    std::thread::sleep(Duration::from_secs(1));
    for (name, child) in [("fleet watch", &mut w.child), ("fleet router", &mut router.child)] {
        assert!(
            std::process::Command::new("kill")
                .args(["-HUP", &child.id().to_string()])
                .status()
                .unwrap()
                .success()
        );
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            assert!(t0.elapsed() < SLOW, "{name} still running after SIGHUP");
            std::thread::sleep(Duration::from_millis(50));
        };
        println!("{name} after SIGHUP: {status} in {:?}", t0.elapsed());
        assert!(status.success(), "{name} exit status {status} on SIGHUP");
    }
}

/// Late watchers, one after another, each get every bus's history: the
/// row's message count (every sample heard, history and live, in any
/// order) reaches the cache's within 1.5 s, far more than the one a
/// second published live. Four rounds, so that a live sample reaching a
/// new watcher while its history query is still out (the moment at which
/// zenoh-ext 1.10.2 delivered the live sample and then dropped the older
/// history as duplicates; the fix is in `vendor/zenoh-ext`) is likely.
/// Before the fix: 1 of 6 runs failed on a quiet host (16 of a bus's 22
/// messages heard), 1 of 5 beside two CPU hogs; after it, 14 of 14 beside
/// the same hogs passed.
#[test]
fn late_watchers_get_the_history_of_every_bus() {
    let router = Router::start(&[]);
    let _a = bus_daemon(A, &router.endpoint, &[]);
    let _b = bus_daemon(B, &router.endpoint, &[]);
    let mut w = Watch::start(&["--connect", &router.endpoint]);
    let count = |x: &Value| x["messages"].as_u64().unwrap_or(0);
    for v in [A, B] {
        w.wait_for(&format!("{v} past 20 messages"), SLOW, |x| {
            is(x, "setpoint", v) && count(x) >= 20
        });
    }
    for round in 0..4 {
        let mut before = [0; 2];
        for (i, v) in [A, B].into_iter().enumerate() {
            before[i] = count(&w.wait_for(&format!("{v} live"), SLOW, |x| is(x, "setpoint", v)));
        }
        let mut late = Watch::start(&["--connect", &router.endpoint]);
        late.wait_for("a first line", SLOW, |_| true);
        std::thread::sleep(Duration::from_millis(1500));
        while let Ok(v) = late.lines.try_recv() {
            late.seen.push(v);
        }
        for (v, before) in [A, B].into_iter().zip(before) {
            let heard = late
                .seen
                .iter()
                .filter(|x| is(x, "setpoint", v))
                .map(count)
                .max()
                .unwrap_or(0);
            println!("round {round}: the late watcher heard {heard} messages of {v}, the first {before}");
            assert!(
                heard >= before,
                "round {round}: {v}: {heard} messages heard, {before} published before"
            );
        }
    }
}
