//! The real daemon binary with Zenoh inputs on loopback (no CAN needed):
//! its setpoints against `hvac-setpoint table query` for the same inputs,
//! garbage on the inputs, inputs that stop (degraded, then fallback), a
//! corrupt table on SIGHUP, and a clean stop on SIGTERM.

mod common;

use hvac_setpoint::wire::Template;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use common::{BIN, Daemon, ROOT, edit, shipped_config, zenoh_inputs};
use serde_json::Value;
use zenoh::Wait;

/// The shipped `config/daemon.toml` with every input on Zenoh, the daemon's
/// own copy of the table, and what makes the test fast: a setpoint every
/// 200 ms, no smoothing or rate limit, inputs stale after 1 s and the
/// fallback 2 s after that.
fn config(dir: &Path, port: u16) -> String {
    let mut e = zenoh_inputs();
    e.extend([
        edit("table", dir.join("default.table").display().to_string()),
        edit("output.period_ms", 200),
        edit("output.on_change_k", 0.01),
        edit("output.rate_limit_k_per_min", 1_000_000.0),
        edit("fallback.grace_s", 2.0),
        edit(
            "fallback.curve",
            vec![vec![-20.0, 18.0, 26.0], vec![0.0, 19.0, 26.0], vec![35.0, 22.0, 28.0]],
        ),
    ]);
    for input in ["ambient", "irradiance", "passengers", "doors"] {
        e.push(edit(format!("inputs.{input}.stale_after_s"), 1.0));
        if input != "doors" {
            e.push(edit(format!("inputs.{input}.tau_s"), 0.0));
        }
    }
    shipped_config("test-bus", port, &e)
}

/// The daemon on its own copy of the table (the first test corrupts it),
/// with a fake systemd notify socket (returned) and a watchdog.
fn start(watchdog_usec: &str) -> (Daemon, std::os::unix::net::UnixDatagram) {
    let mut notify = None;
    let d = Daemon::spawn(
        "zenoh",
        "test-bus",
        |dir, port| {
            std::fs::copy(format!("{ROOT}/lookup/default.table"), dir.join("default.table")).unwrap();
            config(dir, port)
        },
        |dir, cmd| {
            let path = dir.join("notify.sock");
            let sock = std::os::unix::net::UnixDatagram::bind(&path).unwrap();
            sock.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
            notify = Some(sock);
            cmd.env("NOTIFY_SOCKET", &path).env("WATCHDOG_USEC", watchdog_usec);
        },
    );
    (d, notify.unwrap())
}

/// Wait for a setpoint message satisfying `pred`.
fn wait_for(
    rx: &zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>,
    what: &str,
    secs: u64,
    pred: impl Fn(&Value) -> bool,
) -> Value {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(secs) {
        if let Ok(Some(s)) = rx.recv_timeout(Duration::from_millis(200)) {
            let v: Value = serde_json::from_slice(&s.payload().to_bytes()).expect("setpoint payload is JSON");
            assert_eq!(v["schema"], "hvac-setpoint/setpoint/1");
            if pred(&v) {
                return v;
            }
        }
    }
    panic!("no setpoint where {what} within {secs} s");
}

fn put(s: &zenoh::Session, key: &str, v: &str) {
    s.put(format!("bus/test-bus/in/{key}"), v.to_string()).wait().unwrap();
}

fn feed(s: &zenoh::Session, ambient: &str) {
    put(s, "ambient", ambient);
    put(s, "ghi", "{\"value\": 200}");
    put(s, "passengers", "40");
    put(s, "doors", "2");
}

fn table_query(args: &[&str]) -> Value {
    let out = Command::new(BIN)
        .current_dir(ROOT)
        .args(["table", "query", "--json", "--window", "B"])
        .args(args)
        .output()
        .unwrap();
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn daemon_serves_checks_recovers_and_stops() {
    let (mut d, notify) = start("400000");
    // systemd hears READY=1 once the daemon serves, then WATCHDOG=1 at half
    // the watchdog interval, and STATUS lines.
    let mut heard = String::new();
    let mut buf = [0u8; 512];
    let t0 = Instant::now();
    while !(heard.contains("READY=1") && heard.contains("WATCHDOG=1") && heard.contains("STATUS=")) {
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "systemd notifications so far: {heard:?}"
        );
        let n = notify.recv(&mut buf).expect("a notification");
        heard.push_str(&String::from_utf8_lossy(&buf[..n]));
        heard.push('\n');
    }
    // Keep reading, as systemd does (a full datagram queue would make the
    // daemon drop notes; see the next test).
    let drain = notify.try_clone().unwrap();
    std::thread::spawn(move || {
        let mut buf = [0u8; 512];
        while drain.recv(&mut buf).is_ok() {}
    });
    let s = d.session();
    let sub = s.declare_subscriber(Template::SETPOINT.key("test-bus")).wait().unwrap();

    // 1. Steady inputs: the daemon's setpoint is the table's.
    let t0 = Instant::now();
    let ok = loop {
        feed(&s, "-5.0");
        if let Ok(Some(sample)) = sub.recv_timeout(Duration::from_millis(150)) {
            let v: Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            if v["status"] == "ok"
                && v["inputs"]["t_amb_c"]["value"] == -5.0
                && v["inputs"]["passengers"]["value"] == 40.0
            {
                break v;
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(15), "no ok setpoint\n{}", d.log());
    };
    // Every sample is JSON with a source timestamp from the daemon's clock.
    let s1 = sub.recv_timeout(Duration::from_secs(5)).unwrap().expect("a setpoint");
    let s2 = sub.recv_timeout(Duration::from_secs(5)).unwrap().expect("a setpoint");
    for x in [&s1, &s2] {
        assert_eq!(x.encoding(), &zenoh::bytes::Encoding::APPLICATION_JSON);
    }
    let (t1, t2) = (s1.timestamp().expect("a source timestamp"), s2.timestamp().unwrap());
    assert!(t2 > t1, "timestamps {t1} then {t2}");
    let age_s = common::unix_now()
        - t2.get_time()
            .to_system_time()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
    assert!((0.0..2.0).contains(&age_s), "source timestamp {t2} is {age_s} s old");
    let v2: Value = serde_json::from_slice(&s2.payload().to_bytes()).unwrap();
    let t_msg = v2["time_unix_s"].as_f64().unwrap();
    let t_src = t2
        .get_time()
        .to_system_time()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    assert!(
        (t_src - t_msg).abs() < 0.05,
        "source timestamp {t_src} vs time_unix_s {t_msg}"
    );
    let reply = s
        .get(Template::STATUS.key("test-bus"))
        .timeout(Duration::from_secs(5))
        .wait()
        .unwrap()
        .recv_timeout(Duration::from_secs(5))
        .unwrap()
        .expect("a status reply");
    let reply = reply.result().expect("an ok reply");
    assert_eq!(reply.encoding(), &zenoh::bytes::Encoding::APPLICATION_JSON);
    assert!(reply.timestamp().expect("a timestamped reply") > t2);
    let q = table_query(&["--ambient", "-5", "--ghi", "200", "--passengers", "40", "--door", "0"]);
    for k in ["heating_setpoint_c", "cooling_setpoint_c", "t_cab_c", "p_tot_w", "pmv"] {
        let (a, b) = (ok[k].as_f64().unwrap(), q[k].as_f64().unwrap());
        assert!((a - b).abs() < 1e-9, "{k}: daemon {a} vs table query {b}");
    }
    assert_eq!(ok["mode"], q["mode"]);
    assert_eq!(ok["table"]["identity"], q["table_identity"]);
    let identity = ok["table"]["identity"].clone();

    // 2. Garbage on an input: counted, never used, the daemon goes on.
    for bad in ["NaN", "inf", "garbage{", "[1, 2]", "{\"value\": \"x\"}", "-1e400"] {
        put(&s, "ambient", bad);
    }
    feed(&s, "-5.0");
    std::thread::sleep(Duration::from_millis(500));
    let st = d.status(&s);
    let c = &st["counters"];
    assert!(c["zenoh_bad_payload"].as_u64().unwrap() >= 3, "{c}");
    assert!(c["samples_rejected"].as_u64().unwrap() >= 3, "{c}");
    assert_eq!(st["latest"]["inputs"]["t_amb_c"]["value"], -5.0);

    // 3. A corrupt table on SIGHUP: refused, the old one keeps serving.
    std::fs::write(d.dir.0.join("default.table"), b"HVACTBL\0 definitely not a table").unwrap();
    d.signal("HUP");
    std::thread::sleep(Duration::from_millis(500));
    feed(&s, "-5.0");
    let after = wait_for(&sub, "status ok after the bad reload", 5, |v| v["status"] == "ok");
    assert_eq!(after["table"]["identity"], identity);
    assert_eq!(d.status(&s)["counters"]["reloads_failed"], 1);

    // 4. Inputs stop: degraded (the last good setpoint held), then fallback.
    // The optional inputs may go stale a moment before the ambient; the
    // held setpoint is the last one computed with the ambient still fresh.
    let stop = Instant::now();
    let mut last_fresh = after.clone();
    let deg = loop {
        assert!(stop.elapsed() < Duration::from_secs(5), "no held (degraded) setpoint");
        let Ok(Some(x)) = sub.recv_timeout(Duration::from_millis(100)) else {
            continue;
        };
        let v: Value = serde_json::from_slice(&x.payload().to_bytes()).unwrap();
        let held = v["reasons"]
            .as_array()
            .unwrap()
            .iter()
            .any(|r| r.as_str().unwrap().contains("holding"));
        if held {
            assert_eq!(v["status"], "degraded");
            break v;
        }
        last_fresh = v;
    };
    assert_eq!(
        deg["heating_setpoint_c"], last_fresh["heating_setpoint_c"],
        "held {deg} vs last fresh {last_fresh}"
    );
    assert_eq!(deg["cooling_setpoint_c"], last_fresh["cooling_setpoint_c"]);
    let t_deg = stop.elapsed().as_secs_f64();
    wait_for(&sub, "status fallback", 6, |v| v["status"] == "fallback");
    let t_fb = stop.elapsed().as_secs_f64();
    assert!(
        (0.8..2.5).contains(&t_deg),
        "degraded after {t_deg} s (stale_after_s = 1)"
    );
    assert!(
        (2.5..4.5).contains(&t_fb),
        "fallback after {t_fb} s (stale 1 s + grace 2 s)"
    );

    // 5. SIGTERM: a final "stopped" message, the liveliness token withdrawn.
    let alive = s
        .liveliness()
        .get(Template::ALIVE.key("test-bus"))
        .timeout(Duration::from_secs(2))
        .wait()
        .unwrap();
    assert!(
        alive.recv_timeout(Duration::from_secs(2)).unwrap().is_some(),
        "liveliness token while running"
    );
    // The "stopped" message arrives before the token goes away: both
    // callbacks feed one queue, in the order the session hears them.
    let (tx, order) = std::sync::mpsc::channel::<String>();
    let tx2 = tx.clone();
    let _stop_sub = s
        .declare_subscriber(Template::SETPOINT.key("test-bus"))
        .callback(move |x| {
            let v: Value = serde_json::from_slice(&x.payload().to_bytes()).unwrap_or_default();
            let _ = tx.send(format!("setpoint {}", v["status"].as_str().unwrap_or("?")));
        })
        .wait()
        .unwrap();
    let _alive_sub = s
        .liveliness()
        .declare_subscriber(Template::ALIVE.key("test-bus"))
        .callback(move |x| {
            let _ = tx2.send(format!("token {:?}", x.kind()));
        })
        .wait()
        .unwrap();
    let t_term = Instant::now();
    d.signal("TERM");
    wait_for(&sub, "status stopped", 5, |v| v["status"] == "stopped");
    let mut heard = Vec::new();
    while !heard.iter().any(|h: &String| h.starts_with("token")) {
        assert!(
            t_term.elapsed() < Duration::from_secs(10),
            "no token withdrawal: {heard:?}"
        );
        if let Ok(h) = order.recv_timeout(Duration::from_millis(200)) {
            heard.push(h);
        }
    }
    let stopped_at = heard.iter().position(|h| h == "setpoint stopped");
    let gone_at = heard.iter().position(|h| h.starts_with("token")).unwrap();
    assert!(
        stopped_at.is_some_and(|i| i < gone_at),
        "the token went before the stopped message: {heard:?}"
    );
    assert_eq!(heard[gone_at], "token Delete");
    println!("stop: {heard:?} within {:?} of SIGTERM", t_term.elapsed());
    let code = d.child.wait().unwrap();
    assert!(code.success(), "exit status {code:?}");
    std::thread::sleep(Duration::from_millis(300));
    let alive = s
        .liveliness()
        .get(Template::ALIVE.key("test-bus"))
        .timeout(Duration::from_secs(1))
        .wait()
        .unwrap();
    assert!(
        alive.recv_timeout(Duration::from_secs(2)).ok().flatten().is_none(),
        "token still there after stop"
    );
}

/// A notify socket that nobody reads: its datagram queue fills up within a
/// second (watchdog pings every 50 ms), and then every send to it blocks.
/// The daemon must go on publishing, answer its status, and stop on SIGTERM.
#[test]
fn a_notify_socket_nobody_reads_does_not_stall_the_daemon() {
    // Never read.
    let (mut d, _notify) = start("100000");
    let s = d.session();
    let sub = s.declare_subscriber(Template::SETPOINT.key("test-bus")).wait().unwrap();
    // 3 s: some 60 watchdog pings, far more than the socket queues.
    std::thread::sleep(Duration::from_secs(3));
    d.assert_running();
    while sub.try_recv().ok().flatten().is_some() {}
    let t0 = Instant::now();
    let mut got = 0;
    while t0.elapsed() < Duration::from_secs(2) {
        if let Ok(Some(_)) = sub.recv_timeout(Duration::from_millis(100)) {
            got += 1;
        }
    }
    // period_ms = 200: about 10 in 2 s.
    assert!(
        got >= 5,
        "only {got} setpoints in 2 s with a stalled notify socket\n{}",
        d.log()
    );
    assert!(d.status(&s)["counters"]["publishes"].as_u64().unwrap() > 10);
    let t0 = Instant::now();
    d.terminate();
    assert!(
        t0.elapsed() < Duration::from_secs(5),
        "SIGTERM took {:?} with a stalled notify socket",
        t0.elapsed()
    );
}
