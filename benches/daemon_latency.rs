//! Latency of the daemon (issue 6): from an input sample entering the
//! daemon to the corresponding setpoint sample at a Zenoh subscriber, with
//! on-change publishing. Starts the real daemon binary with a Zenoh ambient
//! input on loopback, sends ambient samples that each move the setpoint,
//! and times each until the setpoint carrying that ambient value arrives.
//! Run with `cargo bench --bench daemon_latency`; prints p50/p99/max.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use common::bench::LatencyProbe;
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
    let probe = LatencyProbe::default();
    let _sub = probe.subscribe(&session, &d.key("hvac/setpoint"));
    // Warm up until the daemon answers, then the measured samples: each a
    // new ambient value 0.05 K from the last (within the plausibility
    // limit), 20 ms apart.
    let put = |v: f64| {
        probe.sent(v);
        session
            .put(d.key("in/ambient"), format!("{v}"))
            .express(true)
            .wait()
            .unwrap();
    };
    let t0 = Instant::now();
    while probe.answered() == 0 {
        // Below the measured wave's values (−5 … −4 °C): a measured sample
        // must never repeat the last warm-up value (no change, no publish).
        put(-5.1 - (t0.elapsed().as_millis() % 2) as f64 * 0.05);
        std::thread::sleep(Duration::from_millis(50));
        assert!(t0.elapsed() < Duration::from_secs(15), "the daemon does not answer");
    }
    probe.reset();
    for i in 0..SAMPLES {
        // A triangle wave, so consecutive values always differ by 0.05 K.
        let k = i % 40;
        put(-5.0 + 0.05 * (if k < 20 { k } else { 40 - k }) as f64);
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    d.assert_running();
    drop(d);
    let l = probe.sorted_ms();
    let q = |p: f64| quantile(&l, p);
    println!(
        "daemon latency, Zenoh input → Zenoh setpoint (on-change), {} of {SAMPLES} samples answered: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        l.len(),
        q(0.5),
        q(0.99),
        q(1.0)
    );
}
