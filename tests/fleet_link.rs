//! The bus's cellular link, for real: a bus daemon in client mode, a
//! `fleet router` and a `fleet watch --json` (an advanced subscriber), each
//! in its own network namespace, the bus↔depot veth shaped by `tc netem`
//! like a cellular link (150 ms each way, 5 % loss), then cut for 30 s
//! (100 % loss), then the router killed and started again mid-stream.
//!
//! What must hold: messages keep flowing over the lossy link, delayed as
//! shaped (their age at the watcher ≥ 150 ms); after the outage and after
//! the router's restart the same daemon process (no restart) publishes to
//! the watcher again; and every sequence number between the first and the
//! last the watcher saw is either there (live or recovered from the
//! publisher's cache) or counted in the bus's `missed`; and a bus that
//! stops over the slow link is seen "stopped" before its token goes. The figures
//! printed (recovered, missed, time to reconnect) go in the README.
//!
//! Needs root, network namespaces, veth and `sch_netem`: it runs in the
//! test VM with the CAN tests (`--features vcan-tests`,
//! `tests/vm/can-tests.sh`; the host kernel of these machines has no
//! netem). Outside one it fails, saying what is missing.

mod common;

use std::collections::BTreeSet;
use std::process::Command;
use std::time::{Duration, Instant};

use common::SLOW;
use common::fleet::{Router, Watch, bus_daemon_in};
use serde_json::Value;

const BUS: &str = "bus-4301";
const ROUTER_PORT: u16 = 7447;
/// The namespaces: the bus, the depot (router) and the back office
/// (watcher); the router listens on both of its veths.
const NS_BUS: &str = "hvs-bus";
const NS_DEPOT: &str = "hvs-depot";
const NS_OFFICE: &str = "hvs-office";
/// A cellular link: the delay each way and the loss.
const CELLULAR: &[&str] = &["delay", "150ms", "loss", "5%"];
const OUTAGE: Duration = Duration::from_secs(30);

/// Run `ip ARGS` (or `tc`), panicking with its stderr.
fn run(cmd: &str, args: &[&str]) {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd} (iproute2): {e}"));
    assert!(
        out.status.success(),
        "{cmd} {} failed: {}\n(needs root, network namespaces, veth and sch_netem: run it in the test VM, \
         tests/vm/can-tests.sh)",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// Three namespaces and two veth pairs: bus `10.77.0.2` ↔ depot
/// `10.77.0.1` (the cellular link) and office `10.78.0.2` ↔ depot
/// `10.78.0.1` (the back end's wired link). Removed on drop.
struct Net;

impl Net {
    fn up() -> Net {
        for ns in [NS_BUS, NS_DEPOT, NS_OFFICE] {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
            run("ip", &["netns", "add", ns]);
            run("ip", &["-n", ns, "link", "set", "lo", "up"]);
        }
        let net = Net;
        for (ns, dev, peer, net_prefix) in [
            (NS_BUS, "cell0", "cell1", "10.77.0"),
            (NS_OFFICE, "wan0", "wan1", "10.78.0"),
        ] {
            run(
                "ip",
                &[
                    "link", "add", dev, "netns", ns, "type", "veth", "peer", "name", peer, "netns", NS_DEPOT,
                ],
            );
            run(
                "ip",
                &["-n", ns, "addr", "add", &format!("{net_prefix}.2/24"), "dev", dev],
            );
            run(
                "ip",
                &[
                    "-n",
                    NS_DEPOT,
                    "addr",
                    "add",
                    &format!("{net_prefix}.1/24"),
                    "dev",
                    peer,
                ],
            );
            run("ip", &["-n", ns, "link", "set", dev, "up"]);
            run("ip", &["-n", NS_DEPOT, "link", "set", peer, "up"]);
        }
        net
    }

    /// Shape both directions of the cellular link (netem on each end's
    /// egress) with the netem arguments `how`.
    fn shape(&self, how: &[&str]) {
        for (ns, dev) in [(NS_BUS, "cell0"), (NS_DEPOT, "cell1")] {
            let mut args = vec!["-n", ns, "qdisc", "replace", "dev", dev, "root", "netem"];
            args.extend_from_slice(how);
            run("tc", &args);
        }
    }
}

impl Drop for Net {
    fn drop(&mut self) {
        for ns in [NS_BUS, NS_DEPOT, NS_OFFICE] {
            let _ = Command::new("ip").args(["netns", "del", ns]).output();
        }
    }
}

fn is_setpoint(v: &Value) -> bool {
    v["event"] == "setpoint" && v["vehicle"] == BUS
}

fn seq_of(v: &Value) -> u64 {
    v["seq"].as_u64().unwrap_or(0)
}

/// The highest sequence number of the bus the watcher has seen.
fn last_seq(w: &Watch) -> u64 {
    w.seen.iter().filter(|v| is_setpoint(v)).map(seq_of).max().unwrap_or(0)
}

/// Read what the watcher printed for `d`.
fn drain_for(w: &mut Watch, d: Duration) {
    let t0 = Instant::now();
    while let Some(left) = d.checked_sub(t0.elapsed()) {
        if let Ok(v) = w.lines.recv_timeout(left.min(Duration::from_millis(200))) {
            w.seen.push(v);
        }
    }
}

#[test]
fn a_cellular_link_delays_drops_and_cuts_and_nothing_goes_unaccounted() {
    let net = Net::up();
    let depot_ep = format!("tcp/0.0.0.0:{ROUTER_PORT}");
    let mut router = Router::start_in(Some(NS_DEPOT), &depot_ep, &[]);
    let mut daemon = bus_daemon_in(Some(NS_BUS), BUS, &format!("tcp/10.77.0.1:{ROUTER_PORT}"), &[]);
    let mut w = Watch::start_in(Some(NS_OFFICE), &["--connect", &format!("tcp/10.78.0.1:{ROUTER_PORT}")]);
    let live = |v: &Value| is_setpoint(v) && matches!(v["status"].as_str(), Some("ok" | "degraded"));
    w.wait_for("a first setpoint of the bus", SLOW, live);

    // 1. The cellular link: 150 ms each way, 5 % loss, for 12 s.
    net.shape(CELLULAR);
    drain_for(&mut w, Duration::from_secs(2));
    let from = w.seen.len();
    drain_for(&mut w, Duration::from_secs(10));
    let ages: Vec<f64> = w.seen[from..]
        .iter()
        .filter(|v| is_setpoint(v))
        .filter_map(|v| v["age_s"].as_f64())
        .collect();
    assert!(ages.len() >= 5, "messages over the lossy link in 10 s: {ages:?}");
    let mut sorted = ages.clone();
    sorted.sort_by(f64::total_cmp);
    let median_age_s = sorted[sorted.len() / 2];
    println!(
        "cellular link: {} messages in 10 s, age at the watcher median {:.3} s (min {:.3}, max {:.3})",
        ages.len(),
        median_age_s,
        sorted[0],
        sorted[sorted.len() - 1]
    );
    assert!(
        median_age_s >= 0.15,
        "the link's 150 ms delay shows in the age: {median_age_s} s"
    );
    daemon.assert_running();

    // 2. A 30 s outage: nothing gets through either way.
    let before_outage = last_seq(&w);
    net.shape(&["loss", "100%"]);
    let t_cut = Instant::now();
    let i_cut = w.seen.len();
    drain_for(&mut w, OUTAGE);
    let during = last_seq(&w);
    net.shape(CELLULAR);
    let t_back = Instant::now();
    // The daemon keeps publishing meanwhile (into its cache): the first
    // message after the link returns proves it reconnected, and those of
    // the outage come back from the cache.
    let target = before_outage + OUTAGE.as_secs() / 2;
    let after = w.wait_for("the bus again after the outage", Duration::from_secs(90), |v| {
        is_setpoint(v) && seq_of(v) > target
    });
    let reconnect = t_back.elapsed();
    println!(
        "outage of {:?}: last seq before {before_outage}, during {during}, seq {} heard {:.1} s after the link returned",
        t_cut.elapsed() - reconnect,
        seq_of(&after),
        reconnect.as_secs_f64()
    );
    // The outage outlasted Zenoh's lease (10 s): the router dropped the
    // bus (its token went) and the bus came back in a new session, so the
    // outage's messages came from the publisher's cache, not from TCP's
    // retransmission of one long-lived connection.
    let events: Vec<&str> = w.seen[i_cut..]
        .iter()
        .filter(|v| v["vehicle"] == BUS && matches!(v["event"].as_str(), Some("gone" | "alive")))
        .filter_map(|v| v["event"].as_str())
        .collect();
    println!("the bus's token during and after the outage: {events:?}");
    assert!(
        events.windows(2).any(|p| p == ["gone", "alive"]),
        "the bus neither dropped nor came back during the outage: {events:?}"
    );
    daemon.assert_running();

    // 3. The router killed and started again, the link still cellular.
    drain_for(&mut w, Duration::from_secs(3));
    let before_kill = last_seq(&w);
    router.kill();
    std::thread::sleep(Duration::from_secs(3));
    let mut router = Router::start_in(Some(NS_DEPOT), &depot_ep, &[]);
    let t_restart = Instant::now();
    let back = w.wait_for("the bus after the router's restart", Duration::from_secs(90), |v| {
        is_setpoint(v) && seq_of(v) > before_kill + 5
    });
    println!(
        "router killed at seq {before_kill}: seq {} heard {:.1} s after the restart",
        seq_of(&back),
        t_restart.elapsed().as_secs_f64()
    );
    drain_for(&mut w, Duration::from_secs(8));
    daemon.assert_running();

    // Every sequence number between the first and the last heard: there,
    // or counted missed.
    let seqs: Vec<u64> = w.seen.iter().filter(|v| is_setpoint(v)).map(seq_of).collect();
    let heard: BTreeSet<u64> = seqs.iter().copied().collect();
    let (first, last) = (*heard.first().unwrap(), *heard.last().unwrap());
    let absent: Vec<u64> = (first..=last).filter(|s| !heard.contains(s)).collect();
    let missed = w
        .seen
        .iter()
        .filter(|v| v["vehicle"] == BUS)
        .filter_map(|v| v["missed"].as_u64())
        .max()
        .unwrap_or(0);
    // Heard out of order: recovered from the cache after a gap.
    let mut high = 0;
    let mut recovered = 0;
    for &s in &seqs {
        if s < high {
            recovered += 1;
        }
        high = high.max(s);
    }
    println!(
        "seq {first}..={last}: {} heard ({} of them twice), {recovered} out of order (recovered), {} absent, \
         {missed} reported missed",
        heard.len(),
        seqs.len() - heard.len(),
        absent.len()
    );
    assert!(
        absent.len() as u64 <= missed,
        "sequence numbers neither heard nor reported missed: {absent:?} (missed {missed})"
    );
    // The first 20 s of the outage (published while nothing got through):
    // back from the publisher's cache.
    let cut: Vec<u64> = (before_outage + 1..=before_outage + 20).collect();
    let cut_heard = cut.iter().filter(|s| heard.contains(s)).count();
    println!(
        "of the {} messages of the outage's first 20 s, {cut_heard} heard",
        cut.len()
    );
    assert!(
        cut_heard > 0,
        "none of the messages published during the outage came back"
    );

    // 4. The bus stops over the slow link: its "stopped" message reaches
    // the watcher before its token's withdrawal does.
    let i_stop = w.seen.len();
    let t_stop = Instant::now();
    daemon.terminate();
    // What the daemon said as it stopped, shown if the test fails below.
    let log = daemon.log();
    let lines: Vec<&str> = log.lines().collect();
    let tail = &lines[lines.len().saturating_sub(15)..];
    println!("the bus daemon's last log lines:\n{}", tail.join("\n"));
    let stopped = w.wait_for("the bus's stopped message", SLOW, |v| {
        is_setpoint(v) && v["status"] == "stopped"
    });
    assert!(
        !w.seen[i_stop..]
            .iter()
            .any(|v| v["vehicle"] == BUS && v["event"] == "gone"),
        "the bus's token went before its stopped message arrived"
    );
    let gone = w.wait_for("the bus gone", SLOW, |v| v["vehicle"] == BUS && v["event"] == "gone");
    println!(
        "stopped over the cellular link: seq {} then gone {:.2} s after SIGTERM",
        seq_of(&stopped),
        t_stop.elapsed().as_secs_f64()
    );
    assert_eq!(gone["status"], "stopped", "{gone}");
    router.kill();
    drop(w);
    drop(net);
}
