//! `fleet record` into a real InfluxDB 1.x (`influxd` started here on a
//! temp folder and free loopback ports): two bus daemons in client mode →
//! `fleet router` → `fleet record`, the router killed and started again
//! mid-stream. Queried back: every message of each bus once (sequence
//! numbers 1..=the final "stopped" one, none missing, none twice, those
//! published while the router was down among them), each point's time the
//! sample's source timestamp as a subscriber of its own heard it.
//! Needs `--features fleet-tests` (and influxd: `tests/fleet/setup.sh`).

mod common;

use hvac_setpoint::wire::Template;
use std::collections::{BTreeMap, HashMap};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::fleet::{Router, bus_daemon, client};
use common::influx::Influxd;
use common::{SLOW, bin, edit, free_port};
use serde_json::Value;
use zenoh::Wait;

const A: &str = "bus-4201";
const B: &str = "bus-4202";

#[test]
fn setpoints_of_two_buses_land_once_with_their_source_times_across_a_router_restart() {
    let influx = Influxd::start();
    let port = free_port();
    let mut router = Router::start_on(port, &[]);
    let ep = router.endpoint.clone();
    let fast = [edit("output.period_ms", 200)];
    let mut a = bus_daemon(A, &ep, &fast);
    let mut b = bus_daemon(B, &ep, &fast);

    // The test's own subscriber: (vehicle, seq) → source time (ns).
    let heard: Arc<Mutex<HashMap<(String, u64), u64>>> = Arc::default();
    let reference = client(&ep, None).unwrap();
    let h = heard.clone();
    let _ref_sub = reference
        .declare_subscriber(Template::SETPOINT.all())
        .callback(move |s| {
            let v: Value = serde_json::from_slice(&s.payload().to_bytes()).unwrap_or_default();
            if let (Some(vehicle), Some(seq), Some(t)) = (v["vehicle"].as_str(), v["seq"].as_u64(), s.timestamp()) {
                h.lock()
                    .unwrap()
                    .insert((vehicle.to_owned(), seq), t.get_time().as_nanos());
            }
        })
        .wait()
        .unwrap();

    let mut rec = Command::new(bin())
        .args([
            "fleet",
            "record",
            "--influx",
            &influx.url,
            "--db",
            "fleet",
            "--connect",
            &ep,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(4));

    // The router goes away for 3 s and comes back on the same port.
    router.kill();
    let down_at = Instant::now();
    let before = heard.lock().unwrap().len();
    std::thread::sleep(Duration::from_secs(3));
    let _router2 = Router::start_on(port, &[]);
    println!("router down for {:?}", down_at.elapsed());
    std::thread::sleep(Duration::from_secs(6));
    a.terminate();
    b.terminate();
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        Command::new("kill")
            .args(["-TERM", &rec.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let mut tally = String::new();
    BufReader::new(rec.stdout.take().unwrap())
        .read_line(&mut tally)
        .unwrap();
    assert!(rec.wait().unwrap().success());
    let tally: Value = serde_json::from_str(&tally).expect("the recorder's tally");
    println!("recorder: {tally}");

    let r = influx.query("fleet", "SELECT seq, status, vehicle FROM setpoint");
    let values = r["results"][0]["series"][0]["values"]
        .as_array()
        .unwrap_or_else(|| panic!("{r}"));
    let mut per_bus: BTreeMap<String, Vec<(u64, u64, String)>> = BTreeMap::new();
    for v in values {
        let (t, seq, status, vehicle) = (
            v[0].as_u64().unwrap(),
            v[1].as_u64().unwrap(),
            v[2].as_str().unwrap(),
            v[3].as_str().unwrap(),
        );
        per_bus
            .entry(vehicle.to_owned())
            .or_default()
            .push((seq, t, status.to_owned()));
    }
    let heard = heard.lock().unwrap();
    let mut compared = 0;
    for v in [A, B] {
        let mut rows = per_bus.remove(v).unwrap_or_else(|| panic!("no points of {v}"));
        rows.sort();
        let seqs: Vec<u64> = rows.iter().map(|r| r.0).collect();
        let last = *seqs.last().unwrap();
        assert_eq!(seqs, (1..=last).collect::<Vec<_>>(), "{v}: every message once");
        assert_eq!(
            rows.last().unwrap().2,
            "stopped",
            "{v}: the last one is the stopped message"
        );
        let missed_live: Vec<u64> = seqs
            .iter()
            .copied()
            .filter(|s| !heard.contains_key(&(v.to_owned(), *s)))
            .collect();
        for (seq, t, _) in &rows {
            if let Some(t_ref) = heard.get(&(v.to_owned(), *seq)) {
                assert_eq!(t, t_ref, "{v} seq {seq}: point time vs source timestamp");
                compared += 1;
            }
        }
        println!(
            "{v}: {} messages in InfluxDB, seq 1..={last}; {} of them the live subscriber missed (router down), recovered",
            seqs.len(),
            missed_live.len()
        );
        assert!(
            !missed_live.is_empty(),
            "{v}: the router restart lost nothing at the live subscriber?"
        );
    }
    assert!(per_bus.is_empty(), "points of other buses: {per_bus:?}");
    println!("{compared} point times equal to their source timestamps; {before} heard before the restart");
    assert_eq!(tally["dropped"], 0);
    assert_eq!(tally["rejected"], 0);
    assert_eq!(tally["unflushed"], 0);
}

/// A setpoint message of `vehicle` (the fields the recorder stores).
fn message(vehicle: &str, seq: u64) -> Vec<u8> {
    serde_json::json!({
        "schema": "hvac-setpoint/setpoint/1", "vehicle": vehicle, "seq": seq,
        "time_unix_s": 1_700_000_000.0 + seq as f64, "status": "ok", "mode": "heating",
        "heating_setpoint_c": 20.0, "cooling_setpoint_c": 26.0, "t_cab_target_c": 20.0,
        "t_cab_measured_c": 21.0, "p_tot_w": 3000.0, "p_baseline_w": 4000.0,
    })
    .to_string()
    .into_bytes()
}

/// `fleet record` into `influx` (database `db`) behind `ep`, with `more`
/// arguments; its stdout piped.
fn record(influx: &str, db: &str, ep: &str, more: &[&str]) -> Child {
    Command::new(bin())
        .args(["fleet", "record", "--influx", influx, "--db", db, "--connect", ep])
        .args(more)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap()
}

/// Signal `sig` to the recorder; its exit status and its tally (null when
/// it printed none).
fn stop(mut rec: Child, sig: &str) -> (std::process::ExitStatus, Value) {
    assert!(
        Command::new("kill")
            .args([&format!("-{sig}"), &rec.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let mut tally = String::new();
    let _ = BufReader::new(rec.stdout.take().unwrap()).read_line(&mut tally);
    let status = rec.wait().unwrap();
    (status, serde_json::from_str(&tally).unwrap_or_default())
}

/// Publish `seqs` of `vehicle` on `s`, `gap` apart.
fn publish(s: &zenoh::Session, vehicle: &str, seqs: std::ops::RangeInclusive<u64>, gap: Duration) {
    let key = Template::SETPOINT.key(vehicle);
    for seq in seqs {
        s.put(&key, message(vehicle, seq)).wait().unwrap();
        std::thread::sleep(gap);
    }
}

/// The seqs of `vehicle` stored in `db`.
fn stored(influx: &Influxd, db: &str, vehicle: &str) -> Vec<u64> {
    let r = influx.query(db, &format!("SELECT seq FROM setpoint WHERE vehicle = '{vehicle}'"));
    let mut seqs: Vec<u64> = r["results"][0]["series"][0]["values"]
        .as_array()
        .map(|v| v.iter().filter_map(|x| x[1].as_u64()).collect())
        .unwrap_or_default();
    seqs.sort();
    seqs
}

#[test]
fn a_database_dropped_under_the_recorder_is_created_again_and_nothing_is_lost() {
    let influx = Influxd::start();
    let router = Router::start(&[]);
    let rec = record(&influx.url, "fleet", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    publish(&s, A, 1..=10, Duration::from_millis(50));
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(stored(&influx, "fleet", A), (1..=10).collect::<Vec<_>>());
    influx.query("fleet", "DROP DATABASE fleet");
    publish(&s, A, 11..=40, Duration::from_millis(50));
    std::thread::sleep(Duration::from_secs(2));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {tally}");
    assert_eq!(
        stored(&influx, "fleet", A),
        (11..=40).collect::<Vec<_>>(),
        "every point after the drop: {tally}"
    );
    assert_eq!(tally["rejected"], 0, "{tally}");
    assert_eq!(tally["written"], 40, "{tally}");
    assert!(status.success(), "{status}");
}

#[test]
fn sighup_stops_the_recorder_like_sigterm_with_its_tally() {
    let influx = Influxd::start();
    let router = Router::start(&[]);
    let rec = record(&influx.url, "hup", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    publish(&s, A, 1..=20, Duration::from_millis(10));
    let (status, tally) = stop(rec, "HUP");
    println!("recorder after SIGHUP: {status} {tally}");
    assert!(status.success(), "exit status {status} on SIGHUP");
    assert_eq!(tally["written"], 20, "{tally}");
    assert_eq!(stored(&influx, "hup", A), (1..=20).collect::<Vec<_>>());
}

#[test]
fn the_recorder_does_not_exit_0_with_points_it_could_not_write() {
    let router = Router::start(&[]);
    // Nothing listens there.
    let influx = format!("http://127.0.0.1:{}", free_port());
    let rec = record(&influx, "none", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    publish(&s, A, 1..=5, Duration::from_millis(10));
    std::thread::sleep(Duration::from_millis(500));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder with InfluxDB away: {status} {tally}");
    assert_eq!(tally["unflushed"], 5, "{tally}");
    assert!(!status.success(), "exit status {status} with 5 points never written");
}

/// A stand-in for InfluxDB on a free loopback port: `CREATE DATABASE`
/// answered 200; writes answered by `answers` in turn (status, body), then
/// 204; every write's body kept.
struct FakeInflux {
    url: String,
    writes: Writes,
    creates: Arc<Mutex<u32>>,
}

/// The writes a [`FakeInflux`] answered: status, body.
type Writes = Arc<Mutex<Vec<(u16, String)>>>;

impl FakeInflux {
    fn start(answers: Vec<(u16, &'static str)>) -> FakeInflux {
        use std::io::{Read, Write};
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let url = format!("http://{}", l.local_addr().unwrap());
        let (writes, creates): (Writes, Arc<Mutex<u32>>) = Default::default();
        let (w, c) = (writes.clone(), creates.clone());
        std::thread::spawn(move || {
            let mut answers = answers.into_iter();
            for conn in l.incoming() {
                let Ok(mut conn) = conn else { break };
                conn.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
                let mut req = Vec::new();
                let mut buf = [0u8; 4096];
                // The head, then Content-Length bytes of body.
                let (head, body) = loop {
                    let Ok(n) = conn.read(&mut buf) else {
                        break (String::new(), String::new());
                    };
                    if n == 0 {
                        break (String::new(), String::new());
                    }
                    req.extend_from_slice(&buf[..n]);
                    let text = String::from_utf8_lossy(&req).into_owned();
                    if let Some((head, body)) = text.split_once("\r\n\r\n") {
                        let len: usize = head
                            .lines()
                            .find_map(|l| {
                                let (k, v) = l.split_once(':')?;
                                k.eq_ignore_ascii_case("content-length")
                                    .then(|| v.trim().parse().ok())?
                            })
                            .unwrap_or(0);
                        if body.len() >= len {
                            break (head.to_owned(), body.to_owned());
                        }
                    }
                };
                let (status, answer) = if head.starts_with("POST /query") {
                    *c.lock().unwrap() += 1;
                    (200, "{\"results\":[{\"statement_id\":0}]}")
                } else {
                    answers.next().unwrap_or((204, ""))
                };
                if head.starts_with("POST /write") {
                    w.lock().unwrap().push((status, body));
                }
                let _ = write!(
                    conn,
                    "HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{answer}",
                    answer.len()
                );
            }
        });
        FakeInflux { url, writes, creates }
    }
}

#[test]
fn busy_and_failing_influx_answers_are_retried_and_a_missing_database_is_created_again() {
    let fake = FakeInflux::start(vec![
        (429, "{\"error\":\"too many requests\"}"),
        (503, "{\"error\":\"overloaded\"}"),
        (404, "{\"error\":\"database not found: \\\"fake\\\"\"}"),
    ]);
    let router = Router::start(&[]);
    let rec = record(&fake.url, "fake", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    publish(&s, A, 1..=10, Duration::from_millis(10));
    std::thread::sleep(Duration::from_secs(3));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {status} {tally}");
    let writes = fake.writes.lock().unwrap().clone();
    let statuses: Vec<u16> = writes.iter().map(|w| w.0).collect();
    println!(
        "writes answered {statuses:?}; {} CREATE DATABASE",
        fake.creates.lock().unwrap()
    );
    assert_eq!(tally["written"], 10, "{tally}");
    assert_eq!(tally["rejected"], 0, "{tally}");
    assert!(tally["retries"].as_u64().unwrap() >= 3, "{tally}");
    assert_eq!(*fake.creates.lock().unwrap(), 2, "created at start and after the 404");
    let ok: usize = writes.iter().filter(|w| w.0 == 204).map(|w| w.1.lines().count()).sum();
    assert_eq!(ok, 10, "every point written once: {writes:?}");
    assert!(status.success(), "{status}");
}

#[test]
fn a_vehicle_influx_cannot_tag_does_not_spoil_the_batch() {
    let influx = Influxd::start();
    let router = Router::start(&[]);
    let rec = record(&influx.url, "tags", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    // Both in one batch (well within its 200 ms).
    publish(&s, "bus\\", 1..=1, Duration::ZERO);
    publish(&s, A, 1..=7, Duration::ZERO);
    std::thread::sleep(Duration::from_secs(1));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {status} {tally}");
    assert_eq!(stored(&influx, "tags", A), (1..=7).collect::<Vec<_>>());
    assert_eq!(tally["written"], 7, "{tally}");
    assert_eq!(tally["rejected"], 0, "{tally}");
    assert_eq!(tally["bad"], 1, "the message of a vehicle id no tag can carry: {tally}");
}

#[test]
fn bad_sizes_and_urls_are_refused_before_anything_starts() {
    for (args, what) in [
        (
            &["--influx", "http://127.0.0.1:1", "--buffer-points", "0"][..],
            "--buffer-points",
        ),
        (&["--influx", "http://[::1"][..], "--influx"),
        (&["--influx", "http://"][..], "--influx"),
    ] {
        let t0 = Instant::now();
        let mut child = Command::new(bin())
            .args(["fleet", "record", "--connect", "tcp/127.0.0.1:1"])
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        while child.try_wait().unwrap().is_none() {
            if t0.elapsed() > Duration::from_secs(10) {
                let _ = child.kill();
                panic!("fleet record {args:?} still running after 10 s");
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        println!("{args:?}: {err}");
        assert!(!out.status.success(), "{args:?} accepted");
        assert!(err.contains(what), "{args:?}: the error names {what}: {err}");
    }
}

#[test]
fn two_daemons_with_one_vehicle_id_are_counted_in_the_tally() {
    let fake = FakeInflux::start(Vec::new());
    let router = Router::start(&[]);
    let _a1 = bus_daemon(A, &router.endpoint, &[]);
    let _a2 = bus_daemon(A, &router.endpoint, &[]);
    let _b = bus_daemon(B, &router.endpoint, &[]);
    let rec = record(&fake.url, "fake", &router.endpoint, &[]);
    std::thread::sleep(Duration::from_secs(6));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {status} {tally}");
    assert_eq!(tally["shared_vehicle_ids"], 1, "{A} published twice, {B} once: {tally}");
    assert!(tally["written"].as_u64().unwrap() > 0, "{tally}");
    assert!(status.success(), "{status}");
}

#[test]
fn a_batch_stored_in_part_counts_what_was_stored() {
    let fake = FakeInflux::start(vec![(
        400,
        "{\"error\":\"partial write: field type conflict: input field \\\"seq\\\" on measurement \\\"setpoint\\\" is type float, already exists as type integer dropped=2\"}",
    )]);
    let router = Router::start(&[]);
    let rec = record(&fake.url, "fake", &router.endpoint, &[]);
    let s = client(&router.endpoint, None).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    // One batch (well within its 200 ms).
    publish(&s, A, 1..=10, Duration::ZERO);
    std::thread::sleep(Duration::from_secs(1));
    publish(&s, A, 11..=12, Duration::ZERO);
    std::thread::sleep(Duration::from_secs(1));
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {status} {tally}");
    let batches: Vec<usize> = fake
        .writes
        .lock()
        .unwrap()
        .iter()
        .map(|w| w.1.lines().count())
        .collect();
    assert_eq!(batches, [10, 2], "{tally}");
    assert_eq!(tally["rejected"], 2, "InfluxDB said dropped=2: {tally}");
    assert_eq!(tally["written"], 10, "8 of the first batch, 2 of the second: {tally}");
}

#[test]
fn the_recorder_waits_for_a_router_that_is_not_up_yet() {
    let fake = FakeInflux::start(Vec::new());
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let mut rec = record(&fake.url, "fake", &ep, &[]);
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        rec.try_wait().unwrap().is_none(),
        "fleet record gave up on a router that is not up yet: {:?}",
        rec.try_wait()
    );
    let _router = Router::start_on(port, &[]);
    let s = client(&ep, None).unwrap();
    // The recorder's backoff is at most 10 s; then it subscribes.
    let t0 = Instant::now();
    let mut seq = 0;
    while fake.writes.lock().unwrap().is_empty() {
        assert!(t0.elapsed() < SLOW, "nothing recorded once the router was up");
        seq += 1;
        publish(&s, A, seq..=seq, Duration::from_millis(300));
    }
    println!("recording {:?} after the router came up", t0.elapsed());
    let (status, tally) = stop(rec, "TERM");
    println!("recorder: {status} {tally}");
    assert!(tally["written"].as_u64().unwrap() >= 1, "{tally}");
    assert!(status.success(), "{status}");
}
