//! Scaffolding shared by the tests and benches that start the real daemon
//! binary (`tests/daemon_zenoh.rs`, `tests/daemon_can/`,
//! `benches/daemon_*.rs`): temp folders, a free loopback port, the shipped
//! `config/daemon.toml` edited for a test, the daemon process with its log,
//! a Zenoh client session to it, and its status queryable. Benches include
//! it with `#[path = "../tests/common/mod.rs"] mod common;`.
//!
//! Every wait here has an upper bound ([`SLOW`]) and panics with the
//! daemon's log when it runs out: none of these limits is a measured figure.

#![allow(dead_code)] // each test crate uses a part

pub mod bench;
pub mod fleet;
pub mod influx;
pub mod load;
pub mod python;
pub mod vcan;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use serde_json::Value;
use zenoh::Wait;

pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");
pub const BIN: &str = env!("CARGO_BIN_EXE_hvac-setpoint");

/// The binary under test: this build's, or the one `HVAC_SETPOINT_BIN`
/// names (to run the black-box tests against another build, e.g. to see a
/// test fail on the code before a fix).
pub fn bin() -> PathBuf {
    std::env::var_os("HVAC_SETPOINT_BIN").map_or_else(|| PathBuf::from(BIN), PathBuf::from)
}

/// The binary under test as a command run from the repository folder
/// (where the bundled files' relative paths start).
pub fn bin_at_root() -> Command {
    let mut c = Command::new(bin());
    c.current_dir(ROOT);
    c
}

/// `replay LOG` with the shipped daemon config and `extra` flags, run from
/// the repository folder: (exit code, stdout, stderr).
pub fn replay(log: &Path, extra: &[&str]) -> (i32, String, String) {
    let out = bin_at_root()
        .arg("replay")
        .arg(log)
        .args(["--config", "config/daemon.toml"])
        .args(extra)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A scratch folder path `hvac-{tag}-test-{pid}-{name}` under the temp
/// dir, removed if it was there (not created; kept after the test, for a
/// look at what it wrote).
pub fn scratch(tag: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvac-{tag}-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The binary under test as a command; in the network namespace `netns`
/// (through `ip netns exec`, which execs it: the child is the binary
/// itself) when one is given.
pub fn bin_command(netns: Option<&str>) -> Command {
    match netns {
        None => Command::new(bin()),
        Some(ns) => {
            let mut c = Command::new("ip");
            c.args(["netns", "exec", ns]).arg(bin());
            c
        }
    }
}

/// Edits of the shipped config that move every input to Zenoh, on
/// `bus/{vehicle}/in/{ambient,ghi,passengers,doors}`, with CAN off.
pub fn zenoh_inputs() -> Vec<Edit> {
    let mut e = vec![edit("can.enabled", false)];
    for (input, key) in [
        ("ambient", "ambient"),
        ("irradiance", "ghi"),
        ("passengers", "passengers"),
        ("doors", "doors"),
    ] {
        e.push(edit(format!("inputs.{input}.source"), "zenoh"));
        e.push(edit(
            format!("+inputs.{input}.key"),
            format!("bus/{{vehicle}}/in/{key}"),
        ));
        e.push(edit(format!("-inputs.{input}.message"), ""));
        e.push(edit(format!("-inputs.{input}.signal"), ""));
    }
    e.push(edit("-inputs.irradiance.max_signal", ""));
    e
}

/// Peak resident memory (VmHWM, kB) of a running process.
pub fn peak_rss_kb(pid: u32) -> u64 {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}
/// The test VM emulates the CPU about 10× slower than the host: generous
/// limits for anything that is not itself a measured figure.
pub const SLOW: Duration = Duration::from_secs(30);

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn unix_now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_secs_f64()
}

/// A fresh folder under the temp dir, removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> Self {
        let nanos = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos();
        let dir = std::env::temp_dir().join(format!("hvac-test-{tag}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("create a temp dir");
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One edit of the shipped config: the key's dotted path
/// (`inputs.ambient.tau_s`) and its new value.
pub type Edit = (String, toml::Value);

pub fn edit(path: impl Into<String>, v: impl Into<toml::Value>) -> Edit {
    (path.into(), v.into())
}

/// `config/daemon.toml` as shipped, with absolute paths to the table, the
/// DBC and the baselines file, `vehicle`, Zenoh listening on `tcp/127.0.0.1:{port}` only
/// (nothing to connect to, no scouting), and then `edits`. Every edited key
/// must exist in the shipped file (a renamed key fails here, loudly),
/// unless its path starts with `+` (a new key); the value `""` at a path
/// starting with `-` removes the key.
pub fn shipped_config(vehicle: &str, port: u16, edits: &[Edit]) -> String {
    let text = std::fs::read_to_string(format!("{ROOT}/config/daemon.toml")).unwrap();
    let mut c: toml::Table = text.parse().expect("config/daemon.toml is TOML");
    let base = [
        edit("vehicle", vehicle),
        edit("table", format!("{ROOT}/lookup/default.table")),
        edit("dbc", format!("{ROOT}/config/bus.dbc")),
        edit("baseline.file", format!("{ROOT}/config/baselines.toml")),
        edit("zenoh.listen", vec![format!("tcp/127.0.0.1:{port}")]),
        edit("zenoh.connect", Vec::<String>::new()),
        edit("zenoh.multicast_scouting", false),
    ];
    for (path, v) in base.iter().chain(edits) {
        let (new_key, remove) = (path.starts_with('+'), path.starts_with('-'));
        let path: Vec<&str> = path.trim_start_matches(['+', '-']).split('.').collect();
        let (last, parents) = path.split_last().unwrap();
        let mut t = &mut c;
        for p in parents {
            t = t
                .get_mut(*p)
                .and_then(toml::Value::as_table_mut)
                .unwrap_or_else(|| panic!("config/daemon.toml has no table [{p}]"));
        }
        assert!(
            new_key || t.contains_key(*last),
            "config/daemon.toml has no key {}",
            path.join(".")
        );
        if remove {
            t.remove(*last);
        } else {
            t.insert((*last).to_owned(), v.clone());
        }
    }
    toml::to_string(&c).unwrap()
}

/// A Zenoh peer configuration that connects to the daemon on loopback
/// `port` and nowhere else.
pub fn client_config(port: u16) -> zenoh::Config {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"tcp/127.0.0.1:{port}\"]"))
        .unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c
}

/// The daemon under test: `hvac-setpoint serve` with its own folder,
/// config, Zenoh port and log (its stderr).
pub struct Daemon {
    pub child: Child,
    pub port: u16,
    pub vehicle: String,
    pub config: PathBuf,
    pub log: PathBuf,
    pub dir: TempDir,
}

impl Daemon {
    /// Start the daemon on a config that `config` makes from the folder
    /// and the port (returns the TOML text); `prepare` may add to the
    /// command (environment, stdin), also given the folder.
    pub fn spawn(
        tag: &str,
        vehicle: &str,
        config: impl FnOnce(&Path, u16) -> String,
        prepare: impl FnOnce(&Path, &mut Command),
    ) -> Daemon {
        Daemon::spawn_in(None, tag, vehicle, config, prepare)
    }

    /// [`Daemon::spawn`] in the network namespace `netns` (when given).
    pub fn spawn_in(
        netns: Option<&str>,
        tag: &str,
        vehicle: &str,
        config: impl FnOnce(&Path, u16) -> String,
        prepare: impl FnOnce(&Path, &mut Command),
    ) -> Daemon {
        let dir = TempDir::new(tag);
        let port = free_port();
        let path = dir.0.join("daemon.toml");
        std::fs::write(&path, config(&dir.0, port)).unwrap();
        let log = dir.0.join("daemon.log");
        let mut cmd = bin_command(netns);
        cmd.args(["serve", "--config"])
            .arg(&path)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap());
        prepare(&dir.0, &mut cmd);
        let child = cmd.spawn().expect("start hvac-setpoint serve");
        Daemon {
            child,
            port,
            vehicle: vehicle.to_owned(),
            config: path,
            log,
            dir,
        }
    }

    /// A Zenoh key of this daemon's vehicle: `bus/{vehicle}/{rest}`.
    pub fn key(&self, rest: &str) -> String {
        format!("bus/{}/{rest}", self.vehicle)
    }

    /// The daemon's log so far (for failure messages).
    pub fn log(&self) -> String {
        let text = std::fs::read_to_string(&self.log).unwrap_or_default();
        let lines: Vec<&str> = text.lines().collect();
        let tail = lines[lines.len().saturating_sub(40)..].join("\n");
        format!("--- daemon log {} (last 40 lines) ---\n{tail}\n---", self.log.display())
    }

    pub fn assert_running(&mut self) {
        if let Some(code) = self.child.try_wait().unwrap() {
            panic!("the daemon exited ({code}):\n{}", self.log());
        }
    }

    /// A Zenoh peer connected to the daemon (retried while it starts).
    pub fn session(&mut self) -> zenoh::Session {
        let c = client_config(self.port);
        let t0 = Instant::now();
        loop {
            match zenoh::open(c.clone()).wait() {
                Ok(s) => return s,
                Err(e) => {
                    self.assert_running();
                    assert!(t0.elapsed() < SLOW, "cannot connect to the daemon: {e}\n{}", self.log());
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        }
    }

    /// The daemon's status queryable: latest setpoint and counters.
    pub fn status(&self, s: &zenoh::Session) -> Value {
        let key = self.key("hvac/status");
        let t0 = Instant::now();
        loop {
            let replies = s.get(&key).timeout(Duration::from_secs(10)).wait().unwrap();
            if let Ok(Some(r)) = replies.recv_timeout(Duration::from_secs(10))
                && let Ok(sample) = r.result()
            {
                return serde_json::from_slice(&sample.payload().to_bytes()).expect("status is JSON");
            }
            assert!(
                t0.elapsed() < SLOW,
                "no reply from the status queryable {key} within {SLOW:?}\n{}",
                self.log()
            );
        }
    }

    /// Poll the status queryable until `pred` holds.
    pub fn wait_status(
        &mut self,
        s: &zenoh::Session,
        what: &str,
        limit: Duration,
        pred: impl Fn(&Value) -> bool,
    ) -> Value {
        let t0 = Instant::now();
        loop {
            let st = self.status(s);
            if pred(&st) {
                return st;
            }
            self.assert_running();
            assert!(
                t0.elapsed() < limit,
                "no status where {what} within {limit:?}; last: {}\n{}",
                st["counters"],
                self.log()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Send a signal (`kill -SIG pid`).
    pub fn signal(&self, sig: &str) {
        let pid = self.child.id().to_string();
        assert!(
            Command::new("kill")
                .args([&format!("-{sig}"), &pid])
                .status()
                .unwrap()
                .success(),
            "kill -{sig} {pid}"
        );
    }

    /// SIGTERM: the daemon stops cleanly (exit status 0).
    pub fn terminate(&mut self) {
        self.signal("TERM");
        let t0 = Instant::now();
        while self.child.try_wait().unwrap().is_none() {
            assert!(
                t0.elapsed() < SLOW,
                "the daemon did not stop on SIGTERM\n{}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(50));
        }
        let code = self.child.wait().unwrap();
        assert!(code.success(), "daemon exit status {code}\n{}", self.log());
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A counter from a status reply.
pub fn counter(st: &Value, name: &str) -> u64 {
    st["counters"][name]
        .as_u64()
        .unwrap_or_else(|| panic!("no counter {name} in {}", st["counters"]))
}

/// A number at `path` in a JSON value (panics naming the path).
pub fn f(v: &Value, path: &[&str]) -> f64 {
    let mut x = v;
    for p in path {
        x = &x[*p];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{} is not a number in {v}", path.join(".")))
}

/// The `p` quantile (0..=1) of sorted values, nearest rank.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}
