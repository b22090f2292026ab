//! InfluxDB 1.x for the fleet tests and benches: `influxd` (Debian's
//! `influxdb`, installed by `tests/fleet/setup.sh`) started on a temp
//! folder and free loopback ports, queried over the tests' own plain
//! HTTP client (so that the recorder is not checked with its own code).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use super::{SLOW, TempDir, free_port};

/// influxd on a temp folder, its HTTP API on a free loopback port.
pub struct Influxd {
    pub child: Child,
    pub url: String,
    _dir: TempDir,
}

impl Influxd {
    pub fn start() -> Influxd {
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
    pub fn query(&self, db: &str, q: &str) -> Value {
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

pub fn urlencode(s: &str) -> String {
    s.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' => (b as char).to_string(),
            _ => format!("%{b:02X}"),
        })
        .collect()
}

/// GET over plain HTTP/1.0 on loopback (the test's own client, so that it
/// does not check the recorder with the recorder's code).
pub fn http_get(url: &str) -> Option<String> {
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
