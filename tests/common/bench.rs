//! Measuring the daemon process from outside, for the benches
//! (`benches/daemon_*.rs`): its CPU time and peak memory from /proc, and a
//! latency probe that times input samples to the setpoints carrying them.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use zenoh::Wait;

/// CPU seconds (user + system) the process has used.
pub fn cpu_s(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
    let after = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields 14 and 15 (utime, stime) are 11 and 12 after the state field;
    // in clock ticks (USER_HZ, 100 on Linux).
    let ticks: f64 = f[11].parse::<f64>().unwrap() + f[12].parse::<f64>().unwrap();
    ticks / 100.0
}

/// Peak resident set size (VmHWM) of the process, MB.
pub fn peak_rss_mb(pid: u32) -> f64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let kb: u64 = status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    kb as f64 / 1024.0
}

/// Times ambient samples to the first published setpoint whose
/// `inputs.t_amb_c.value` is that sample (values must be unique among
/// those in flight and round-trip exactly).
#[derive(Clone, Default)]
pub struct LatencyProbe {
    sent: Arc<Mutex<HashMap<u64, Instant>>>,
    lat_ms: Arc<Mutex<Vec<f64>>>,
}

impl LatencyProbe {
    /// Subscribe to the setpoints on `key`; keep the subscriber alive.
    pub fn subscribe(&self, s: &zenoh::Session, key: &str) -> zenoh::pubsub::Subscriber<()> {
        let probe = self.clone();
        s.declare_subscriber(key)
            .callback(move |sample| {
                let now = Instant::now();
                let v: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
                if let Some(a) = v["inputs"]["t_amb_c"]["value"].as_f64()
                    && let Some(t) = probe.sent.lock().unwrap().remove(&a.to_bits())
                {
                    probe.lat_ms.lock().unwrap().push((now - t).as_secs_f64() * 1e3);
                }
            })
            .wait()
            .unwrap()
    }

    /// Mark the moment the sample with this ambient value is sent.
    pub fn sent(&self, t_amb_c: f64) {
        self.sent.lock().unwrap().insert(t_amb_c.to_bits(), Instant::now());
    }

    /// How many samples were answered so far.
    pub fn answered(&self) -> usize {
        self.lat_ms.lock().unwrap().len()
    }

    /// Forget everything (after a warm-up).
    pub fn reset(&self) {
        self.sent.lock().unwrap().clear();
        self.lat_ms.lock().unwrap().clear();
    }

    /// The latencies so far, ms, sorted.
    pub fn sorted_ms(&self) -> Vec<f64> {
        let mut l = self.lat_ms.lock().unwrap().clone();
        l.sort_by(f64::total_cmp);
        l
    }
}
