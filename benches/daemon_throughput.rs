//! Throughput of the daemon's CAN decoding path (issue 6): 8,000 frames/s
//! for 60 s with no frame lost, the daemon's CPU ≤ 25 % of one core, RSS ≤
//! 50 MB. This host's kernel has no SocketCAN, so the frames enter through
//! the daemon's `interface = "-"` reader (candump -L lines on stdin: the
//! text parsing comes on top of the decoding, so this is a conservative
//! figure); the same decoding, conditioning and table path follows. The
//! vcan figure, in the test VM, comes from `benches/daemon_vcan.rs`.
//! Run with `cargo bench --bench daemon_throughput` (HVAC_BENCH_SECONDS
//! shortens it).

#[path = "../tests/common/mod.rs"]
mod common;

use std::io::Write;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{Daemon, ROOT, bench, counter, edit, shipped_config};
use hvac_setpoint::can::candump;

const VEHICLE: &str = "throughput-bench-bus";
const RATE_HZ: u64 = 8000;

fn main() {
    let seconds: u64 = std::env::var("HVAC_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    // The service day's frames, cycled, as candump -L lines.
    let log = std::fs::read_to_string(format!("{ROOT}/data/service-day.log")).unwrap();
    let frames: Vec<String> = log
        .lines()
        .filter_map(|l| candump::parse_line(l, 0).ok().flatten())
        .map(|r| {
            let mut out = Vec::new();
            candump::write_record(&mut out, r.timestamp, "vcan0", &r.frame).unwrap();
            String::from_utf8(out).unwrap()
        })
        .collect();
    assert!(!frames.is_empty());
    // The shipped config, its CAN input read from stdin.
    let edits = [edit("can.interface", "-")];
    let mut d = Daemon::spawn(
        "throughput",
        VEHICLE,
        |_, port| shipped_config(VEHICLE, port, &edits),
        |_, cmd| {
            cmd.env("RUST_LOG", "warn").stdin(Stdio::piped());
        },
    );
    let s = d.session();
    let pid = d.child.id();
    let mut stdin = d.child.stdin.take().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let cpu0 = bench::cpu_s(pid);
    let t0 = Instant::now();
    let total = RATE_HZ * seconds;
    let mut sent = 0u64;
    let mut buf = String::new();
    // 80 frames every 10 ms.
    while sent < total {
        let due = Duration::from_micros(sent * 1_000_000 / RATE_HZ);
        if let Some(w) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(w);
        }
        buf.clear();
        for _ in 0..(RATE_HZ / 100) {
            buf.push_str(&frames[(sent as usize) % frames.len()]);
            sent += 1;
        }
        stdin.write_all(buf.as_bytes()).unwrap();
    }
    stdin.flush().unwrap();
    let wall = t0.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(500));
    let cpu = bench::cpu_s(pid) - cpu0;
    let rss_mb = bench::peak_rss_mb(pid);
    // Ask the daemon how many frames it counted.
    let st = d.status(&s);
    let (counted, decoded) = (counter(&st, "frames"), counter(&st, "frames_decoded"));
    drop(stdin);
    d.assert_running();
    println!(
        "daemon throughput: {sent} frames in {wall:.1} s ({:.0} frames/s); counted {counted}, decoded {decoded}, lost {}; \
         CPU {:.1} % of one core; peak RSS {:.1} MB",
        sent as f64 / wall,
        sent - counted,
        100.0 * cpu / wall,
        rss_mb
    );
    assert_eq!(counted, sent, "frames lost");
}
