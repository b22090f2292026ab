//! The systemd unit under a real systemd (issue 16): this binary runs
//! inside the systemd test VM (`tests/vm/run-systemd.sh`), after the
//! README's install steps ran there as written (`IFACE=vcan0`), and checks
//! what an integrator relies on: the service active with READY and STATUS,
//! a dynamic user, the hardening in force, the 1 MiB CAN queue the sysctl
//! allows, setpoints on Zenoh from frames played with `canplayer`,
//! `systemctl reload` with a good and a bad config, the watchdog
//! restarting a frozen daemon, a clean `systemctl stop`, a journal without
//! colour codes, and `80-can0.network` matched by networkd.
//!
//! Outside that VM it fails at once (`IN_SYSTEMD_VM` unset).

use hvac_setpoint::wire::Template;
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

const UNIT: &str = "hvac-setpoint";
const CONFIG: &str = "/etc/hvac-setpoint/daemon.toml";
const ROOT: &str = env!("CARGO_MANIFEST_DIR");
/// WatchdogSec and RestartSec of systemd/hvac-setpoint.service.
const WATCHDOG_S: f64 = 10.0;
const RESTART_S: f64 = 2.0;

fn report(line: &str) {
    eprintln!("systemd_unit: {line}");
}

/// Run a command; its stdout (panics with stderr if it fails and `must`).
fn sh(cmd: &str, args: &[&str], must: bool) -> (bool, String) {
    let out = Command::new(cmd)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd}: {e}"));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    if must && !out.status.success() {
        panic!(
            "{cmd} {args:?} failed ({}): {}{}",
            out.status,
            text,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    (out.status.success(), text)
}

fn prop(name: &str) -> String {
    sh("systemctl", &["show", "-p", name, "--value", UNIT], true)
        .1
        .trim()
        .to_string()
}

fn journal() -> String {
    sh("journalctl", &["-u", UNIT, "-o", "cat", "--no-pager"], true).1
}

fn wait_until(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) -> Duration {
    let t0 = Instant::now();
    while !ok() {
        assert!(
            t0.elapsed() < limit,
            "no {what} within {limit:?}; journal:\n{}",
            tail(&journal(), 30)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    t0.elapsed()
}

fn tail(text: &str, n: usize) -> String {
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}

fn main_pid() -> u32 {
    prop("MainPID").parse().unwrap()
}

/// Real uid and gid of a process.
fn ids(pid: u32) -> (u32, u32) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap();
    let field = |k: &str| -> u32 {
        status
            .lines()
            .find_map(|l| l.strip_prefix(k))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {k} in /proc/{pid}/status"))
    };
    (field("Uid:"), field("Gid:"))
}

fn zenoh_session() -> zenoh::Session {
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", "[\"tcp/127.0.0.1:7447\"]").unwrap();
    c.insert_json5("listen/endpoints", "[]").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    zenoh::open(c).wait().expect("a Zenoh session to the daemon")
}

fn status(s: &zenoh::Session) -> Value {
    for _ in 0..50 {
        let replies = s
            .get(Template::STATUS.key("bus-4201"))
            .timeout(Duration::from_secs(5))
            .wait()
            .unwrap();
        if let Ok(Some(r)) = replies.recv_timeout(Duration::from_secs(5))
            && let Ok(sample) = r.result()
        {
            return serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
        }
    }
    panic!("no status reply");
}

/// Refuse to run outside the systemd test VM.
fn assert_in_systemd_vm() {
    assert!(
        std::env::var_os("IN_SYSTEMD_VM").is_some(),
        "this test runs inside the systemd test VM: bash tests/vm/run-systemd.sh <this binary>"
    );
}

/// networkd brought vcan0 up; the unit went active (READY) and, with no
/// input yet, reports the fallback in its STATUS.
fn wait_active_in_fallback(boot: Instant) {
    // networkd made vcan0 from the shipped .netdev and brought it up.
    wait_until("vcan0 up (systemd-networkd)", Duration::from_secs(30), || {
        sh("ip", &["-o", "link", "show", "vcan0"], false).1.contains(",UP")
    });
    // Active, READY sent (Type=notify), no input yet: the fallback.
    wait_until("the unit active", Duration::from_secs(60), || {
        prop("ActiveState") == "active"
    });
    let t_ready = boot.elapsed();
    wait_until("STATUS=fallback…", Duration::from_secs(30), || {
        prop("StatusText").starts_with("fallback")
    });
    report(&format!(
        "active {:.1} s after the tests began; StatusText {:?}",
        t_ready.as_secs_f64(),
        prop("StatusText")
    ));
}

/// The main process runs as a dynamic user, never root; returns its pid,
/// uid and gid.
fn check_dynamic_user() -> (u32, u32, u32) {
    // A dynamic user, never root.
    let pid = main_pid();
    let (uid, gid) = ids(pid);
    assert!((61184..=65519).contains(&uid), "uid {uid} is no DynamicUser uid");
    (pid, uid, gid)
}

/// The hardening is in force: a low exposure level, and the service can
/// write its own /tmp but nothing outside it.
fn check_hardening(pid: u32, uid: u32, gid: u32) {
    // Hardening in force.
    let (_, security) = sh(
        "systemd-analyze",
        &["security", &format!("{UNIT}.service"), "--no-pager"],
        false,
    );
    let exposure: f64 = security
        .lines()
        .find_map(|l| l.split("Overall exposure level for hvac-setpoint.service:").nth(1))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no exposure level in:\n{security}"));
    assert!(
        exposure <= 2.0,
        "systemd-analyze security exposure {exposure} > 2.0:\n{security}"
    );
    let try_write = |path: &str| {
        Command::new("nsenter")
            .args([
                "-t",
                &pid.to_string(),
                "-m",
                "-S",
                &uid.to_string(),
                "-G",
                &gid.to_string(),
                "--",
            ])
            .args(["/bin/sh", "-c", &format!("echo probe > {path}")])
            .output()
            .unwrap()
            .status
            .success()
    };
    assert!(
        try_write("/tmp/probe"),
        "the service's own /tmp must be writable (else this probe proves nothing)"
    );
    for path in [
        "/etc/hvac-setpoint/probe",
        "/usr/local/share/hvac-setpoint/probe",
        "/var/probe",
        "/root/probe",
    ] {
        assert!(!try_write(path), "the service could write {path}");
    }
    report(&format!("uid {uid}, exposure {exposure}, writes outside /tmp refused"));
}

/// The sysctl took: the CAN socket got the 1 MiB receive queue it asked for.
fn check_can_queue() {
    // The sysctl took: the socket got the 1 MiB it asked for (the kernel
    // reports twice the request).
    wait_until("the CAN socket open", Duration::from_secs(30), || {
        journal().contains("CAN interface open")
    });
    let j = journal();
    assert!(
        j.lines()
            .any(|l| l.contains("CAN receive queue") && l.contains("bytes=2097152")),
        "the CAN queue:\n{}",
        tail(&j, 20)
    );
}

/// Frames of the log's first 20 s played with canplayer move the
/// setpoints (a non-fallback one with an ambient) and the STATUS.
fn check_frames_move_setpoints(sub: &zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>) {
    let log = std::env::temp_dir().join("first-stop.log");
    let day = std::fs::read_to_string(format!("{ROOT}/data/service-day.log")).unwrap();
    let t0: f64 = day[1..day.find(')').unwrap()].parse().unwrap();
    let first: Vec<&str> = day
        .lines()
        .take_while(|l| l[1..l.find(')').unwrap()].parse::<f64>().unwrap() < t0 + 20.0)
        .collect();
    std::fs::write(&log, first.join("\n") + "\n").unwrap();
    let play = Instant::now();
    sh("canplayer", &["-I", log.to_str().unwrap()], true);
    let from_frames = loop {
        assert!(
            play.elapsed() < Duration::from_secs(60),
            "no setpoint from the frames played"
        );
        if let Ok(Some(sample)) = sub.recv_timeout(Duration::from_millis(500)) {
            let v: Value = serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
            if v["status"] != "fallback" && v["inputs"]["t_amb_c"]["value"].is_number() {
                break v;
            }
        }
    };
    wait_until("STATUS from the frames", Duration::from_secs(10), || {
        !prop("StatusText").starts_with("fallback")
    });
    report(&format!(
        "{} frames played: setpoint {} (T∞ {}), StatusText {:?}",
        first.len(),
        from_frames["status"],
        from_frames["inputs"]["t_amb_c"]["value"],
        prop("StatusText")
    ));
}

/// Reloads: a good config applies, a bad one is refused with the service
/// still active, and the counters say so.
fn check_reloads(s: &zenoh::Session) {
    // Reloads: a good config applies, a bad one is refused and the
    // service stays active.
    let count = |needle: &str| journal().matches(needle).count();
    let good = std::fs::read_to_string(CONFIG).unwrap();
    sh("systemctl", &["reload", UNIT], true);
    wait_until("the reload applied", Duration::from_secs(30), || {
        count("reloaded configuration and table") >= 1
    });
    std::fs::write(CONFIG, format!("{good}\n[[[ not toml\n")).unwrap();
    sh("systemctl", &["reload", UNIT], true);
    wait_until("the bad reload refused", Duration::from_secs(30), || {
        count("reload refused") >= 1
    });
    assert_eq!(prop("ActiveState"), "active");
    std::fs::write(CONFIG, &good).unwrap();
    let st = status(s);
    assert_eq!(st["counters"]["reloads_ok"], 1, "{}", st["counters"]);
    assert_eq!(st["counters"]["reloads_failed"], 1, "{}", st["counters"]);
}

/// The watchdog is fed: no restart over more than two WatchdogSec of the
/// instance's life.
fn check_watchdog_fed() {
    // The watchdog is fed: no restart over more than two WatchdogSec of
    // the instance's life.
    let up_s = || {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: clock_gettime writes into the timespec given.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        let now_us = ts.tv_sec as f64 * 1e6 + ts.tv_nsec as f64 / 1e3;
        let since_us: f64 = prop("ActiveEnterTimestampMonotonic").parse().unwrap();
        (now_us - since_us) / 1e6
    };
    let wait_s = (2.2 * WATCHDOG_S - up_s()).max(0.0);
    std::thread::sleep(Duration::from_secs_f64(wait_s));
    assert_eq!(prop("NRestarts"), "0", "restarts while running normally");
    report(&format!(
        "NRestarts 0 after {:.0} s of the unit active (WatchdogSec {WATCHDOG_S})",
        up_s()
    ));
}

/// A frozen daemon (SIGSTOP): systemd kills it at the watchdog's timeout
/// and starts it again RestartSec later.
fn check_watchdog_restarts_frozen() {
    // A frozen daemon: systemd kills and restarts it.
    let old = main_pid();
    // (No /bin/kill in this root: the unit must not need procps.)
    // SAFETY: kill(2) with a pid and a signal number.
    assert_eq!(unsafe { libc::kill(old as i32, libc::SIGSTOP) }, 0);
    let frozen = Instant::now();
    // systemd kills it at the watchdog's timeout (at most WatchdogSec after
    // its last ping) and starts it again RestartSec later: NRestarts counts
    // the new start; "active" follows once the new process says READY.
    wait_until("a restart after SIGSTOP", Duration::from_secs(60), || {
        prop("NRestarts") == "1"
    });
    let restart_s = frozen.elapsed().as_secs_f64();
    wait_until("active again", Duration::from_secs(60), || {
        prop("ActiveState") == "active" && main_pid() != old
    });
    let ready_s = frozen.elapsed().as_secs_f64();
    report(&format!(
        "frozen (SIGSTOP) daemon started again after {restart_s:.1} s (WatchdogSec {WATCHDOG_S} + RestartSec {RESTART_S}), \
         ready after {ready_s:.1} s"
    ));
    assert!(
        restart_s <= WATCHDOG_S + RESTART_S + 1.0,
        "restart took {restart_s:.1} s"
    );
}

/// `systemctl stop` ends the service cleanly (inactive, success, exit 0).
fn check_clean_stop() {
    sh("systemctl", &["stop", UNIT], true);
    assert_eq!(prop("ActiveState"), "inactive");
    assert_eq!(prop("Result"), "success");
    assert_eq!(prop("ExecMainStatus"), "0");
}

/// Plain text in the journal: no ANSI colour codes.
fn check_plain_journal() {
    let j = journal();
    assert!(
        !j.contains('\u{1b}'),
        "ANSI escape codes in the journal:\n{}",
        tail(&j, 10)
    );
}

/// The real interface's `80-can0.network` parses cleanly and networkd
/// matches it to a link named can0.
fn check_can0_network() {
    sh("ip", &["link", "add", "dev", "can0", "type", "vcan"], true);
    sh(
        "install",
        &[
            "-m",
            "0644",
            &format!("{ROOT}/systemd/80-can0.network"),
            "/etc/systemd/network/",
        ],
        true,
    );
    sh("networkctl", &["reload"], true);
    wait_until("80-can0.network matched", Duration::from_secs(30), || {
        sh("networkctl", &["status", "can0", "--no-pager"], false)
            .1
            .contains("/etc/systemd/network/80-can0.network")
    });
    let (_, nd) = sh(
        "journalctl",
        &["-u", "systemd-networkd", "-o", "cat", "--no-pager"],
        true,
    );
    assert!(
        !nd.lines()
            .any(|l| l.contains("80-can0.network") && (l.contains("Unknown") || l.contains("Failed to parse"))),
        "80-can0.network does not parse cleanly:\n{}",
        tail(&nd, 20)
    );
}

#[test]
fn the_unit_runs_under_systemd_as_the_readme_installs_it() {
    assert_in_systemd_vm();
    let boot = Instant::now();
    wait_active_in_fallback(boot);
    let (pid, uid, gid) = check_dynamic_user();
    check_hardening(pid, uid, gid);
    check_can_queue();

    // Frames played with canplayer move the setpoints and the status.
    let s = zenoh_session();
    let sub = s.declare_subscriber(Template::SETPOINT.key("bus-4201")).wait().unwrap();
    check_frames_move_setpoints(&sub);
    check_reloads(&s);
    check_watchdog_fed();
    check_watchdog_restarts_frozen();

    // A clean stop.
    drop(sub);
    s.close().wait().unwrap();
    check_clean_stop();
    check_plain_journal();
    check_can0_network();
    report(&format!(
        "all checks passed {:.0} s after they began",
        boot.elapsed().as_secs_f64()
    ));
}
