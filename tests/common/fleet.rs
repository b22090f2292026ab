//! Scaffolding of the fleet tests (`tests/fleet_*.rs`): a `fleet router`
//! process on a free loopback port, a bus daemon in client mode behind it
//! fed AMB frames on its stdin, and a `fleet watch --json` process whose
//! lines a thread collects.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde_json::Value;

use super::{Daemon, ROOT, SLOW, TempDir, bin_command, edit, free_port, shipped_config};

/// An AMB frame as a candump line: cab interior 21.0 °C (SPN 170, bytes
/// 2–3: 0x24C0 × 0.03125 − 273), ambient 5.5 °C (SPN 171, bytes 4–5:
/// 0x22D0 × 0.03125 − 273).
pub const AMB_CAB_21_LINE: &[u8] = b"(1700000000.000000) vcan0 18FEF517#FFC024D022FFFFFF\n";

/// `hvac-setpoint fleet router` on a free loopback port.
pub struct Router {
    pub child: Child,
    pub endpoint: String,
    pub log: PathBuf,
    _dir: TempDir,
}

impl Router {
    /// A router with `args` (e.g. `--config FILE`), run from the repository
    /// folder (the shipped config's relative paths), on `port`.
    pub fn start_on(port: u16, args: &[&str]) -> Router {
        Router::start_in(None, &format!("tcp/127.0.0.1:{port}"), args)
    }

    /// A router listening on `endpoint`, in the network namespace `netns`
    /// when given.
    pub fn start_in(netns: Option<&str>, endpoint: &str, args: &[&str]) -> Router {
        let dir = TempDir::new("router");
        let endpoint = endpoint.to_owned();
        let log = dir.0.join("router.log");
        let child = bin_command(netns)
            .current_dir(ROOT)
            .args(["fleet", "router", "--listen", &endpoint])
            .args(args)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .expect("start hvac-setpoint fleet router");
        let r = Router {
            child,
            endpoint,
            log,
            _dir: dir,
        };
        r.wait_ready();
        r
    }

    pub fn start(args: &[&str]) -> Router {
        Router::start_on(free_port(), args)
    }

    fn wait_ready(&self) {
        let t0 = Instant::now();
        while !std::fs::read_to_string(&self.log)
            .unwrap_or_default()
            .contains("router ready")
        {
            assert!(t0.elapsed() < SLOW, "the router did not start:\n{}", self.log());
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Eclipse Zenoh's own router, `zenohd` at `path` (not built here:
    /// `cargo install zenohd`), with the JSON5 `config`, on `port`;
    /// ready once it accepts a connection (it logs no line of its own
    /// for that).
    pub fn start_zenohd(path: &str, port: u16, config: &str) -> Router {
        let dir = TempDir::new("zenohd");
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let log = dir.0.join("zenohd.log");
        let child = std::process::Command::new(path)
            .args(["--config", config, "--listen", &endpoint, "--no-multicast-scouting"])
            .env("RUST_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("start {path}: {e}"));
        let t0 = Instant::now();
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(t0.elapsed() < SLOW, "zenohd did not listen on {endpoint}");
            std::thread::sleep(Duration::from_millis(50));
        }
        Router {
            child,
            endpoint,
            log,
            _dir: dir,
        }
    }

    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// SIGKILL and wait.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Router {
    fn drop(&mut self) {
        self.kill();
    }
}

/// A bus daemon (the shipped config, stdin CAN source) in client mode
/// behind `router`, with `more` edits; its stdin is fed AMB frames every
/// 500 ms by a thread until the daemon goes.
pub fn bus_daemon(vehicle: &str, router: &str, more: &[super::Edit]) -> Daemon {
    bus_daemon_in(None, vehicle, router, more)
}

/// [`bus_daemon`] in the network namespace `netns` (when given).
pub fn bus_daemon_in(netns: Option<&str>, vehicle: &str, router: &str, more: &[super::Edit]) -> Daemon {
    let mut edits = vec![
        edit("can.interface", "-"),
        edit("zenoh.mode", "client"),
        edit("zenoh.listen", Vec::<String>::new()),
        edit("zenoh.connect", vec![router.to_owned()]),
    ];
    edits.extend_from_slice(more);
    let mut d = Daemon::spawn_in(
        netns,
        &format!("fleet-{vehicle}"),
        vehicle,
        |_, port| shipped_config(vehicle, port, &edits),
        |_, cmd| {
            cmd.stdin(Stdio::piped());
        },
    );
    let stdin = d.child.stdin.take().unwrap();
    feed(stdin);
    d
}

fn feed(mut stdin: ChildStdin) {
    std::thread::spawn(move || {
        while stdin.write_all(AMB_CAB_21_LINE).is_ok() {
            std::thread::sleep(Duration::from_millis(500));
        }
    });
}

/// `hvac-setpoint fleet watch --json` with `args`; its lines, parsed.
pub struct Watch {
    pub child: Child,
    pub lines: mpsc::Receiver<Value>,
    pub seen: Vec<Value>,
}

impl Watch {
    pub fn start(args: &[&str]) -> Watch {
        Watch::start_in(None, args)
    }

    /// [`Watch::start`] in the network namespace `netns` (when given).
    pub fn start_in(netns: Option<&str>, args: &[&str]) -> Watch {
        let mut child = bin_command(netns)
            .current_dir(ROOT)
            .args(["fleet", "watch", "--json"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start hvac-setpoint fleet watch");
        let out = BufReader::new(child.stdout.take().unwrap());
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in out.lines() {
                let Ok(line) = line else { break };
                let v: Value = serde_json::from_str(&line).unwrap_or_else(|e| panic!("not JSON ({e}): {line}"));
                if tx.send(v).is_err() {
                    break;
                }
            }
        });
        Watch {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// The first line from now on where `pred` holds (every line read is
    /// kept in `seen`).
    pub fn wait_for(&mut self, what: &str, limit: Duration, pred: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        loop {
            let left = limit.saturating_sub(t0.elapsed());
            assert!(
                !left.is_zero(),
                "no watch line where {what} within {limit:?}; last lines: {:?}",
                &self.seen[self.seen.len().saturating_sub(5)..]
            );
            if let Ok(v) = self.lines.recv_timeout(left.min(Duration::from_millis(200))) {
                self.seen.push(v.clone());
                if pred(&v) {
                    return v;
                }
            }
        }
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A Zenoh client session to `endpoint` from a shipped JSON5 file (or the
/// defaults), connecting there only.
pub fn client(endpoint: &str, file: Option<&str>) -> zenoh::Result<zenoh::Session> {
    use zenoh::Wait;
    let mut c = match file {
        Some(f) => zenoh::Config::from_file(format!("{ROOT}/{f}")).expect("the shipped client config loads"),
        None => zenoh::Config::default(),
    };
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
        .unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    zenoh::open(c).wait()
}
