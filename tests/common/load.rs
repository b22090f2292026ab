//! A fleet under load, for `tests/fleet_load.rs` and
//! `benches/fleet_load.rs`: `fleet router` on a free loopback port (with a
//! router configuration of the caller's), `fleet watch --json` whose lines
//! a thread folds into per-bus tallies as they come, optionally `fleet
//! record` into an `influxd` of its own, and `fleet load` with its JSON
//! report; optionally the router killed and started again mid-run. What
//! arrived is compared with what the load says it sent, bus by bus and
//! sequence number by sequence number, and the processes' CPU and peak
//! memory are read from /proc.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::bench::{cpu_s, peak_rss_mb};
use super::fleet::Router;
use super::influx::Influxd;
use super::{ROOT, bin, free_port, quantile};

/// What to run.
#[derive(Debug, Clone)]
pub struct Spec {
    pub buses: usize,
    pub rate_hz: f64,
    pub seconds: f64,
    /// `fleet record` into an influxd of its own too.
    pub record: bool,
    /// `fleet serve` too, with a client of its event stream.
    pub serve: bool,
    /// Kill the router this long after the load started, for this long.
    pub restart: Option<(Duration, Duration)>,
    /// The router's `--config` (a path), if any.
    pub router_config: Option<String>,
    /// Run this `zenohd` (a path) as the router instead of `fleet router`
    /// (with `router_config`, which it then needs).
    pub zenohd: Option<String>,
    /// `fleet load --sessions`.
    pub sessions: Option<usize>,
    /// How long after the load's end the watcher and recorder may take to
    /// catch up.
    pub settle: Duration,
}

/// One watcher's view of one bus.
#[derive(Debug, Default, Clone)]
pub struct BusSeen {
    /// Sequence numbers of the setpoint lines (a recovered older message
    /// shows the row's newest seq, so only in-order ones appear here).
    pub seqs: BTreeSet<u64>,
    /// The row's `messages` and `missed` at its latest line.
    pub messages: u64,
    pub missed: u64,
    pub last_seq: u64,
    /// When its row last had every message up to its seq (`messages ==
    /// seq`), and when its token was last seen appearing.
    pub complete_at: Option<Instant>,
    pub alive_at: Option<Instant>,
    /// The first of each after the router came up again.
    pub complete_after_up: Option<Instant>,
    pub alive_after_up: Option<Instant>,
    pub gone_seen: bool,
    /// When its token was seen appearing and going, every time.
    pub alive_times: Vec<Instant>,
    pub gone_times: Vec<Instant>,
}

/// What the watcher's thread gathered.
#[derive(Debug, Default)]
pub struct Seen {
    pub buses: BTreeMap<String, BusSeen>,
    /// `age_s` of every setpoint line, ms (source timestamp → the line).
    pub latency_ms: Vec<f64>,
    /// The same, only of lines at least 5 s clear of a router restart.
    pub latency_steady_ms: Vec<f64>,
    pub lines: u64,
    /// Updates `fleet watch` said it dropped (its queue was full).
    pub dropped: u64,
}

/// CPU and memory of one process over the load.
#[derive(Debug, Clone, Copy, Default)]
pub struct Usage {
    pub cpu_s: f64,
    pub peak_rss_mb: f64,
}

impl Usage {
    pub fn pct(&self, wall_s: f64) -> f64 {
        100.0 * self.cpu_s / wall_s
    }
}

/// What a run measured.
#[derive(Debug)]
pub struct Outcome {
    pub report: Value,
    pub wall_s: f64,
    pub seen: Seen,
    /// Per bus, the sequence numbers the watcher did not show in order,
    /// and buses whose row disagrees with what was sent (messages, missed).
    pub lost_at_watch: BTreeMap<String, Vec<u64>>,
    pub short_at_watch: BTreeMap<String, (u64, u64, u64)>,
    pub router: Usage,
    pub watch: Usage,
    pub load: Usage,
    pub record: Option<Usage>,
    pub tally: Option<Value>,
    /// Per bus, what InfluxDB lacks (`record`).
    pub lost_at_store: BTreeMap<String, Vec<u64>>,
    /// What `fleet serve`'s event stream carried (`serve`).
    pub served: Option<Served>,
    /// After the restart: the router up again → every bus alive, and →
    /// every bus's row complete again (s).
    pub back_alive_s: Option<f64>,
    pub back_complete_s: Option<f64>,
    /// The buses not seen alive again after the restart, with when their
    /// token was seen appearing and going.
    pub not_back_alive: Vec<String>,
    pub load_avg: String,
}

/// What one client of `fleet serve`'s event stream got: the events
/// folded as the watcher's lines are (`dropped` counts the updates the
/// server said it skipped for this client), the sequence numbers not
/// shown in order per bus and the rows that disagree with what was sent
/// (as at the watcher), and the server's CPU and memory.
#[derive(Debug)]
pub struct Served {
    pub seen: Seen,
    pub lost: BTreeMap<String, Vec<u64>>,
    pub short: BTreeMap<String, (u64, u64, u64)>,
    pub usage: Usage,
}

pub fn load_avg() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .unwrap_or_default()
        .split_whitespace()
        .take(3)
        .collect::<Vec<_>>()
        .join(" ")
}

fn usage(pid: u32, cpu0: f64) -> Usage {
    Usage {
        cpu_s: cpu_s(pid) - cpu0,
        peak_rss_mb: peak_rss_mb(pid),
    }
}

fn signal(child: &Child, sig: &str) {
    let _ = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status();
}

/// One line of the fleet's view (a `fleet watch --json` line, or the
/// same JSON as a `fleet serve` event) folded into `s`.
fn fold(s: &mut Seen, v: &Value, now: Instant, restart_window: &Mutex<Option<(Instant, Instant)>>) {
    let up = restart_window.lock().unwrap().map(|(_, up)| up);
    s.lines += 1;
    let vehicle = v["vehicle"].as_str().unwrap_or_default().to_owned();
    let event = v["event"].as_str().unwrap_or_default().to_owned();
    if event == "setpoint"
        && let Some(age) = v["age_s"].as_f64()
    {
        s.latency_ms.push(age * 1e3);
        let clear = restart_window
            .lock()
            .unwrap()
            .is_none_or(|(a, b)| now + Duration::from_secs(5) < a || now > b + Duration::from_secs(5));
        if clear {
            s.latency_steady_ms.push(age * 1e3);
        }
    }
    if event == "dropped" {
        s.dropped = v["dropped"].as_u64().unwrap_or(0);
        return;
    }
    let b = s.buses.entry(vehicle).or_default();
    b.messages = v["messages"].as_u64().unwrap_or(0);
    b.missed = v["missed"].as_u64().unwrap_or(0);
    match event.as_str() {
        "setpoint" => {
            let seq = v["seq"].as_u64().unwrap_or(0);
            b.seqs.insert(seq);
            b.last_seq = b.last_seq.max(seq);
            if b.messages == b.last_seq {
                b.complete_at = Some(now);
                if up.is_some() && b.complete_after_up.is_none() {
                    b.complete_after_up = Some(now);
                }
            }
        }
        "alive" => {
            b.alive_times.push(now);
            b.alive_at = Some(now);
            if up.is_some() && b.alive_after_up.is_none() {
                b.alive_after_up = Some(now);
            }
        }
        "gone" => {
            b.gone_seen = true;
            b.gone_times.push(now);
        }
        _ => {}
    }
}

/// `fleet watch --json` behind `ep`, its lines folded into `seen`.
fn watch(ep: &str, seen: Arc<Mutex<Seen>>, restart_window: Arc<Mutex<Option<(Instant, Instant)>>>) -> Child {
    let mut child = Command::new(bin())
        .current_dir(ROOT)
        .args(["fleet", "watch", "--json", "--connect", ep])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start fleet watch");
    let out = BufReader::with_capacity(1 << 20, child.stdout.take().unwrap());
    std::thread::spawn(move || {
        for line in out.lines() {
            let Ok(line) = line else { break };
            let now = Instant::now();
            let v: Value = serde_json::from_str(&line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"));
            fold(&mut seen.lock().unwrap(), &v, now, &restart_window);
        }
    });
    child
}

/// `fleet serve` on a free loopback port and one client of its event
/// stream (`GET /events`, as the page's), whose events a thread folds
/// into `seen` as [`watch`]'s lines are.
fn serve(ep: &str, seen: Arc<Mutex<Seen>>, restart_window: Arc<Mutex<Option<(Instant, Instant)>>>) -> Child {
    let addr = format!("127.0.0.1:{}", free_port());
    let child = Command::new(bin())
        .current_dir(ROOT)
        .args(["fleet", "serve", "--http", &addr, "--connect", ep])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start fleet serve");
    let t0 = Instant::now();
    let mut stream = loop {
        match std::net::TcpStream::connect(&addr) {
            Ok(s) => break s,
            Err(e) => {
                assert!(t0.elapsed() < Duration::from_secs(30), "fleet serve on {addr}: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    };
    std::io::Write::write_all(&mut stream, b"GET /events HTTP/1.1\r\nHost: localhost\r\n\r\n").unwrap();
    std::thread::spawn(move || {
        for line in BufReader::with_capacity(1 << 20, stream).lines() {
            let Ok(line) = line else { break };
            let now = Instant::now();
            if let Some(json) = line.strip_prefix("data: ") {
                let v: Value = serde_json::from_str(json).unwrap_or_else(|e| panic!("not JSON ({e}): {json}"));
                fold(&mut seen.lock().unwrap(), &v, now, &restart_window);
            } else if let Some(n) = line.strip_prefix(": ").and_then(|r| r.strip_suffix(" updates skipped")) {
                seen.lock().unwrap().dropped += n.parse::<u64>().unwrap_or(0);
            }
        }
    });
    child
}

/// Per bus, the sequence numbers 1..=sent that `seen` did not show in
/// order, and the buses whose row disagrees with what was sent
/// (messages, missed).
#[allow(clippy::type_complexity)]
fn missing(
    seen: &Seen,
    sent: &BTreeMap<String, u64>,
) -> (BTreeMap<String, Vec<u64>>, BTreeMap<String, (u64, u64, u64)>) {
    let mut lost = BTreeMap::new();
    let mut short = BTreeMap::new();
    for (v, &n) in sent {
        let b = seen.buses.get(v).cloned().unwrap_or_default();
        let l: Vec<u64> = (1..=n).filter(|s| !b.seqs.contains(s)).collect();
        if !l.is_empty() {
            lost.insert(v.clone(), l);
        }
        if b.messages != n || b.missed != 0 {
            short.insert(v.clone(), (n, b.messages, b.missed));
        }
    }
    (lost, short)
}

/// Run `spec`: router, watcher (and recorder), the load; then compare.
pub fn run(spec: &Spec) -> Outcome {
    let port = free_port();
    let router_args: Vec<&str> = spec
        .router_config
        .as_deref()
        .map(|c| vec!["--config", c])
        .unwrap_or_default();
    let start_router = || match &spec.zenohd {
        Some(z) => Router::start_zenohd(
            z,
            port,
            spec.router_config.as_deref().expect("zenohd needs a router config"),
        ),
        None => Router::start_on(port, &router_args),
    };
    let mut router = start_router();
    let ep = router.endpoint.clone();
    let seen: Arc<Mutex<Seen>> = Arc::default();
    let window: Arc<Mutex<Option<(Instant, Instant)>>> = Arc::default();
    let mut w = watch(&ep, seen.clone(), window.clone());
    let served_seen: Arc<Mutex<Seen>> = Arc::default();
    let mut sv = spec.serve.then(|| serve(&ep, served_seen.clone(), window.clone()));
    let influx = spec.record.then(Influxd::start);
    let mut rec = influx.as_ref().map(|i| {
        Command::new(bin())
            .args(["fleet", "record", "--influx", &i.url, "--db", "load", "--connect", &ep])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start fleet record")
    });
    std::thread::sleep(Duration::from_secs(2));

    let mut load = Command::new(bin());
    load.current_dir(ROOT)
        .args(["fleet", "load", "--json", "--connect", &ep])
        .args(["--buses", &spec.buses.to_string()])
        .args(["--rate-hz", &spec.rate_hz.to_string()])
        .args(["--seconds", &spec.seconds.to_string()])
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if let Some(n) = spec.sessions {
        load.args(["--sessions", &n.to_string()]);
    }
    let (r_cpu0, w_cpu0) = (cpu_s(router.child.id()), cpu_s(w.id()));
    let rec_cpu0 = rec.as_ref().map(|r| cpu_s(r.id()));
    let sv_cpu0 = sv.as_ref().map(|s| cpu_s(s.id()));
    let t0 = Instant::now();
    let mut load = load.spawn().expect("start fleet load");
    let load_pid = load.id();
    // Read as it comes: the report of 1,000 buses is more than a pipe holds.
    let load_out = {
        let mut out = load.stdout.take().unwrap();
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = std::io::Read::read_to_string(&mut out, &mut s);
            s
        })
    };
    let mut router_usage = Usage::default();
    let mut router_up_again = None;
    let mut router_killed_at = None;
    if let Some((at, down)) = spec.restart {
        std::thread::sleep(at);
        // The first router's share up to its death.
        router_usage = usage(router.child.id(), r_cpu0);
        router.kill();
        let killed = Instant::now();
        println!("router killed {:.1} s into the load", t0.elapsed().as_secs_f64());
        std::thread::sleep(down);
        // The router's return is the moment it is started again, and the
        // window is set before it: it listens (and the sessions come
        // back, their tokens reach the watcher) before it logs that it is
        // ready, and an `alive` line read in between must count as after
        // the return (it cannot come before: no router is there).
        let up = Instant::now();
        *window.lock().unwrap() = Some((killed, up));
        router = start_router();
        println!(
            "router started again after {:.1} s down, ready {:.2} s later",
            (up - killed).as_secs_f64(),
            up.elapsed().as_secs_f64()
        );
        router_up_again = Some(up);
        router_killed_at = Some(killed);
    }
    let r_cpu1 = if router_up_again.is_some() {
        cpu_s(router.child.id())
    } else {
        r_cpu0
    };
    // The load's own usage, read just before it exits (a zombie has none).
    let mut load_usage = Usage::default();
    loop {
        if let Some(status) = load.try_wait().unwrap() {
            assert!(status.success(), "fleet load failed: {status}");
            break;
        }
        // A process that has exited but is not yet waited for shows no
        // memory: keep the last reading of the live one.
        let u = usage(load_pid, 0.0);
        if u.peak_rss_mb > 0.0 {
            load_usage = u;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let report = load_out.join().unwrap();
    let report: Value = serde_json::from_str(&report).unwrap_or_else(|e| panic!("the load's report ({e}): {report}"));

    // Let the watcher (and the recorder) catch up: every bus's last seq
    // shown, or the settle time out.
    let sent: BTreeMap<String, u64> = report["per_bus"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| (b["vehicle"].as_str().unwrap().to_owned(), b["sent"].as_u64().unwrap()))
        .collect();
    let t_settle = Instant::now();
    let caught_up = |s: &Seen| {
        sent.iter()
            .all(|(v, n)| s.buses.get(v).is_some_and(|b| b.messages >= *n && b.gone_seen))
    };
    while t_settle.elapsed() < spec.settle {
        if caught_up(&seen.lock().unwrap()) && (!spec.serve || caught_up(&served_seen.lock().unwrap())) {
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let mut router_total = usage(router.child.id(), r_cpu1);
    router_total.cpu_s += router_usage.cpu_s;
    router_total.peak_rss_mb = router_total.peak_rss_mb.max(router_usage.peak_rss_mb);
    let watch_usage = usage(w.id(), w_cpu0);
    let mut record_usage = None;
    let mut tally = None;
    if let Some(mut r) = rec.take() {
        record_usage = Some(usage(r.id(), rec_cpu0.unwrap()));
        signal(&r, "TERM");
        let mut line = String::new();
        let _ = BufReader::new(r.stdout.take().unwrap()).read_line(&mut line);
        let status = r.wait().unwrap();
        assert!(status.success(), "fleet record: {status}; {line}");
        tally = Some(serde_json::from_str::<Value>(&line).unwrap_or_default());
    }
    signal(&w, "TERM");
    let _ = w.wait();
    let served_usage = sv.as_ref().map(|s| usage(s.id(), sv_cpu0.unwrap()));
    if let Some(mut s) = sv.take() {
        signal(&s, "TERM");
        let _ = s.wait();
    }

    let seen = std::mem::take(&mut *seen.lock().unwrap());
    let (lost_at_watch, short_at_watch) = missing(&seen, &sent);
    let served = served_usage.map(|usage| {
        let mut seen = std::mem::take(&mut *served_seen.lock().unwrap());
        seen.latency_ms.sort_by(f64::total_cmp);
        seen.latency_steady_ms.sort_by(f64::total_cmp);
        let (lost, short) = missing(&seen, &sent);
        Served {
            seen,
            lost,
            short,
            usage,
        }
    });
    let mut lost_at_store = BTreeMap::new();
    if let Some(i) = &influx {
        let r = i.query("load", "SELECT seq, vehicle FROM setpoint");
        let mut stored: BTreeMap<String, BTreeSet<u64>> = BTreeMap::new();
        for row in r["results"][0]["series"][0]["values"].as_array().into_iter().flatten() {
            stored
                .entry(row[2].as_str().unwrap_or_default().to_owned())
                .or_default()
                .insert(row[1].as_u64().unwrap_or(0));
        }
        for (v, &n) in &sent {
            let have = stored.get(v).cloned().unwrap_or_default();
            let lost: Vec<u64> = (1..=n).filter(|s| !have.contains(s)).collect();
            if !lost.is_empty() {
                lost_at_store.insert(v.clone(), lost);
            }
        }
    }
    // The buses whose token was not seen appearing after the router's
    // return: when it was seen appearing and going (s after the kill).
    let mut not_back_alive = Vec::new();
    if let (Some(up), Some(killed)) = (router_up_again, router_killed_at) {
        let rel = |t: &Instant| {
            let s = if *t >= killed {
                (*t - killed).as_secs_f64()
            } else {
                -(killed - *t).as_secs_f64()
            };
            (s * 100.0).round() / 100.0
        };
        for v in sent.keys() {
            let b = seen.buses.get(v).cloned().unwrap_or_default();
            if b.alive_after_up.is_none() {
                not_back_alive.push(format!(
                    "{v}: alive at {:?}, gone at {:?} (s after the kill; the router started again at {:.2})",
                    b.alive_times.iter().map(rel).collect::<Vec<_>>(),
                    b.gone_times.iter().map(rel).collect::<Vec<_>>(),
                    rel(&up)
                ));
            }
        }
    }
    let (back_alive_s, back_complete_s) = match router_up_again {
        None => (None, None),
        Some(up) => {
            let after = |f: fn(&BusSeen) -> Option<Instant>| {
                seen.buses
                    .iter()
                    .filter(|(v, _)| sent.contains_key(*v))
                    .map(|(_, b)| f(b).filter(|t| *t >= up).map(|t| (t - up).as_secs_f64()))
                    .try_fold(0.0_f64, |m, x| x.map(|x| m.max(x)))
            };
            (after(|b| b.alive_after_up), after(|b| b.complete_after_up))
        }
    };
    let mut seen = seen;
    seen.latency_ms.sort_by(f64::total_cmp);
    seen.latency_steady_ms.sort_by(f64::total_cmp);
    Outcome {
        report,
        wall_s,
        seen,
        lost_at_watch,
        short_at_watch,
        router: router_total,
        watch: watch_usage,
        load: load_usage,
        record: record_usage,
        tally,
        lost_at_store,
        served,
        back_alive_s,
        back_complete_s,
        not_back_alive,
        load_avg: load_avg(),
    }
}

impl Outcome {
    /// Every figure, one per line.
    pub fn print(&self, spec: &Spec) {
        let r = &self.report;
        let wall = self.wall_s;
        println!(
            "load: {} buses × {} Hz × {} s; {} sessions opened of {} wanted ({}); sent {} ({} refused, {} late, max lag {:.1} ms); wall {wall:.1} s",
            r["buses"],
            r["rate_hz"],
            r["seconds"],
            r["sessions_opened"],
            r["sessions_wanted"],
            r["session_limit"],
            r["sent"],
            r["failed"],
            r["late"],
            r["max_lag_ms"].as_f64().unwrap_or(0.0)
        );
        let lost: usize = self.lost_at_watch.values().map(Vec::len).sum();
        println!(
            "watch: {} lines, {} updates dropped by the view; not shown in order: {lost} samples of {} buses; rows short or with misses: {} buses {:?}",
            self.seen.lines,
            self.seen.dropped,
            self.lost_at_watch.len(),
            self.short_at_watch.len(),
            self.short_at_watch.iter().take(5).collect::<Vec<_>>()
        );
        for (name, l) in [("all", &self.seen.latency_ms), ("steady", &self.seen.latency_steady_ms)] {
            if !l.is_empty() {
                println!(
                    "latency source timestamp → watch line ({name}, {} samples): p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
                    l.len(),
                    quantile(l, 0.5),
                    quantile(l, 0.99),
                    l[l.len() - 1]
                );
            }
        }
        for (name, u) in [("router", self.router), ("watch", self.watch), ("load", self.load)] {
            println!(
                "{name}: CPU {:.1} s = {:.1} % of one core over {wall:.0} s, peak RSS {:.1} MB",
                u.cpu_s,
                u.pct(wall),
                u.peak_rss_mb
            );
        }
        if let (Some(u), Some(t)) = (self.record, &self.tally) {
            let lost: usize = self.lost_at_store.values().map(Vec::len).sum();
            println!(
                "record: CPU {:.1} s = {:.1} % of one core, peak RSS {:.1} MB; tally {t}; lost in InfluxDB: {lost} samples of {} buses",
                u.cpu_s,
                u.pct(wall),
                u.peak_rss_mb,
                self.lost_at_store.len()
            );
        }
        if let Some(s) = &self.served {
            let lost: usize = s.lost.values().map(Vec::len).sum();
            let l = &s.seen.latency_ms;
            println!(
                "serve: {} events to one /events client, {} updates skipped for it; not shown in order: {lost} samples of {} buses; rows short or with misses: {} buses; latency p50 {:.1} ms, p99 {:.1} ms; CPU {:.1} s = {:.1} % of one core, peak RSS {:.1} MB",
                s.seen.lines,
                s.seen.dropped,
                s.lost.len(),
                s.short.len(),
                if l.is_empty() { 0.0 } else { quantile(l, 0.5) },
                if l.is_empty() { 0.0 } else { quantile(l, 0.99) },
                s.usage.cpu_s,
                s.usage.pct(wall),
                s.usage.peak_rss_mb
            );
        }
        if spec.restart.is_some() {
            println!(
                "after the router's restart: every bus alive again in {:?} s, every row complete again in {:?} s",
                self.back_alive_s, self.back_complete_s
            );
            if !self.not_back_alive.is_empty() {
                println!(
                    "{} buses not seen alive again, the first: {:?}",
                    self.not_back_alive.len(),
                    self.not_back_alive.iter().take(5).collect::<Vec<_>>()
                );
            }
        }
        println!("load average at the end: {}", self.load_avg);
    }
}
