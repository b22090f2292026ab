//! Latency of the daemon (issue 6): from an input sample entering the
//! daemon to the corresponding setpoint sample at a Zenoh subscriber, with
//! on-change publishing. Starts the real daemon binary with a Zenoh ambient
//! input on loopback, sends ambient samples that each move the setpoint,
//! and times each until the setpoint carrying that ambient value arrives.
//! Run with `cargo bench --bench daemon_latency`; prints p50/p99/max.

#[path = "../tests/common/mod.rs"]
mod common;

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{Daemon, edit, quantile, shipped_config};
use zenoh::Wait;

const VEHICLE: &str = "latency-bench-bus";
const SAMPLES: usize = 2000;

fn main() {
    // `cargo bench` passes --bench; ignore arguments. The shipped config,
    // with the ambient from Zenoh, unfiltered, every change published at
    // once, no rate limit; no CAN.
    let edits = [
        edit("can.enabled", false),
        edit("output.on_change_k", 1e-6),
        edit("output.rate_limit_k_per_min", 1e6),
        edit("inputs.ambient.source", "zenoh"),
        edit("-inputs.ambient.message", ""),
        edit("-inputs.ambient.signal", ""),
        edit("+inputs.ambient.key", "bus/{vehicle}/in/ambient"),
        edit("inputs.ambient.tau_s", 0.0),
    ];
    let mut d = Daemon::spawn(
        "latency",
        VEHICLE,
        |_, port| shipped_config(VEHICLE, port, &edits),
        |_, cmd| {
            cmd.env("RUST_LOG", "warn");
        },
    );
    let session = d.session();
    // Sent time by ambient value (exact decimal strings round-trip).
    let sent: Arc<Mutex<HashMap<u64, Instant>>> = Arc::default();
    let lat: Arc<Mutex<Vec<f64>>> = Arc::default();
    let (s2, l2) = (sent.clone(), lat.clone());
    let _sub = session
        .declare_subscriber(d.key("hvac/setpoint"))
        .callback(move |sample| {
            let now = Instant::now();
            let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            if let Some(a) = v["inputs"]["t_amb_c"]["value"].as_f64()
                && let Some(t) = s2.lock().unwrap().remove(&a.to_bits())
            {
                l2.lock().unwrap().push((now - t).as_secs_f64() * 1e3);
            }
        })
        .wait()
        .unwrap();
    // Warm up until the daemon answers, then the measured samples: each a
    // new ambient value 0.05 K from the last (within the plausibility
    // limit), 20 ms apart.
    let put = |v: f64| {
        sent.lock().unwrap().insert(v.to_bits(), Instant::now());
        session
            .put(d.key("in/ambient"), format!("{v}"))
            .express(true)
            .wait()
            .unwrap();
    };
    let t0 = Instant::now();
    while lat.lock().unwrap().is_empty() {
        put(-5.0 - (t0.elapsed().as_millis() % 2) as f64 * 0.05);
        std::thread::sleep(Duration::from_millis(50));
        assert!(t0.elapsed() < Duration::from_secs(15), "the daemon does not answer");
    }
    lat.lock().unwrap().clear();
    sent.lock().unwrap().clear();
    for i in 0..SAMPLES {
        // A triangle wave, so consecutive values always differ by 0.05 K.
        let k = i % 40;
        put(-5.0 + 0.05 * (if k < 20 { k } else { 40 - k }) as f64);
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    d.assert_running();
    drop(d);
    let mut l = lat.lock().unwrap().clone();
    l.sort_by(f64::total_cmp);
    let q = |p: f64| quantile(&l, p);
    println!(
        "daemon latency, Zenoh input → Zenoh setpoint (on-change), {} of {SAMPLES} samples answered: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        l.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
