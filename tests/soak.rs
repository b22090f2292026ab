//! Fault-injection soak on a real vcan0 (issue 10): the daemon runs for
//! `HVAC_SOAK_SECONDS` (180) under a mix of valid traffic, junk frames,
//! the link going down and up every 20 s, SIGHUP every 15 s alternating a
//! good config with a bad one (a broken file, then a table of NaNs), and
//! garbage on a Zenoh input, while a subscriber listens. Checked:
//!
//! - never more than `period + 0.2 s` between two setpoints;
//! - no panic, the daemon still running, and a clean stop at the end;
//! - resident memory grows by less than 2 MB after the warm-up;
//! - every frame counted in exactly one bucket: the buckets sum to
//!   `frames`, and `frames` is what the test and the daemon's own CAN
//!   writer put on the bus, less what the kernel itself dropped;
//! - the final counters consistent: each reload counted as it went, every
//!   Zenoh sample counted, the garbage ones as such, no task restarted.
//!
//! Needs vcan0 (built with `--features vcan-tests`; `tests/run.sh` runs it
//! in the test VM).

mod common;

use hvac_setpoint::wire::Template;
use std::process::Command;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::vcan::{BUCKETS, Dbc, backlog_drops, iface, open_can};
use common::{Daemon, ROOT, counter, edit, shipped_config};
use hvac_setpoint::can::RawFrame;
use hvac_setpoint::table::file;
use hvac_setpoint::testing::Edit;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use socketcan::{CanFrame, Socket};
use zenoh::Wait;

const VEHICLE: &str = "soak-bus";
const PERIOD_S: f64 = 1.0;

fn report(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "soak: {line}");
}

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("run ip");
    assert!(
        out.status.success(),
        "ip {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// VmRSS (kB) of a process.
fn rss_kb(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

/// Write a frame; false if the interface refused it (down).
fn send(sock: &socketcan::CanSocket, raw: &RawFrame) -> bool {
    let frame = CanFrame::try_from(*raw).unwrap();
    for _ in 0..100 {
        match sock.write_frame(&frame) {
            Ok(()) => return true,
            Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) => std::thread::sleep(Duration::from_millis(1)),
            Err(_) => return false,
        }
    }
    false
}

/// The soak's length: `HVAC_SOAK_SECONDS`, 180 s unless set.
fn soak_seconds() -> u64 {
    std::env::var("HVAC_SOAK_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(180)
}

/// Start the daemon on the test interface, its own copy of the default
/// table, and the irradiance from Zenoh (where the garbage goes).
fn start_daemon() -> Daemon {
    let edits = vec![
        edit("can.interface", iface()),
        edit("output.can_message", "HVAC_SETPOINT"),
        edit("output.period_ms", (PERIOD_S * 1000.0) as i64),
        // Irradiance from Zenoh, where the garbage goes.
        edit("inputs.irradiance.source", "zenoh"),
        edit("+inputs.irradiance.key", "bus/{vehicle}/in/ghi"),
        edit("-inputs.irradiance.message", ""),
        edit("-inputs.irradiance.signal", ""),
        edit("-inputs.irradiance.max_signal", ""),
    ];
    Daemon::spawn(
        "soak",
        VEHICLE,
        |dir, port| {
            std::fs::copy(format!("{ROOT}/lookup/default.table"), dir.join("default.table")).unwrap();
            let mut e = edits.clone();
            e.push(edit("table", dir.join("default.table").display().to_string()));
            shipped_config(VEHICLE, port, &e)
        },
        |_, _| {},
    )
}

/// The daemon's good config and two bad ones (a broken file, a table of
/// NaNs), each different from the good one.
fn configs(d: &Daemon) -> (String, [String; 2]) {
    let good_config = std::fs::read_to_string(&d.config).unwrap();
    let nan_table = d.dir.0.join("nan.table");
    {
        let bytes = std::fs::read(format!("{ROOT}/lookup/default.table")).unwrap();
        let (mut t, _) = file::decode(&bytes).unwrap();
        t.data.fill(f32::NAN);
        std::fs::write(&nan_table, file::encode(&t)).unwrap();
    }
    let bad_configs = [
        good_config.edit("[output]", "[output\nbroken = "),
        good_config.edit(
            &d.dir.0.join("default.table").display().to_string(),
            &nan_table.display().to_string(),
        ),
    ];
    assert!(bad_configs.iter().all(|b| *b != good_config));
    (good_config, bad_configs)
}

/// Subscribe to the setpoints, recording each one's arrival (seconds).
fn subscribe_arrivals(s: &zenoh::Session) -> (zenoh::pubsub::Subscriber<()>, Arc<Mutex<Vec<f64>>>) {
    let arrivals: Arc<Mutex<Vec<f64>>> = Arc::default();
    let t0 = Instant::now();
    let a = arrivals.clone();
    let sub = s
        .declare_subscriber(Template::SETPOINT.key(VEHICLE))
        .callback(move |_| a.lock().unwrap().push(t0.elapsed().as_secs_f64()))
        .wait()
        .unwrap();
    (sub, arrivals)
}

/// The daemon's Zenoh counters once every sample counts.
struct ZenohBase {
    samples: u64,
    bad: u64,
}

/// Wait until the Zenoh input is reachable (one valid sample counted),
/// then take the Zenoh counters from which every sample counts.
fn wait_zenoh_input(d: &Daemon, s: &zenoh::Session, ghi: &str) -> ZenohBase {
    // Zenoh input reachable (a new peer learns the daemon's subscriber a
    // moment after it connects): one valid sample counted.
    let ready = Instant::now();
    loop {
        s.put(ghi, "100").wait().unwrap();
        std::thread::sleep(Duration::from_millis(200));
        if counter(&d.status(s), "zenoh_samples") > 0 {
            break;
        }
        assert!(
            ready.elapsed() < common::SLOW,
            "the Zenoh input never arrived\n{}",
            d.log()
        );
    }
    // From here on every sample counts.
    std::thread::sleep(Duration::from_millis(500));
    let samples = counter(&d.status(s), "zenoh_samples");
    let bad = counter(&d.status(s), "zenoh_bad_payload");
    ZenohBase { samples, bad }
}

/// What the fault loop put out: frames written, reloads, Zenoh samples,
/// the backlog drops before it and the RSS after the warm-up.
struct Injected {
    written: u64,
    reloads_good: u64,
    reloads_bad: u64,
    zenoh_sent: u64,
    zenoh_garbage: u64,
    backlog0: u64,
    rss_warm: u64,
    link_up_at: Option<f64>,
}

/// Garbage payloads for the Zenoh input, in turn.
const GARBAGE: [&str; 7] = [
    "NaN-ish",
    "{\"value\": \"x\"}",
    "[1, 2]",
    "",
    "\u{1}\u{2}",
    "12 W",
    "{bad json",
];

/// Valid traffic of one tick (a slowly varying winter day); returns the
/// frames the interface took.
fn send_valid(sock: &socketcan::CanSocket, dbc: &Dbc, now: f64, tick: u64) -> u64 {
    let mut written = 0;
    let amb = -5.0 + 3.0 * (now / 60.0).sin();
    for raw in [
        dbc.frame("AMB", &[("AmbientAirTemp", (amb * 32.0).round() / 32.0)]),
        dbc.frame(
            "DC1",
            &[("PositionOfDoors", if (tick / 50).is_multiple_of(4) { 0.0 } else { 2.0 })],
        ),
        dbc.frame(
            "PC",
            &[
                ("PassengerCountType", 0.0),
                ("PatronCount", 20.0 + (tick / 100 % 10) as f64),
            ],
        ),
    ] {
        written += u64::from(send(sock, &raw));
    }
    written
}

/// Junk of one tick, 5 frames: random ids and bytes, known ids with
/// random bytes and lengths, remote frames; returns the frames taken.
fn send_junk(sock: &socketcan::CanSocket, dbc: &Dbc, rng: &mut ChaCha8Rng) -> u64 {
    let mut written = 0;
    for _ in 0..5 {
        let n = rng.gen_range(0..=8);
        let data: Vec<u8> = (0..n).map(|_| rng.r#gen()).collect();
        let raw = match rng.gen_range(0..4) {
            0 => RawFrame::new_standard(rng.gen_range(0..=0x7FF), &data).unwrap(),
            1 => RawFrame::new_extended(rng.gen_range(0..=0x1FFF_FFFF), &data).unwrap(),
            2 => {
                let m = ["AMB", "DC1", "DC2", "PC"][rng.gen_range(0..4)];
                let id = dbc.0.message_info(dbc.0.message(m).unwrap()).id;
                RawFrame::new_extended(id, &data).unwrap()
            }
            _ => RawFrame::new_remote(rng.gen_range(0..=0x7FF), false, n as u8).unwrap(),
        };
        written += u64::from(send(sock, &raw));
    }
    written
}

/// The fault loop for `soak_s`: every 0.1 s valid traffic, junk, Zenoh
/// garbage every 0.2 s, the link down for a second every 20 s, SIGHUP
/// every 15 s alternating good and bad configs; the RSS at 30 s.
fn inject_faults(
    d: &Daemon,
    s: &zenoh::Session,
    dbc: &Dbc,
    ghi: &str,
    soak_s: u64,
    (good_config, bad_configs): &(String, [String; 2]),
) -> Injected {
    let (mut zenoh_sent, mut zenoh_garbage) = (0u64, 0u64);
    let sock = open_can(&iface());
    let mut rng = ChaCha8Rng::seed_from_u64(20261215);
    let backlog0 = backlog_drops();
    let mut written = 0u64;
    let (mut reloads_good, mut reloads_bad) = (0u64, 0u64);
    let start = Instant::now();
    let (mut next_hup, mut next_down) = (15.0, 20.0);
    let mut link_up_at: Option<f64> = None;
    let mut rss_warm = 0;
    let mut tick = 0u64;
    while start.elapsed() < Duration::from_secs(soak_s) {
        let now = start.elapsed().as_secs_f64();
        tick += 1;
        // Valid traffic, 10 Hz: a slowly varying winter day.
        written += send_valid(&sock, dbc, now, tick);
        // Junk, 5 frames per tick.
        written += send_junk(&sock, dbc, &mut rng);
        // Zenoh: a valid irradiance and a piece of garbage every 0.2 s.
        if tick.is_multiple_of(2) {
            s.put(ghi, format!("{}", 100 + tick % 300)).wait().unwrap();
            s.put(ghi, GARBAGE[(tick / 2) as usize % GARBAGE.len()]).wait().unwrap();
            zenoh_sent += 2;
            zenoh_garbage += 1;
        }
        // The link down for a second every 20 s.
        if now >= next_down {
            ip(&["link", "set", &iface(), "down"]);
            link_up_at = Some(now + 1.0);
            next_down += 20.0;
        }
        if link_up_at.is_some_and(|t| now >= t) {
            ip(&["link", "set", &iface(), "up"]);
            link_up_at = None;
        }
        // SIGHUP every 15 s: good, broken file, good, NaN table, …
        if now >= next_hup {
            let k = reloads_good + reloads_bad;
            if k.is_multiple_of(2) {
                std::fs::write(&d.config, good_config).unwrap();
                reloads_good += 1;
            } else {
                std::fs::write(&d.config, &bad_configs[(k / 2) as usize % 2]).unwrap();
                reloads_bad += 1;
            }
            d.signal("HUP");
            next_hup += 15.0;
        }
        if rss_warm == 0 && now >= 30.0 {
            rss_warm = rss_kb(d.child.id());
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    Injected {
        written,
        reloads_good,
        reloads_bad,
        zenoh_sent,
        zenoh_garbage,
        backlog0,
        rss_warm,
        link_up_at,
    }
}

/// After the loop: the link up, the good config back, 2 s to settle, the
/// daemon still running; returns its RSS then.
fn settle(d: &mut Daemon, good_config: &str, link_up_at: Option<f64>) -> u64 {
    if link_up_at.is_some() {
        ip(&["link", "set", &iface(), "up"]);
    }
    std::fs::write(&d.config, good_config).unwrap();
    std::thread::sleep(Duration::from_secs(2));
    d.assert_running();
    rss_kb(d.child.id())
}

/// The final status, with the counters of a first snapshot 300 ms earlier.
struct Snapshots {
    own_before: u64,
    frames_before: u64,
    st: serde_json::Value,
}

/// The frames the daemon wrote, which its reader sees again: its setpoint
/// and CM1 frames, and its J1939 Address Claimed frames (the claim at
/// start, answers to requests).
fn own_frames(st: &serde_json::Value) -> u64 {
    counter(st, "can_out_frames") + counter(st, "j1939_claims_sent")
}

/// Two status snapshots, 300 ms apart.
fn snapshots(d: &Daemon, s: &zenoh::Session) -> Snapshots {
    // Two snapshots: the daemon's own setpoint frame (1 a second) is
    // counted in `can_out_frames` by its writer when the write returns and
    // in `frames` by its reader when the loopback copy comes in, two tasks
    // apart, in either order. A snapshot taken in between is one frame off
    // (CI saw 13,153 of 13,154 once). A frame written before the first
    // snapshot is in both counters of the second, 300 ms later; so the
    // bounds compare across the two.
    let first = d.status(s);
    let (own_before, frames_before) = (own_frames(&first), counter(&first, "frames"));
    std::thread::sleep(Duration::from_millis(300));
    let st = d.status(s);
    Snapshots {
        own_before,
        frames_before,
        st,
    }
}

/// Report the soak and check the gaps, the RSS, the frame buckets and
/// bounds, the final counters, the status and the log.
fn check_final(
    d: &Daemon,
    soak_s: u64,
    arrivals: &Mutex<Vec<f64>>,
    inj: &Injected,
    zenoh0: &ZenohBase,
    rss_end: u64,
    snap: &Snapshots,
) {
    let Injected {
        written,
        reloads_good,
        reloads_bad,
        zenoh_sent,
        zenoh_garbage,
        backlog0,
        rss_warm,
        ..
    } = *inj;
    let Snapshots {
        own_before,
        frames_before,
        ref st,
    } = *snap;
    let c = &st["counters"];
    let gaps: Vec<f64> = arrivals.lock().unwrap().windows(2).map(|w| w[1] - w[0]).collect();
    let max_gap = gaps.iter().copied().fold(0.0, f64::max);
    let own = own_frames(st);
    let frames = counter(st, "frames");
    let kernel = counter(st, "can_kernel_drops") + (backlog_drops() - backlog0);
    report(&format!(
        "{soak_s} s: {} setpoints, largest gap {max_gap:.3} s; RSS {rss_warm} kB after warm-up → {rss_end} kB; \
         frames {frames} of {written} written + {own_before} … {own} own (kernel/backlog drops {kernel}); reloads ok {} failed {} \
         (sent {reloads_good} good, {reloads_bad} bad); zenoh samples {} (bad {}), can_reconnects {}",
        gaps.len() + 1,
        c["reloads_ok"],
        c["reloads_failed"],
        c["zenoh_samples"],
        c["zenoh_bad_payload"],
        c["can_reconnects"],
    ));
    assert!(
        max_gap <= PERIOD_S + 0.2,
        "largest gap between setpoints {max_gap:.3} s"
    );
    assert!(rss_end < rss_warm + 2048, "RSS grew from {rss_warm} kB to {rss_end} kB");
    let sum: u64 = BUCKETS.iter().map(|b| counter(st, b)).sum();
    assert_eq!(sum, frames, "the buckets sum to frames: {c}");
    assert!(
        frames_before <= written + own && frames + kernel >= written + own_before,
        "frames {frames_before} … {frames}, written {written} + own {own_before} … {own}, kernel drops {kernel}: {c}"
    );
    assert!(counter(st, "frames_unknown_id") > 0 && counter(st, "frames_remote") > 0);
    assert_eq!(counter(st, "reloads_ok"), reloads_good, "{c}");
    assert_eq!(counter(st, "reloads_failed"), reloads_bad, "{c}");
    assert_eq!(counter(st, "zenoh_samples") - zenoh0.samples, zenoh_sent, "{c}");
    assert_eq!(counter(st, "zenoh_bad_payload") - zenoh0.bad, zenoh_garbage, "{c}");
    assert_eq!(counter(st, "task_restarts"), 0, "{c}");
    assert!(counter(st, "can_reconnects") >= soak_s / 20, "{c}");
    // Junk on the ambient's id keeps being rejected as implausible, so the
    // status may say `degraded` for that; never `fallback`.
    assert!(
        st["latest"]["status"] == "ok" || st["latest"]["status"] == "degraded",
        "{}",
        st["latest"]
    );
    let log = std::fs::read_to_string(&d.log).unwrap();
    assert!(!log.contains("panicked"), "{}", d.log());
}

#[test]
fn the_daemon_survives_a_fault_soak() {
    let soak_s = soak_seconds();
    let dbc = Dbc::load();
    let mut d = start_daemon();
    let configs = configs(&d);
    let s = d.session();
    let (_sub, arrivals) = subscribe_arrivals(&s);
    d.wait_status(&s, "the CAN socket open", common::SLOW, |st| {
        counter(st, "can_reconnects") >= 1
    });
    let ghi = format!("bus/{VEHICLE}/in/ghi");
    let zenoh0 = wait_zenoh_input(&d, &s, &ghi);
    arrivals.lock().unwrap().clear();
    let inj = inject_faults(&d, &s, &dbc, &ghi, soak_s, &configs);
    let rss_end = settle(&mut d, &configs.0, inj.link_up_at);
    // The last SIGHUP may still be loading its table (a 10 MB file on the
    // emulated VM): every reload sent is counted, ok or failed, before
    // the counters are held against what was sent.
    let sent = inj.reloads_good + inj.reloads_bad;
    d.wait_status(&s, "every reload counted", common::SLOW, |st| {
        counter(st, "reloads_ok") + counter(st, "reloads_failed") >= sent
    });
    let snap = snapshots(&d, &s);
    check_final(&d, soak_s, &arrivals, &inj, &zenoh0, rss_end, &snap);
    d.terminate();
}
