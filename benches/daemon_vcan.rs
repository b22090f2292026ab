//! The daemon on a real SocketCAN vcan interface (issue 6): latency and
//! throughput of the CAN input path, with the real daemon binary and a
//! real Zenoh session. Needs vcan0, so it runs where the CAN tests run:
//! `CAN_BENCH_TARGETS=daemon_vcan bash tests/vm/can-tests.sh` (the test
//! VM when this kernel has no CAN; `tests/run.sh` runs it so), or `cargo
//! bench --features vcan-tests --bench daemon_vcan` on a host with vcan0.
//!
//! 1. Latency: AMB frames, each moving the ambient temperature by one
//!    signal step (0.03125 K), written to vcan0 every 20 ms; the time from
//!    the write to the setpoint carrying that ambient at a Zenoh subscriber
//!    (on-change publishing). Prints p50/p99/max. In the VM the CPU is
//!    emulated (about 10× slower than the host): a figure for information.
//! 2. Throughput: the service day's frames, cycled, at
//!    `HVAC_BENCH_RATE_HZ` frames/s (default 8,000; a multiple of 100) for
//!    `HVAC_BENCH_SECONDS` (default 60) into the shipped config's CAN path.
//!    The suite (`tests/run.sh`) runs a short version, 2,000 frames/s for
//!    20 s: under the VM's emulated CPU 8,000 frames/s takes 70–100 % of
//!    one core, so whether it holds depends on the machine, which is a
//!    figure to measure here, not a property to assert in the suite.
//!    Every frame the kernel delivered must be counted by the daemon: the
//!    frames written (the kernel accepted them) minus those the kernel's
//!    input backlog dropped (/proc/net/softnet_stat) must equal the
//!    daemon's `frames`, and its socket must have dropped none
//!    (`can_kernel_drops`, read by the daemon with SO_MEMINFO). Prints the
//!    rate reached, the daemon's CPU share and peak RSS. Exits non-zero if
//!    a frame was lost.

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use common::bench::LatencyProbe;
use common::vcan::{Bus, Dbc, backlog_drops, iface};
use common::{Daemon, bench, counter, edit, quantile, shipped_config};
use hvac_setpoint::can::{LogFrame, RawFrame, candump};

const VEHICLE: &str = "vcan-bench-bus";
const LATENCY_SAMPLES: usize = 500;

fn iface_stat(name: &str) -> u64 {
    std::fs::read_to_string(format!("/sys/class/net/{}/statistics/{name}", iface()))
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0)
}

fn latency() {
    let dbc = Dbc::load();
    let edits = [
        edit("can.interface", iface()),
        edit("output.on_change_k", 1e-6),
        edit("output.rate_limit_k_per_min", 1e6),
        edit("inputs.ambient.tau_s", 0.0),
    ];
    let mut d = Daemon::spawn(
        "vcan-latency",
        VEHICLE,
        |_, port| shipped_config(VEHICLE, port, &edits),
        |_, _| {},
    );
    let s = d.session();
    // Sent time by ambient value (the decoded values are exact multiples
    // of the signal's step, so they round-trip).
    let probe = LatencyProbe::default();
    let _sub = probe.subscribe(&s, &d.key("hvac/setpoint"));
    let mut bus = Bus::open();
    let put = |bus: &mut Bus, v: f64| {
        let frame = dbc.frame("AMB", &[("AmbientAirTemp", v)]);
        probe.sent(v);
        bus.send(&frame);
    };
    // A triangle wave around −5 °C in steps of one bit: consecutive values
    // always differ, and stay within the plausibility limit (5 K/s).
    let wave = |i: usize| {
        let k = i % 32;
        -5.0 + 0.03125 * (if k < 16 { k } else { 32 - k }) as f64
    };
    // Warm up until the daemon answers.
    let t0 = Instant::now();
    let mut i = 0;
    while probe.answered() == 0 {
        put(&mut bus, wave(i));
        i += 1;
        std::thread::sleep(Duration::from_millis(100));
        d.assert_running();
        assert!(t0.elapsed() < common::SLOW, "the daemon does not answer\n{}", d.log());
    }
    std::thread::sleep(Duration::from_millis(200));
    probe.reset();
    for j in 0..LATENCY_SAMPLES {
        put(&mut bus, wave(i + j));
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    d.assert_running();
    let l = probe.sorted_ms();
    assert!(
        l.len() * 10 >= LATENCY_SAMPLES * 9,
        "only {} of {LATENCY_SAMPLES} samples answered\n{}",
        l.len(),
        d.log()
    );
    println!(
        "daemon_vcan latency, CAN frame on {} → Zenoh setpoint (on-change), {} of {LATENCY_SAMPLES} samples answered: \
         p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        iface(),
        l.len(),
        quantile(&l, 0.5),
        quantile(&l, 0.99),
        quantile(&l, 1.0)
    );
}

fn throughput(seconds: u64, rate_hz: u64) -> bool {
    let log = std::fs::read_to_string(format!("{}/data/service-day.log", common::ROOT)).unwrap();
    let frames: Vec<RawFrame> = log
        .lines()
        .filter_map(|l| candump::parse_line(l, 0).ok().flatten())
        .filter_map(|r| match r.frame {
            LogFrame::Can(f) => Some(f),
            _ => None,
        })
        .collect();
    let edits = [edit("can.interface", iface())];
    let mut d = Daemon::spawn(
        "vcan-throughput",
        VEHICLE,
        |_, port| shipped_config(VEHICLE, port, &edits),
        |_, _| {},
    );
    let s = d.session();
    d.wait_status(&s, "the CAN socket open", common::SLOW, |st| {
        counter(st, "can_reconnects") >= 1
    });
    let pid = d.child.id();
    let mut bus = Bus::open();
    let (drops0, rx0) = (backlog_drops(), iface_stat("rx_packets"));
    let cpu0 = bench::cpu_s(pid);
    let t0 = Instant::now();
    let total = rate_hz * seconds;
    // rate/100 frames every 10 ms.
    while bus.written < total {
        let due = Duration::from_micros(bus.written * 1_000_000 / rate_hz);
        if let Some(w) = due.checked_sub(t0.elapsed()) {
            std::thread::sleep(w);
        }
        for _ in 0..rate_hz / 100 {
            let fr = frames[(bus.written as usize) % frames.len()];
            bus.send(&fr);
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let written = bus.written;
    let backlog = backlog_drops() - drops0;
    let delivered = written - backlog;
    // Let the daemon drain its socket: until every frame is accounted
    // for, or its counts stand still for 3 s.
    let mut st = d.status(&s);
    let mut last = (0, Instant::now());
    loop {
        let n = counter(&st, "frames") + counter(&st, "can_kernel_drops");
        if n >= delivered || last.1.elapsed() > Duration::from_secs(3) {
            break;
        }
        if n != last.0 {
            last = (n, Instant::now());
        }
        std::thread::sleep(Duration::from_millis(100));
        st = d.status(&s);
    }
    let cpu = bench::cpu_s(pid) - cpu0;
    let (counted, socket_drops) = (counter(&st, "frames"), counter(&st, "can_kernel_drops"));
    println!(
        "daemon_vcan throughput on {}: {written} frames written in {wall:.1} s ({:.0} frames/s; {} looped back by vcan), \
         {backlog} dropped by the kernel's input backlog, {delivered} delivered; the daemon counted {counted} \
         (decoded {}), its socket dropped {socket_drops}, lost {}; daemon CPU {:.1} % of one core, peak RSS {:.1} MB",
        iface(),
        written as f64 / wall,
        iface_stat("rx_packets") - rx0,
        counter(&st, "frames_decoded"),
        delivered as i64 - counted as i64,
        100.0 * cpu / wall,
        bench::peak_rss_mb(pid)
    );
    d.assert_running();
    counted == delivered && socket_drops == 0
}

fn main() {
    // `cargo bench` passes --bench, the test runner other flags: ignored.
    let seconds: u64 = std::env::var("HVAC_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let rate_hz: u64 = std::env::var("HVAC_BENCH_RATE_HZ")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(8000);
    if rate_hz < 100 || !rate_hz.is_multiple_of(100) {
        eprintln!("daemon_vcan: HVAC_BENCH_RATE_HZ={rate_hz}: give a multiple of 100 frames/s");
        std::process::exit(2);
    }
    latency();
    if !throughput(seconds, rate_hz) {
        eprintln!("daemon_vcan: FAILED: frames the kernel delivered were lost");
        std::process::exit(1);
    }
}
