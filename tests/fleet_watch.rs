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
use serde_json::Value;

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
