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
use common::{SLOW, TempDir, bin, edit, free_port};
use serde_json::Value;
use zenoh::Wait;

const A: &str = "bus-4201";
const B: &str = "bus-4202";

/// influxd on a temp folder, its HTTP API on a free loopback port.
struct Influxd {
    child: Child,
    url: String,
    _dir: TempDir,
}

impl Influxd {
    fn start() -> Influxd {
        let dir = TempDir::new("influxd");
        let (http, rpc) = (free_port(), free_port());
        let d = dir.0.display();
        let conf = format!(
            "reporting-disabled = true\nbind-address = \"127.0.0.1:{rpc}\"\n\
[meta]\n  dir = \"{d}/meta\"\n\
[data]\n  dir = \"{d}/data\"\n  wal-dir = \"{d}/wal\"\n  query-log-enabled = false\n\
[http]\n  enabled = true\n  bind-address = \"127.0.0.1:{http}\"\n  log-enabled = false\n\
[monitor]\n  store-enabled = false\n\
[continuous_queries]\n  enabled = false\n\
[subscriber]\n  enabled = false\n"
        );
        let path = dir.0.join("influxdb.conf");
        std::fs::write(&path, conf).unwrap();
        let child = Command::new("influxd")
            .arg("-config")
            .arg(&path)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(dir.0.join("influxd.log")).unwrap())
            .spawn()
            .expect("influxd on the PATH (tests/fleet/setup.sh installs it)");
        let i = Influxd {
            child,
            url: format!("http://127.0.0.1:{http}"),
            _dir: dir,
        };
        let t0 = Instant::now();
        while http_get(&format!("{}/ping", i.url)).is_none() {
            assert!(t0.elapsed() < SLOW, "influxd did not answer /ping");
            std::thread::sleep(Duration::from_millis(100));
        }
        i
    }

    /// A query's JSON answer, times in ns since the epoch.
    fn query(&self, db: &str, q: &str) -> Value {
        let url = format!("{}/query?db={db}&epoch=ns&q={}", self.url, urlencode(q));
        serde_json::from_str(&http_get(&url).expect("an answer to the query")).unwrap()
    }
}

impl Drop for Influxd {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// GET over plain HTTP/1.0 on loopback (the test's own client, so that it
/// does not check the recorder with the recorder's code).
fn http_get(url: &str) -> Option<String> {
    use std::io::{Read, Write};
    let rest = url.strip_prefix("http://")?;
    let (host, path) = rest.split_at(rest.find('/')?);
    let mut c = std::net::TcpStream::connect(host).ok()?;
    c.set_read_timeout(Some(Duration::from_secs(10))).ok()?;
    write!(c, "GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n").ok()?;
    let mut text = String::new();
    c.read_to_string(&mut text).ok()?;
    let (head, body) = text.split_once("\r\n\r\n")?;
    head.split(' ').nth(1)?.starts_with('2').then(|| body.to_owned())
}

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
