//! Passenger counts read by their type (issue 12), on the host, through
//! the real binary:
//!
//! - `replay_reads_each_passenger_count_type`: a candump log written here
//!   byte by byte (PGN 64960: byte 1 SPN 3043 the type, byte 2 SPN 3047 the
//!   count; not through the project's encoder) with counts of every type:
//!   absolute (0), boarding (1), exiting (2), an unknown type (7), type
//!   "not available" (0xFF), a boarding whose count is "not available", and
//!   exitings beyond the passengers on board. `hvac-setpoint replay --json`
//!   must give the table, at every message, the occupancy those counts
//!   mean: absolute counts as they are, boardings − exitings integrated
//!   between them, clamped at 0, unknown types ignored; and report the
//!   drift at each absolute count. On the code before issue 12 (which read
//!   byte 2 whatever byte 1 said) it fails at the first boarding: 3
//!   passengers instead of 43 (run with `HVAC_SETPOINT_BIN=` the old
//!   build). The config is the shipped one without the sections issue 12
//!   added, so the old build reads it too and the new one takes their
//!   defaults.
//! - `zenoh_door_counters_go_through_the_same_integration`: the daemon
//!   with Zenoh inputs, an absolute count on the passengers key and an
//!   automatic passenger counter's per-door `{"in": n, "out": m}` on
//!   `bus/{vehicle}/apc/door/N` as increments: the published passengers
//!   follow (clamped at 0, re-anchored with the drift reported), bad door
//!   samples are counted; `zenoh_door_counter_totals_are_differenced`: the
//!   same as running totals, with a counter that restarts.

mod common;

use std::process::Command;
use std::time::{Duration, Instant};

use common::{Daemon, Edit, SLOW, TempDir, bin, counter, edit, shipped_config, zenoh_inputs};
use serde_json::Value;
use zenoh::Wait;

/// The log's clock at its start (s).
const T0: f64 = 1_700_000_000.0;

/// A candump -L line for an extended frame at log second `t`.
fn line(t: f64, id: u32, data: [u8; 8]) -> String {
    let hex: String = data.iter().map(|b| format!("{b:02X}")).collect();
    format!("({:.6}) vcan0 {id:08X}#{hex}\n", T0 + t)
}

/// AMB (PGN 65269, id 0x18FEF517) with the ambient temperature (SPN 171,
/// bytes 4–5, 0.03125 °C/bit, −273 °C) and everything else not available.
fn amb(t: f64, ambient_c: f64) -> String {
    let raw = ((ambient_c + 273.0) / 0.03125).round() as u16;
    let [lo, hi] = raw.to_le_bytes();
    line(t, 0x18FE_F517, [0xFF, 0xFF, 0xFF, lo, hi, 0xFF, 0xFF, 0xFF])
}

/// The passenger counter (PGN 64960, id 0x18FDC021): byte 1 the type,
/// byte 2 the count, the rest 0xFF.
fn pc(t: f64, kind: u8, count: u8) -> String {
    line(t, 0x18FD_C021, [kind, count, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF])
}

/// The shipped config without the sections of issue 12 (an older file),
/// and `more`.
fn older_config(vehicle: &str, port: u16, more: &[Edit]) -> String {
    let mut edits = vec![
        edit("-output.cm1", ""),
        edit("-passenger_count", ""),
        edit("-feedback", ""),
        edit("inputs.ambient.tau_s", 0.0),
        edit("output.rate_limit_k_per_min", 1e6),
    ];
    edits.extend(more.iter().cloned());
    shipped_config(vehicle, port, &edits)
}

#[test]
fn replay_reads_each_passenger_count_type() {
    // (log second, type, count, occupancy after it).
    let counts: [(f64, u8, u8, f64); 10] = [
        (0.5, 0, 40, 40.0),
        (10.5, 1, 3, 43.0),
        (20.5, 2, 10, 33.0),
        (30.5, 0, 31, 31.0), // the integration was 2 high
        (40.5, 7, 99, 31.0), // a type the daemon does not know
        (45.5, 0xFF, 50, 31.0),
        (50.5, 2, 40, 0.0),   // more exit than are on board: 0
        (60.5, 1, 0xFF, 0.0), // a boarding count "not available"
        (65.5, 1, 12, 12.0),
        (70.5, 0, 15, 15.0), // the integration was 3 low
    ];
    let mut log = String::new();
    let mut next = counts.iter().peekable();
    for k in 0..=80 {
        let t = f64::from(k);
        log.push_str(&amb(t, 5.0));
        while let Some(&&(tc, kind, n, _)) = next.peek() {
            if tc >= t + 1.0 {
                break;
            }
            log.push_str(&pc(tc, kind, n));
            next.next();
        }
    }
    let dir = TempDir::new("passenger-replay");
    let log_path = dir.0.join("counts.log");
    std::fs::write(&log_path, log).unwrap();
    let config = dir.0.join("daemon.toml");
    std::fs::write(&config, older_config("pc-replay", 7447, &[])).unwrap();
    let out = Command::new(bin())
        .arg("replay")
        .arg(&log_path)
        .args(["--json", "--config"])
        .arg(&config)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "replay failed: {stderr}");
    let msgs: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(msgs.len() >= 80, "{} messages", msgs.len());
    // At every message: the occupancy the counts up to its time mean.
    let occupancy = |t: f64| counts.iter().rev().find(|c| c.0 <= t + 1e-9).map(|c| c.3);
    let mut checked = 0;
    for m in &msgs {
        let t = m["time_unix_s"].as_f64().unwrap() - T0;
        let got = m["inputs"]["passengers"]["value"].as_f64();
        let Some(want) = occupancy(t) else { continue };
        assert_eq!(
            got,
            Some(want),
            "passengers at log {t:.1} s: {}",
            m["inputs"]["passengers"]
        );
        checked += 1;
    }
    assert!(checked >= 75, "{checked} messages checked");
    // What the message says about the count, just before and after the
    // absolute counts.
    let at = |t: f64| {
        msgs.iter()
            .rev()
            .find(|m| m["time_unix_s"].as_f64().unwrap() - T0 <= t)
            .unwrap_or_else(|| panic!("no message by log {t} s"))
    };
    let pc_at = |t: f64| &at(t)["passenger_count"];
    assert_eq!(pc_at(25.0)["basis"], "integrated");
    assert_eq!(pc_at(25.0)["boarded_since_absolute"], 3.0);
    assert_eq!(pc_at(25.0)["exited_since_absolute"], 10.0);
    assert_eq!(pc_at(35.0)["basis"], "absolute");
    assert_eq!(pc_at(35.0)["last_drift"], 2.0);
    assert_eq!(pc_at(55.0)["clamped_since_absolute"], 9.0);
    assert_eq!(pc_at(75.0)["last_drift"], -3.0);
    assert_eq!(pc_at(75.0)["drift_bound"], 0.0);
    let bound = pc_at(68.0)["drift_bound"].as_f64().unwrap();
    assert!((bound - 0.02 * 52.0).abs() < 1e-9, "drift bound {bound}");
    // The frames are accounted for.
    assert!(
        stderr.contains("passenger counts: 3 on board, 2 boarding, 2 exiting, 2 of unknown type (not used)"),
        "{stderr}"
    );
}

/// Wait for a setpoint whose passengers value is `want`.
fn wait_passengers(d: &Daemon, rx: &std::sync::mpsc::Receiver<Value>, want: f64, what: &str) -> Value {
    let t0 = Instant::now();
    let mut last = Value::Null;
    loop {
        let left = SLOW.checked_sub(t0.elapsed()).unwrap_or_else(|| {
            panic!(
                "{what}: no {want} passengers; last: {}\n{}",
                last["inputs"]["passengers"],
                d.log()
            )
        });
        let v = rx
            .recv_timeout(left)
            .unwrap_or_else(|_| panic!("{what}: no setpoint\n{}", d.log()));
        if v["inputs"]["passengers"]["value"].as_f64() == Some(want) {
            return v;
        }
        last = v;
    }
}

type Subscribed = (
    Daemon,
    zenoh::Session,
    zenoh::pubsub::Subscriber<()>,
    std::sync::mpsc::Receiver<Value>,
);

fn door_counter_daemon(tag: &str, more: &[Edit]) -> Subscribed {
    let mut edits = zenoh_inputs();
    edits.push(edit("output.rate_limit_k_per_min", 1e6));
    edits.extend(more.iter().cloned());
    let vehicle = format!("pc-{tag}");
    let mut d = Daemon::spawn(
        tag,
        &vehicle,
        |_, port| shipped_config(&vehicle, port, &edits),
        |_, _| {},
    );
    let s = d.session();
    let (tx, rx) = std::sync::mpsc::channel();
    let sub = s
        .declare_subscriber(d.key("hvac/setpoint"))
        .callback(move |sample| {
            let _ = tx.send(serde_json::from_slice::<Value>(&sample.payload().to_bytes()).unwrap());
        })
        .wait()
        .unwrap();
    // The session is connected (its query answered) and the subscription
    // has reached the daemon (a setpoint came): samples put now arrive.
    d.status(&s);
    rx.recv_timeout(SLOW)
        .unwrap_or_else(|_| panic!("no setpoint at the subscriber\n{}", d.log()));
    (d, s, sub, rx)
}

#[test]
fn zenoh_door_counters_go_through_the_same_integration() {
    // Increments: each sample counts one door cycle.
    let (mut d, s, _sub, rx) = door_counter_daemon("increments", &[]);
    let put = |k: &str, v: &str| s.put(d.key(k), v).wait().unwrap();
    let ambient = || put("in/ambient", "5.0");
    ambient();
    put("in/passengers", "20");
    wait_passengers(&d, &rx, 20.0, "absolute");
    put("apc/door/1", r#"{"in": 4, "out": 1}"#);
    put("apc/door/2", r#"{"in": 2}"#);
    ambient();
    let v = wait_passengers(&d, &rx, 25.0, "door increments");
    assert_eq!(v["passenger_count"]["basis"], "integrated");
    assert_eq!(v["passenger_count"]["boarded_since_absolute"], 6.0);
    put("apc/door/3", r#"{"out": 30}"#); // more than are on board
    ambient();
    let v = wait_passengers(&d, &rx, 0.0, "clamped at 0");
    assert_eq!(v["passenger_count"]["clamped_since_absolute"], 5.0);
    for bad in [r#"{"in": "x"}"#, "7", r#"{}"#] {
        put("apc/door/1", bad);
    }
    put("apc/door/front", r#"{"in": 1}"#);
    put("in/passengers", "12");
    ambient();
    let v = wait_passengers(&d, &rx, 12.0, "re-anchored");
    assert_eq!(v["passenger_count"]["last_drift"], -12.0);
    let st = d.wait_status(&s, "4 bad door samples counted", Duration::from_secs(10), |st| {
        counter(st, "zenoh_bad_payload") >= 4
    });
    assert_eq!(counter(&st, "zenoh_bad_payload"), 4, "{}", st["counters"]);
    assert_eq!(counter(&st, "passenger_counts_boarding"), 2);
    assert_eq!(counter(&st, "passenger_counts_exiting"), 2);
    assert_eq!(counter(&st, "passenger_counts_on_board"), 2);
    d.terminate();
}

#[test]
fn zenoh_door_counter_totals_are_differenced() {
    // Totals: running counts per door, differenced; a restart counts from 0.
    let (mut d, s, _sub, rx) = door_counter_daemon("totals", &[edit("passenger_count.door_counts", "totals")]);
    let put = |k: &str, v: &str| s.put(d.key(k), v).wait().unwrap();
    put("in/ambient", "5.0");
    put("in/passengers", "10");
    wait_passengers(&d, &rx, 10.0, "absolute");
    put("apc/door/1", r#"{"in": 1000, "out": 990}"#); // baselines
    put("apc/door/1", r#"{"in": 1007, "out": 992}"#);
    put("in/ambient", "5.0");
    wait_passengers(&d, &rx, 15.0, "door totals");
    put("apc/door/1", r#"{"in": 3, "out": 992}"#); // the in counter restarted
    put("in/ambient", "5.0");
    wait_passengers(&d, &rx, 18.0, "after a counter restart");
    let st = d.status(&s);
    assert_eq!(counter(&st, "passenger_door_counter_resets"), 1, "{}", st["counters"]);
    d.terminate();
}
