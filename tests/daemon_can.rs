//! The real daemon binary on a real SocketCAN interface (issue 6; runs in
//! the test VM of issue 3, `tests/vm/`, or on a host with vcan0): frames
//! written to vcan0 through the DBC, setpoints read by real Zenoh sessions.
//!
//! - `setpoints_match_the_table`: AMB, AMB2, DC1 and PC frames encoded
//!   through `config/bus.dbc` → the published setpoint equals `hvac-setpoint
//!   table query` for the same conditioned inputs (τ = 0: conditioned =
//!   decoded), a winter and a summer case.
//! - `junk_frames_are_counted_and_survived`: random bytes on random ids,
//!   known ids with random lengths and bytes, wrong DLC, unknown ids, remote
//!   frames, standard and extended ids: the daemon keeps publishing and its
//!   counters account for every frame written, bucket by bucket.
//! - `interface_down_and_up_recovers`: `ip link set vcan0 down` … `up`: the
//!   daemon decodes again within 2 s, without a restart, and loses no frame
//!   sent after `up`; `interface_deleted_and_created_again_recovers`: the
//!   same when vcan0 is deleted and created again (an adapter replugged).
//! - `setpoint_frames_go_out_on_the_bus`: with `output.can_message =
//!   "HVAC_SETPOINT"`, a listener on vcan0 hears the daemon's setpoint
//!   frames: the first a fallback (no input yet), then frames carrying the
//!   published Zenoh setpoints signal by signal, to their resolution.
//! - `frames_the_kernel_drops_are_counted`: 8,000 frames written while the
//!   daemon is frozen (SIGSTOP): what its socket queued is counted in
//!   `frames`, the rest in `can_kernel_drops` (the socket's drop count,
//!   SO_MEMINFO), and the two add up to what was written.
//! - `canplayer_replay_matches_offline_replay` (issue 3, part 3): the first
//!   96 s of `data/service-day.log` (a stop with open doors and a passenger
//!   count) replayed into vcan0 by can-utils' `canplayer` in real time, the
//!   daemon's setpoints taken by a Rust and a Python (`eclipse-zenoh`)
//!   subscriber, compared with `hvac-setpoint replay` of the same file and
//!   config, and with each other.
//!
//! The tests share vcan0 (and one takes it down), so they run one at a time
//! (a lock), each with its own daemon, config and Zenoh port. Built only
//! with `--features vcan-tests`; run by `bash tests/vm/can-tests.sh`. They
//! need root for `ip link` (the VM runs them as root), `canplayer`, and a
//! Python with eclipse-zenoh (`HVAC_TEST_PYTHON`, made by `tests/run.sh` or
//! the hook `tests/vm/prepare.d/50-python-venv.sh`). Measured figures go
//! to stderr directly, past the test harness's capture, as `daemon_can: …`.

mod common;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex, MutexGuard, mpsc};
use std::time::{Duration, Instant};

use common::python::{Collected, python};
use common::vcan::{Bus, Dbc, backlog_drops, iface, open_can};
use common::{BIN, Daemon, Edit, ROOT, SLOW, TempDir, counter, edit, f, shipped_config, unix_now};
use hvac_setpoint::can::{DecodeOutcome, RawFrame};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use socketcan::{CanFrame, Socket};
use zenoh::Wait;

const VEHICLE: &str = "can-test-bus";
/// Stale time of ambient, irradiance and doors in the test config (s).
const STALE_S: f64 = 2.0;
/// The six frame buckets of the counters; every frame lands in one.
const BUCKETS: [&str; 6] = [
    "frames_decoded",
    "frames_unknown_id",
    "frames_bad_dlc",
    "frames_error",
    "frames_remote",
    "frames_unsupported",
];

// ---------------------------------------------------------------------------
// Helpers

/// One test at a time on the shared interface (a failed test must not
/// block the others: a poisoned lock is taken anyway).
fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// A measured figure, written past the harness's output capture.
fn report(line: &str) {
    let _ = writeln!(std::io::stderr(), "daemon_can: {line}");
}

/// The daemon on the test config: `config/daemon.toml` as shipped (CAN
/// inputs, DBC signals, clamping, plausibility, fallback) on the test
/// interface, τ = 0 for ambient and irradiance (conditioned = decoded), no
/// effective rate limit, short stale times; and `more` edits.
fn start_with(tag: &str, more: &[Edit]) -> Daemon {
    let mut edits = vec![edit("can.interface", iface()), edit("output.rate_limit_k_per_min", 1e6)];
    for input in ["ambient", "irradiance"] {
        edits.push(edit(format!("inputs.{input}.tau_s"), 0.0));
    }
    for input in ["ambient", "irradiance", "doors"] {
        edits.push(edit(format!("inputs.{input}.stale_after_s"), STALE_S));
    }
    edits.extend(more.iter().cloned());
    Daemon::spawn(tag, VEHICLE, |_, port| shipped_config(VEHICLE, port, &edits), |_, _| {})
}

fn start(tag: &str) -> Daemon {
    start_with(tag, &[])
}

/// Wait until the daemon has its CAN socket open: frames written from now
/// on reach it. Returns that status.
fn wait_can_open(d: &mut Daemon, s: &zenoh::Session) -> Value {
    let st = d.wait_status(s, "the CAN socket open (can_reconnects ≥ 1)", SLOW, |st| {
        counter(st, "can_reconnects") >= 1
    });
    assert_eq!(
        counter(&st, "frames"),
        0,
        "frames on {} before the test sent any: is something else writing to it?",
        iface()
    );
    st
}

/// A published setpoint: the payload as received, and parsed.
struct Msg {
    text: String,
    v: Value,
}

/// Subscribe to the setpoints; every sample goes to the channel.
fn subscribe(s: &zenoh::Session) -> (zenoh::pubsub::Subscriber<()>, mpsc::Receiver<Msg>) {
    let (tx, rx) = mpsc::channel();
    let sub = s
        .declare_subscriber(format!("bus/{VEHICLE}/hvac/setpoint"))
        .callback(move |sample| {
            let text = String::from_utf8(sample.payload().to_bytes().into_owned()).expect("UTF-8 payload");
            let v: Value = serde_json::from_str(&text).expect("setpoint payload is JSON");
            let _ = tx.send(Msg { text, v });
        })
        .wait()
        .unwrap();
    (sub, rx)
}

/// Wait up to `limit` for a setpoint satisfying `pred`.
fn next_where(rx: &mpsc::Receiver<Msg>, limit: Duration, pred: impl Fn(&Value) -> bool) -> Option<Value> {
    let t0 = Instant::now();
    while let Some(left) = limit.checked_sub(t0.elapsed()) {
        match rx.recv_timeout(left) {
            Ok(m) => {
                assert_eq!(m.v["schema"], "hvac-setpoint/setpoint/1");
                if pred(&m.v) {
                    return Some(m.v);
                }
            }
            Err(_) => return None,
        }
    }
    None
}

/// The model inputs one test case sends, as physical values.
#[derive(Clone, Copy, Debug)]
struct Case {
    ambient_c: f64,
    intensity_pct: f64,
    sensor_max_mw_cm2: f64,
    passengers: f64,
}

/// Winter, little sun, few passengers: heating; summer, sunny and full:
/// cooling. Off the table's grid points on every axis; every value exact in
/// its signal's resolution.
const WINTER: Case = Case {
    ambient_c: -8.46875,
    intensity_pct: 12.4,
    sensor_max_mw_cm2: 100.0,
    passengers: 12.0,
};
const SUMMER: Case = Case {
    ambient_c: 31.59375,
    intensity_pct: 71.6,
    sensor_max_mw_cm2: 100.0,
    passengers: 87.0,
};

/// Frames for a test case, encoded through the DBC, and what the daemon
/// should make of them.
trait CaseFrames {
    fn frames(&self, c: &Case) -> [RawFrame; 4];
    fn inputs(&self, c: &Case) -> [f64; 4];
    fn bucket(&self, raw: &RawFrame) -> &'static str;
}

impl CaseFrames for Dbc {
    /// AMB, AMB2, DC1 (all doors closed) and PC for a case.
    fn frames(&self, c: &Case) -> [RawFrame; 4] {
        [
            self.frame("AMB", &[("AmbientAirTemp", c.ambient_c)]),
            self.frame(
                "AMB2",
                &[
                    ("SolarIntensity", c.intensity_pct),
                    ("SolarSensorMax", c.sensor_max_mw_cm2),
                ],
            ),
            self.frame("DC1", &[("PositionOfDoors", 2.0)]),
            self.frame("PC", &[("PassengerCountType", 0.0), ("PatronCount", c.passengers)]),
        ]
    }

    /// The conditioned inputs the daemon should use for a case, from the
    /// frames as decoded (τ = 0): ambient, GHI = intensity/100 · max · 10
    /// W/m² (1 mW/cm² = 10 W/m²), passengers, door-open fraction 0.
    fn inputs(&self, c: &Case) -> [f64; 4] {
        let fr = self.frames(c);
        let intensity = self.value(&fr[1], "AMB2", "SolarIntensity");
        let max_w_m2 = self.value(&fr[1], "AMB2", "SolarSensorMax") * 10.0;
        [
            self.value(&fr[0], "AMB", "AmbientAirTemp"),
            intensity / 100.0 * max_w_m2,
            self.value(&fr[3], "PC", "PatronCount"),
            0.0,
        ]
    }

    /// Which counter bucket the daemon should put a frame in, decoded as
    /// the daemon reads it (through socketcan and back).
    fn bucket(&self, raw: &RawFrame) -> &'static str {
        let received = RawFrame::from(CanFrame::try_from(*raw).unwrap());
        match self.0.decode(&received, |_, _| {}) {
            DecodeOutcome::Decoded { .. } => "frames_decoded",
            DecodeOutcome::UnknownId => "frames_unknown_id",
            DecodeOutcome::WrongDlc { .. } => "frames_bad_dlc",
            DecodeOutcome::ErrorFrame => "frames_error",
            DecodeOutcome::RemoteFrame => "frames_remote",
            DecodeOutcome::Invalid => "frames_unsupported",
        }
    }
}

const INPUT_KEYS: [&str; 4] = ["t_amb_c", "ghi_w_m2", "passengers", "door_open_frac"];

/// A setpoint computed from exactly these inputs, all fresh.
fn uses_inputs(v: &Value, want: &[f64; 4]) -> bool {
    v["status"] == "ok"
        && INPUT_KEYS
            .iter()
            .zip(want)
            .all(|(k, w)| v["inputs"][*k]["value"].as_f64().is_some_and(|x| (x - w).abs() < 1e-9))
}

/// Send a case's frames every 200 ms until the daemon publishes an ok
/// setpoint from exactly those inputs.
fn drive(d: &mut Daemon, bus: &mut Bus, rx: &mpsc::Receiver<Msg>, dbc: &Dbc, c: &Case) -> Value {
    let frames = dbc.frames(c);
    let want = dbc.inputs(c);
    let t0 = Instant::now();
    loop {
        for fr in &frames {
            bus.send(fr);
        }
        if let Some(v) = next_where(rx, Duration::from_millis(200), |v| uses_inputs(v, &want)) {
            return v;
        }
        d.assert_running();
        assert!(
            t0.elapsed() < SLOW,
            "no ok setpoint from the inputs {want:?} within {SLOW:?}\n{}",
            d.log()
        );
    }
}

/// `hvac-setpoint table query --json` (window B, as the daemon config).
fn table_query(inputs: &[f64; 4]) -> Value {
    let out = Command::new(BIN)
        .current_dir(ROOT)
        .args(["table", "query", "--json", "--window", "B", "--table"])
        .arg(format!("{ROOT}/lookup/default.table"))
        .arg(format!("--ambient={}", inputs[0]))
        .arg(format!("--ghi={}", inputs[1]))
        .arg(format!("--passengers={}", inputs[2]))
        .arg(format!("--door={}", inputs[3]))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "table query failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

// ---------------------------------------------------------------------------
// a. Frames through the DBC → the table's setpoint

#[test]
fn setpoints_match_the_table() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("table");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();

    for (i, (name, case)) in [("winter", WINTER), ("summer", SUMMER)].into_iter().enumerate() {
        if i > 0 {
            // A step this large is implausible for the daemon (ambient
            // max_step_per_s = 5 K/s) unless the inputs were stale in
            // between, as after a long stop: let them go stale first.
            std::thread::sleep(Duration::from_secs_f64(STALE_S + 0.5));
        }
        let t0 = Instant::now();
        let got = drive(&mut d, &mut bus, &rx, &dbc, &case);
        let first_ok_s = t0.elapsed().as_secs_f64();
        let want = dbc.inputs(&case);
        let q = table_query(&want);
        let mut worst = 0.0f64;
        for k in [
            "heating_setpoint_c",
            "cooling_setpoint_c",
            "t_cab_c",
            "p_tot_w",
            "pmv",
            "ppd",
        ] {
            let (a, b) = (f(&got, &[k]), f(&q, &[k]));
            assert!((a - b).abs() <= 1e-9, "{name}: {k}: daemon {a} vs table query {b}");
            worst = worst.max((a - b).abs());
        }
        assert_eq!(got["status"], "ok", "{name}: {got}");
        assert_eq!(got["mode"], q["mode"], "{name}: mode");
        assert_eq!(got["rh_on"], q["rh_on"], "{name}: radiant panels");
        assert_eq!(got["table"]["identity"], q["table_identity"]);
        report(&format!(
            "table: {name} (T∞ {} °C, GHI {:.1} W/m², {} passengers, doors closed): heat < {:.4} °C, cool > {:.4} °C, \
             {}, P_tot {:.0} W; daemon vs table query max |Δ| {worst:.1e} (first ok setpoint {first_ok_s:.2} s after the first frames)",
            want[0],
            want[1],
            want[2],
            f(&got, &["heating_setpoint_c"]),
            f(&got, &["cooling_setpoint_c"]),
            got["mode"].as_str().unwrap_or("-"),
            f(&got, &["p_tot_w"]),
        ));
    }
    assert_eq!(table_query(&dbc.inputs(&WINTER))["mode"], "heating");
    assert_eq!(table_query(&dbc.inputs(&SUMMER))["mode"], "cooling");
    d.assert_running();
}

// ---------------------------------------------------------------------------
// b. Junk on the bus: counted, survived

/// Every kind of frame the daemon may see on a bus it does not own, in
/// random order. Error frames too: on a real bus a controller's driver
/// makes them (bus-off, error-passive, bus errors); vcan has no controller,
/// but the kernel passes a frame written with CAN_ERR_FLAG on to the sockets
/// that asked for error frames (CAN_RAW_ERR_FILTER), as a driver's would
/// be. CAN FD frames (`frames_unsupported`) cannot reach the daemon's
/// classic CAN socket; that bucket is the decoder's unit tests' (and the
/// candump paths').
fn junk(dbc: &Dbc, rng: &mut ChaCha8Rng) -> Vec<RawFrame> {
    fn bytes(rng: &mut ChaCha8Rng, n: usize) -> Vec<u8> {
        (0..n).map(|_| rng.r#gen()).collect()
    }
    let mut out = Vec::new();
    // Random bytes, random length, on random standard and extended ids.
    for _ in 0..200 {
        let n = rng.gen_range(0..=8);
        let data = bytes(rng, n);
        out.push(if rng.gen_bool(0.5) {
            RawFrame::new_standard(rng.gen_range(0..=0x7FF), &data).unwrap()
        } else {
            RawFrame::new_extended(rng.gen_range(0..=0x1FFF_FFFF), &data).unwrap()
        });
    }
    // Random bytes and lengths on the known messages, from random J1939
    // priorities and source addresses (matched by PGN): decoded, or a bad
    // DLC when too short; whatever values come out.
    for _ in 0..100 {
        let msg = ["AMB", "AMB2", "DC1", "DC2", "PC"][rng.gen_range(0..5)];
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        let id = (id & !0x1C00_00FF) | (rng.gen_range(0..8u32) << 26) | rng.gen_range(0..=0xFFu32);
        let n = rng.gen_range(0..=8);
        out.push(RawFrame::new_extended(id, &bytes(rng, n)).unwrap());
    }
    // Wrong DLC: known messages with fewer bytes than their signals need.
    for (msg, n) in [("AMB", 4), ("AMB", 7), ("AMB2", 1), ("DC1", 0), ("DC2", 3), ("PC", 1)] {
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        out.push(RawFrame::new_extended(id, &bytes(rng, n)).unwrap());
    }
    // Unknown ids: standard (the DBC's messages are all extended), and
    // extended ids whose PGN is in no message.
    for id in [0x000, 0x123, 0x7FF] {
        out.push(RawFrame::new_standard(id, &[0xFF; 8]).unwrap());
    }
    for id in [0x0000_0000, 0x18FF_0017, 0x18EA_00FF, 0x1FFF_FFFF] {
        out.push(RawFrame::new_extended(id, &[0xFF; 8]).unwrap());
    }
    // Remote frames, also on the known messages' ids.
    out.push(RawFrame::new_remote(0x123, false, 0).unwrap());
    out.push(RawFrame::new_remote(0x7FF, false, 8).unwrap());
    for msg in ["AMB", "PC"] {
        let id = dbc.0.message_info(dbc.0.message(msg).unwrap()).id;
        out.push(RawFrame::new_remote(id, true, 8).unwrap());
    }
    // Error frames: controller problem (RX warning), bus-off, a bus error
    // (protocol violation: bit stuffing), restarted.
    for (class, data) in [
        (0x004, [0, 0x04, 0, 0, 0, 0, 0, 0]),
        (0x040, [0; 8]),
        (0x008, [0, 0, 0x04, 0, 0, 0, 0, 0]),
        (0x100, [0; 8]),
    ] {
        out.push(RawFrame::new_error(class, data).unwrap());
    }
    // Shuffle (Fisher–Yates).
    for i in (1..out.len()).rev() {
        out.swap(i, rng.gen_range(0..=i));
    }
    out
}

#[test]
fn junk_frames_are_counted_and_survived() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("junk");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    let mut expected: BTreeMap<&str, u64> = BUCKETS.iter().map(|b| (*b, 0)).collect();

    // Good inputs first: a setpoint to keep.
    let before = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    *expected.get_mut("frames_decoded").unwrap() = bus.written;

    let seed = 20240116;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let frames = junk(&dbc, &mut rng);
    for fr in &frames {
        *expected.get_mut(dbc.bucket(fr)).unwrap() += 1;
    }
    // Paced a little so that a daemon on an emulated CPU never finds its
    // socket's receive buffer full (that loss would be the kernel's,
    // invisible to the daemon's counters).
    let t0 = Instant::now();
    for (i, fr) in frames.iter().enumerate() {
        bus.send(fr);
        if i % 25 == 24 {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let junk_s = t0.elapsed().as_secs_f64();

    // It keeps publishing …
    let seq0 = before["seq"].as_u64().unwrap();
    next_where(&rx, Duration::from_secs(10), |v| v["seq"].as_u64() > Some(seq0))
        .unwrap_or_else(|| panic!("no setpoint after the junk frames\n{}", d.log()));
    // … and, with good frames again, returns to the same setpoint (once
    // the random values on the known ids have aged out of the
    // plausibility check).
    let after = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    for k in ["heating_setpoint_c", "cooling_setpoint_c"] {
        assert_eq!(after[k], before[k], "{k} after the junk");
    }
    *expected.get_mut("frames_decoded").unwrap() += bus.written - expected.values().sum::<u64>();

    // Every frame written is counted, each in its bucket.
    let written = bus.written;
    // `frames` counts a frame on arrival, its bucket after the decode: wait
    // for the buckets too, or a status reply between the two sees one short.
    let st = d.wait_status(&s, &format!("frames = {written}"), Duration::from_secs(20), |st| {
        counter(st, "frames") >= written && BUCKETS.iter().map(|b| counter(st, b)).sum::<u64>() >= written
    });
    let c = &st["counters"];
    let got: BTreeMap<&str, u64> = BUCKETS.iter().map(|b| (*b, counter(&st, b))).collect();
    report(&format!(
        "junk: {} junk frames (seed {seed}) among {written} written in all ({junk_s:.2} s for the junk); \
         the daemon counted frames = {}, buckets {:?} (sum {}); samples rejected {}, clamped {}; publishes {}",
        frames.len(),
        counter(&st, "frames"),
        got,
        got.values().sum::<u64>(),
        c["samples_rejected"],
        c["samples_clamped"],
        c["publishes"],
    ));
    assert_eq!(counter(&st, "frames"), written, "frames counted vs written: {c}");
    assert_eq!(
        got.values().sum::<u64>(),
        written,
        "the buckets must sum to frames: {c}"
    );
    assert_eq!(
        got, expected,
        "bucket by bucket, daemon vs the decoder on the frames written"
    );
    assert!(
        expected["frames_bad_dlc"] >= 6
            && expected["frames_remote"] >= 4
            && expected["frames_error"] == 4
            && expected["frames_unknown_id"] >= 200
    );
    d.assert_running();
}

// ---------------------------------------------------------------------------
// c. The interface goes down and comes back (or goes away and comes back)

fn ip(args: &[&str]) {
    let out = Command::new("ip").args(args).output().expect("run ip (iproute2)");
    assert!(
        out.status.success(),
        "ip {} failed (this test needs root, as in the test VM): {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Creates the interface again as the rig does (txqueuelen 1000) and
/// brings it up, also when a test fails half-way.
fn restore_iface() {
    let iface = iface();
    if !Path::new(&format!("/sys/class/net/{iface}")).exists() {
        let _ = Command::new("ip")
            .args(["link", "add", "dev", &iface, "type", "vcan"])
            .status();
        let _ = Command::new("ip")
            .args(["link", "set", "dev", &iface, "txqueuelen", "1000"])
            .status();
    }
    let _ = Command::new("ip").args(["link", "set", "dev", &iface, "up"]).status();
}

struct RestoreOnDrop;

impl Drop for RestoreOnDrop {
    fn drop(&mut self) {
        restore_iface();
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Outage {
    /// `ip link set dev vcan0 down` … `up`.
    Down,
    /// `ip link del dev vcan0` … `add` + `up` (an adapter unplugged and
    /// plugged in again: a new interface under the same name).
    Deleted,
}

fn outage_and_recovery(kind: Outage) {
    let _serial = serial();
    let iface = iface();
    let dbc = Dbc::load();
    let mut d = start("link");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    let before = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    let st0 = d.status(&s);

    let _guard = RestoreOnDrop;
    match kind {
        Outage::Down => ip(&["link", "set", "dev", &iface, "down"]),
        Outage::Deleted => ip(&["link", "del", "dev", &iface]),
    }
    drop(bus);
    // Gone for a while: the daemon lives on and keeps publishing.
    let seq0 = before["seq"].as_u64().unwrap();
    let gone = Instant::now();
    next_where(&rx, Duration::from_secs(10), |v| v["seq"].as_u64() > Some(seq0))
        .unwrap_or_else(|| panic!("no setpoint while {iface} was {kind:?}\n{}", d.log()));
    if let Some(left) = Duration::from_millis(1500).checked_sub(gone.elapsed()) {
        std::thread::sleep(left);
    }
    d.assert_running();
    let st_gone = d.status(&s);

    if kind == Outage::Deleted {
        ip(&["link", "add", "dev", &iface, "type", "vcan"]);
        ip(&["link", "set", "dev", &iface, "txqueuelen", "1000"]);
    }
    ip(&["link", "set", "dev", &iface, "up"]);
    let up = Instant::now();
    let decoded0 = counter(&st_gone, "frames_decoded");
    let mut bus = Bus::open();
    let frames = dbc.frames(&WINTER);
    let mut first_sent = None;
    let recovered = loop {
        for fr in &frames {
            bus.send(fr);
        }
        first_sent.get_or_insert_with(|| up.elapsed().as_secs_f64());
        let st = d.status(&s);
        if counter(&st, "frames_decoded") > decoded0 {
            break up.elapsed().as_secs_f64();
        }
        d.assert_running();
        assert!(
            up.elapsed() < Duration::from_secs(10),
            "{kind:?}: no frame decoded within 10 s after {iface} came back up: {}\n{}",
            st["counters"],
            d.log()
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    // The setpoints flow again, from the same inputs.
    let again = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    assert_eq!(again["heating_setpoint_c"], before["heating_setpoint_c"]);
    assert!(again["seq"].as_u64() > before["seq"].as_u64());
    let written = bus.written;
    let st = match kind {
        // The daemon's socket stays bound to a downed interface: every
        // frame sent after `up` reaches it.
        Outage::Down => d.wait_status(&s, "every frame after `up` counted", Duration::from_secs(5), |st| {
            counter(st, "frames") - counter(&st_gone, "frames") >= written
        }),
        // A new interface: what was sent before the daemon reopened is
        // nobody's (no socket was bound to it yet).
        Outage::Deleted => d.status(&s),
    };
    let counted = counter(&st, "frames") - counter(&st_gone, "frames");
    report(&format!(
        "link: {kind:?}: {iface} gone {:.1} s; after `up` the first frames went out at +{:.3} s and were decoded by \
         +{recovered:.3} s (upper bound: status polled every ~50 ms); can_reconnects {} → {} (while gone) → {}; \
         frames written after up {written}, counted {counted}",
        up.duration_since(gone).as_secs_f64(),
        first_sent.unwrap_or(f64::NAN),
        counter(&st0, "can_reconnects"),
        counter(&st_gone, "can_reconnects"),
        counter(&st, "can_reconnects"),
    ));
    assert!(
        recovered <= 2.0,
        "{kind:?}: frames decoded again only {recovered:.3} s after the link came up (limit 2 s)"
    );
    assert!(
        counter(&st, "can_reconnects") > counter(&st0, "can_reconnects"),
        "{kind:?}: can_reconnects did not count the recovery: {}",
        st["counters"]
    );
    if kind == Outage::Down {
        // The daemon's socket stays bound to a downed interface: nothing
        // sent after `up` may be lost.
        assert_eq!(
            counted, written,
            "frames written after `up` vs counted: {}",
            st["counters"]
        );
    }
    d.assert_running();
}

#[test]
fn interface_down_and_up_recovers() {
    outage_and_recovery(Outage::Down);
}

#[test]
fn interface_deleted_and_created_again_recovers() {
    outage_and_recovery(Outage::Deleted);
}

// ---------------------------------------------------------------------------
// e. The setpoint as a CAN frame (output.can_message)

/// Whether a HVAC_SETPOINT frame carries a published setpoint, signal by
/// signal, to the signals' resolution (0.03125 K, 1 W); unknown values
/// must be "not available".
fn frame_carries(dbc: &Dbc, fr: &RawFrame, v: &Value) -> Result<(), String> {
    let get = |sig: &str| dbc.try_value(fr, "HVAC_SETPOINT", sig);
    let close = |sig: &str, want: Option<f64>, tol: f64| -> Result<(), String> {
        match (get(sig), want) {
            (Some(a), Some(b)) if (a - b).abs() <= tol + 1e-9 => Ok(()),
            (None, None) => Ok(()),
            (a, b) => Err(format!("{sig}: frame {a:?}, setpoint {b:?}")),
        }
    };
    close("HeatingSetpoint", v["heating_setpoint_c"].as_f64(), 0.03125 / 2.0)?;
    close("CoolingSetpoint", v["cooling_setpoint_c"].as_f64(), 0.03125 / 2.0)?;
    let mode = v["mode"].as_str().map(|m| match m {
        "passive" => 0.0,
        "heating" => 1.0,
        "cooling" => 2.0,
        other => panic!("mode {other:?}"),
    });
    close("Mode", mode, 0.0)?;
    close(
        "RadiantPanels",
        v["rh_on"].as_bool().map(|b| f64::from(u8::from(b))),
        0.0,
    )?;
    let status = match v["status"].as_str() {
        Some("ok") => 0.0,
        Some("degraded") => 1.0,
        Some("fallback") => 2.0,
        Some("stopped") => 15.0,
        other => panic!("status {other:?}"),
    };
    close("Status", Some(status), 0.0)?;
    close("ExpectedPower", v["p_tot_w"].as_f64(), 0.5)
}

#[test]
fn setpoint_frames_go_out_on_the_bus() {
    let _serial = serial();
    let dbc = Dbc::load();
    let out = dbc.0.message("HVAC_SETPOINT").expect("HVAC_SETPOINT in the DBC");
    // A listener on the bus, open before the daemon starts: it sees every
    // frame the daemon sends.
    let listener = open_can(&iface());
    listener.set_read_timeout(Duration::from_millis(100)).unwrap();
    let heard: Arc<Mutex<Vec<RawFrame>>> = Arc::default();
    let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let (h2, d2) = (heard.clone(), done.clone());
    let listen = std::thread::spawn(move || {
        while !d2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(fr) = listener.read_frame() {
                h2.lock().unwrap().push(RawFrame::from(fr));
            }
        }
    });
    let mut d = start_with("can-out", &[edit("output.can_message", "HVAC_SETPOINT")]);
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let got = drive(&mut d, &mut bus, &rx, &dbc, &WINTER);
    // The next published setpoints (every period, 1 s), the inputs kept
    // fresh: all ok, each in a frame.
    let frames = dbc.frames(&WINTER);
    let mut published = vec![got];
    let t0 = Instant::now();
    while published.len() < 4 {
        for fr in &frames {
            bus.send(fr);
        }
        if let Some(v) = next_where(&rx, Duration::from_millis(200), |_| true) {
            assert_eq!(v["status"], "ok", "inputs kept fresh: {v}");
            published.push(v);
        }
        assert!(t0.elapsed() < SLOW, "no periodic setpoints\n{}", d.log());
    }
    std::thread::sleep(Duration::from_millis(500));
    let heard_so_far = heard.lock().unwrap().clone();
    let ours: Vec<&RawFrame> = heard_so_far
        .iter()
        .filter(|fr| dbc.0.match_frame(fr) == Some(out))
        .collect();
    let first = ours.first().expect("no HVAC_SETPOINT frame on the bus");
    // Before any input the daemon publishes its fallback.
    assert_eq!(
        dbc.try_value(first, "HVAC_SETPOINT", "Status"),
        Some(2.0),
        "the first frame, before any input, is a fallback"
    );
    for v in &published {
        let errs: Vec<String> = ours.iter().filter_map(|fr| frame_carries(&dbc, fr, v).err()).collect();
        assert!(
            errs.len() < ours.len(),
            "no frame on the bus carries the setpoint seq {} ({}): {:?}",
            v["seq"],
            v["heating_setpoint_c"],
            errs.last()
        );
    }
    // Every frame the daemon sent is one of its setpoints: ok ones carry
    // the winter case's (all equal, with steady inputs).
    let ok_frames = ours
        .iter()
        .filter(|fr| dbc.try_value(fr, "HVAC_SETPOINT", "Status") == Some(0.0))
        .count();
    let mismatched = ours
        .iter()
        .filter(|fr| dbc.try_value(fr, "HVAC_SETPOINT", "Status") == Some(0.0))
        .filter(|fr| frame_carries(&dbc, fr, &published[0]).is_err())
        .count();
    // The daemon reads its own frames back (local loopback) and counts them.
    let st = d.status(&s);
    report(&format!(
        "can output: {} HVAC_SETPOINT frames on {} ({ok_frames} ok, the first a fallback); the ok ones carry heat < {:.4} °C, \
         cool > {:.4} °C, P_tot {:.0} W as published on Zenoh ({mismatched} differ); the daemon counted {} frames decoded \
         ({} written by the test)",
        ours.len(),
        iface(),
        f(&published[0], &["heating_setpoint_c"]),
        f(&published[0], &["cooling_setpoint_c"]),
        f(&published[0], &["p_tot_w"]),
        counter(&st, "frames_decoded"),
        bus.written,
    ));
    assert!(
        ok_frames >= published.len(),
        "{ok_frames} ok frames for {} ok setpoints",
        published.len()
    );
    assert_eq!(mismatched, 0, "ok frames that differ from the published setpoint");
    assert!(
        counter(&st, "frames_decoded") > bus.written,
        "the daemon's own setpoint frames, looped back, are counted too"
    );
    d.assert_running();
    // At SIGTERM the writer sends what is queued before it stops: the last
    // frame on the bus says "stopped" (Status 3).
    drop(s);
    d.terminate();
    std::thread::sleep(Duration::from_millis(300));
    done.store(true, std::sync::atomic::Ordering::Relaxed);
    listen.join().unwrap();
    let heard = heard.lock().unwrap().clone();
    let last = heard
        .iter()
        .rfind(|fr| dbc.0.match_frame(fr) == Some(out))
        .expect("setpoint frames");
    assert_eq!(
        dbc.try_value(last, "HVAC_SETPOINT", "Status"),
        Some(3.0),
        "the last setpoint frame is the final \"stopped\" one"
    );
}

// ---------------------------------------------------------------------------
// f. Frames the kernel dropped for a daemon too slow: counted

#[test]
fn frames_the_kernel_drops_are_counted() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start("drops");
    let s = d.session();
    wait_can_open(&mut d, &s);
    let mut bus = Bus::open();
    // Freeze the daemon (SIGSTOP): its socket's receive queue fills up and
    // the kernel drops the rest of what is written meanwhile.
    let frames = dbc.frames(&WINTER);
    let backlog0 = backlog_drops();
    d.signal("STOP");
    for i in 0..8000 {
        bus.send(&frames[i % frames.len()]);
        if i % 100 == 99 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    d.signal("CONT");
    let backlog = backlog_drops() - backlog0;
    let written = bus.written;
    let st = d.wait_status(
        &s,
        &format!("frames + can_kernel_drops = {written} written − {backlog} backlog drops"),
        SLOW,
        |st| counter(st, "frames") + counter(st, "can_kernel_drops") + backlog >= written,
    );
    let (counted, dropped) = (counter(&st, "frames"), counter(&st, "can_kernel_drops"));
    report(&format!(
        "kernel drops: {written} frames written while the daemon was stopped: it counted {counted} (its socket's queue), \
         the kernel dropped {dropped} for it (SO_MEMINFO) and {backlog} in its input backlog"
    ));
    assert!(
        dropped > 0,
        "the stopped daemon's socket cannot have queued {written} frames"
    );
    assert_eq!(counted + dropped + backlog, written, "{}", st["counters"]);
    d.assert_running();
}

// ---------------------------------------------------------------------------
// d. canplayer end to end: daemon vs offline replay, Rust vs Python

/// Log seconds of data/service-day.log replayed: the first stop (doors open
/// 64.5–88.7 s, closed at 91.2 s, passenger count at 92.1 s) and 4 s after.
const WINDOW_S: f64 = 96.0;
/// From here on (log seconds) the timeline is steady: doors closed,
/// passengers counted, only the ambient and sun signals moving.
const STEADY_FROM_S: f64 = 92.5;

/// The log's first `WINDOW_S` seconds, on the test interface; returns the
/// file, the lines' timestamps and the frames.
fn write_window(dir: &Path) -> (PathBuf, Vec<f64>, Vec<RawFrame>) {
    let text = std::fs::read_to_string(format!("{ROOT}/data/service-day.log")).unwrap();
    let iface = iface();
    let mut out = String::new();
    let mut times = Vec::new();
    let mut frames = Vec::new();
    for line in text.lines() {
        let rec = hvac_setpoint::can::candump::parse_line(line, 1).unwrap().unwrap();
        let t = rec.timestamp.as_secs_f64();
        if times.first().is_some_and(|&t0| t - t0 >= WINDOW_S) {
            break;
        }
        let hvac_setpoint::can::LogFrame::Can(raw) = rec.frame else {
            panic!("CAN FD in the service-day log: {line}");
        };
        let mut fields = line.splitn(3, ' ');
        let (stamp, _, frame) = (fields.next().unwrap(), fields.next().unwrap(), fields.next().unwrap());
        out.push_str(&format!("{stamp} {iface} {frame}\n"));
        times.push(t);
        frames.push(raw);
    }
    let path = dir.join("window.log");
    std::fs::write(&path, out).unwrap();
    (path, times, frames)
}

#[test]
fn canplayer_replay_matches_offline_replay() {
    let _serial = serial();
    let (python, python_from) = python();
    let dbc = Dbc::load();
    let mut d = start("canplayer");
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    wait_can_open(&mut d, &s);
    let dir = TempDir::new("canplayer");
    let (window, times, frames) = write_window(&dir.0);
    let n = frames.len();

    // The Python subscriber (an independent Zenoh client).
    let endpoint = format!("tcp/127.0.0.1:{}", d.port);
    let key = format!("bus/{VEHICLE}/hvac/setpoint");
    let mut py = Collected::spawn(
        Command::new(&python)
            .arg(format!("{ROOT}/tests/python/subscribe_setpoints.py"))
            .args([endpoint.as_str(), key.as_str(), "1000000", "600"]),
    )
    .unwrap_or_else(|e| panic!("cannot run the Python subscriber with {}: {e}", python.display()));
    let t0 = Instant::now();
    while !py.stderr().contains("# subscribed") {
        if let Some(code) = py.child.try_wait().unwrap() {
            panic!(
                "the Python subscriber ({}) exited ({code}) before subscribing:\n{}",
                python.display(),
                py.stderr()
            );
        }
        assert!(
            t0.elapsed() < SLOW,
            "the Python subscriber did not subscribe:\n{}",
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Its declaration reaches the daemon a moment after it returns: wait
    // for its first setpoint (the daemon publishes every period).
    while py.lines.lock().unwrap().is_empty() {
        assert!(
            t0.elapsed() < SLOW,
            "the Python subscriber received nothing:\n{}",
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let py_ready_s = t0.elapsed().as_secs_f64();

    // Our own receiver: when each frame arrived, for the clock offset
    // between the log and this machine, and for canplayer's jitter.
    let rx_sock = open_can(&iface());
    rx_sock.set_read_timeout(Duration::from_secs(5)).unwrap();
    let arrivals = std::thread::spawn(move || {
        let mut at = Vec::with_capacity(n);
        while at.len() < n {
            match rx_sock.read_frame() {
                Ok(fr) => at.push((unix_now(), RawFrame::from(fr))),
                Err(_) => break, // 5 s of silence: canplayer is done
            }
        }
        at
    });

    let play = Instant::now();
    let player = Command::new("canplayer")
        .arg("-I")
        .arg(&window)
        .output()
        .unwrap_or_else(|e| panic!("cannot run canplayer: {e} (Debian package can-utils)"));
    let play_s = play.elapsed().as_secs_f64();
    assert!(
        player.status.success(),
        "canplayer failed ({}): {}",
        player.status,
        String::from_utf8_lossy(&player.stderr)
    );
    let arrivals = arrivals.join().unwrap();
    assert_eq!(
        arrivals.len(),
        n,
        "our receiver got {} of the {n} frames replayed",
        arrivals.len()
    );
    for (i, ((_, got), want)) in arrivals.iter().zip(&frames).enumerate() {
        assert_eq!(got, want, "frame {i} arrived out of order or changed");
    }
    // Log time → unix time: the smallest delay is the offset; the spread
    // above it is canplayer's (and the kernel's) jitter.
    let lag: Vec<f64> = arrivals.iter().zip(&times).map(|((w, _), t)| w - t).collect();
    let offset = lag.iter().copied().fold(f64::INFINITY, f64::min);
    let mut late: Vec<f64> = lag.iter().map(|l| l - offset).collect();
    late.sort_by(f64::total_cmp);
    let jitter_p99 = late[late.len() * 99 / 100];
    let jitter_max = late[late.len() - 1];

    // Every frame reached the daemon and decoded.
    let st = d.wait_status(&s, &format!("frames = {n}"), Duration::from_secs(20), |st| {
        counter(st, "frames") >= n as u64 && counter(st, "frames_decoded") >= n as u64
    });
    assert_eq!(counter(&st, "frames"), n as u64, "{}", st["counters"]);
    assert_eq!(counter(&st, "frames_decoded"), n as u64, "{}", st["counters"]);

    // The daemon's timeline as the Rust subscriber got it: on until the
    // ambient goes stale after the log's end (so that the last inputs are
    // in a published ok setpoint: the period is 1 s, the stale time 2 s),
    // then SIGTERM, up to "stopped".
    let mut rust: Vec<Msg> = Vec::new();
    let t0 = Instant::now();
    let ambient_stale = |v: &Value| {
        v["status"] == "degraded"
            && v["reasons"].as_array().is_some_and(|r| {
                r.iter()
                    .any(|r| r.as_str().is_some_and(|r| r.starts_with("ambient stale")))
            })
    };
    while !rust.last().is_some_and(|m| ambient_stale(&m.v)) {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(m) => rust.push(m),
            Err(_) => assert!(t0.elapsed() < SLOW, "the ambient did not go stale after the log's end"),
        }
    }
    d.terminate();
    let t0 = Instant::now();
    while !rust.last().is_some_and(|m| m.v["status"] == "stopped") {
        match rx.recv_timeout(Duration::from_secs(1)) {
            Ok(m) => rust.push(m),
            Err(_) => assert!(t0.elapsed() < SLOW, "no 'stopped' setpoint at the Rust subscriber"),
        }
    }
    // … and as the Python subscriber got it.
    let t0 = Instant::now();
    let py_lines = loop {
        let lines = py.lines.lock().unwrap().clone();
        if lines.iter().any(|l| l.contains("\"status\":\"stopped\"")) {
            break lines;
        }
        assert!(
            t0.elapsed() < SLOW,
            "no 'stopped' setpoint at the Python subscriber ({} lines):\n{}",
            lines.len(),
            py.stderr()
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    drop(py);

    // 1. Python and Rust: the same messages, byte for byte, in order.
    let rust_by_seq: BTreeMap<u64, String> = rust
        .iter()
        .map(|m| (m.v["seq"].as_u64().unwrap(), m.text.clone()))
        .collect();
    let py_by_seq: BTreeMap<u64, String> = py_lines
        .iter()
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("the Python subscriber prints JSON");
            (v["seq"].as_u64().unwrap(), l.clone())
        })
        .collect();
    assert_eq!(rust_by_seq.len(), rust.len(), "the Rust subscriber got a seq twice");
    assert_eq!(py_by_seq.len(), py_lines.len(), "the Python subscriber got a seq twice");
    let contiguous = |m: &BTreeMap<u64, String>| {
        let (a, b) = (m.keys().next().unwrap(), m.keys().next_back().unwrap());
        b - a + 1 == m.len() as u64
    };
    assert!(contiguous(&rust_by_seq), "the Rust subscriber missed messages");
    assert!(contiguous(&py_by_seq), "the Python subscriber missed messages");
    let py_first = *py_by_seq.keys().next().unwrap();
    let overlap: Vec<u64> = py_by_seq
        .keys()
        .filter(|k| rust_by_seq.contains_key(k))
        .copied()
        .collect();
    for k in &overlap {
        assert_eq!(py_by_seq[k], rust_by_seq[k], "seq {k}: Python and Rust payloads differ");
    }
    assert_eq!(
        py_by_seq.keys().next_back(),
        rust_by_seq.keys().next_back(),
        "both end at the 'stopped' message"
    );
    // The Python subscriber was there before canplayer started.
    let first_frame_unix = offset + times[0];
    let py_first_t = f(&serde_json::from_str(&py_by_seq[&py_first]).unwrap(), &["time_unix_s"]);
    assert!(
        py_first_t < first_frame_unix,
        "the Python subscriber came too late: its first setpoint at {py_first_t}, the first frame at {first_frame_unix}"
    );

    // 2. The daemon against `hvac-setpoint replay` of the same file.
    let out = Command::new(BIN)
        .arg("replay")
        .arg(&window)
        .args(["--json", "--config"])
        .arg(&d.config)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "replay failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replay: Vec<Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let log0 = times[0];
    // Log seconds of a message: the replay stamps the log's clock, the
    // daemon its own (unix time, mapped through the offset).
    let t_replay = |v: &Value| f(v, &["time_unix_s"]) - log0;
    let t_daemon = |v: &Value| f(v, &["time_unix_s"]) - offset - log0;
    let same_inputs = |a: &Value, b: &Value| {
        ["t_amb_c", "ghi_w_m2", "passengers"]
            .iter()
            .all(|k| a["inputs"][*k]["value"] == b["inputs"][*k]["value"])
    };
    let daemon_ok: Vec<&Value> = rust.iter().map(|m| &m.v).filter(|v| v["status"] == "ok").collect();
    // The daemon's last fresh setpoint has the last frames' inputs.
    let last = *daemon_ok.last().expect("the daemon published ok setpoints");
    let last_of = |msg: &str| {
        frames
            .iter()
            .rev()
            .find(|fr| dbc.0.match_frame(fr) == dbc.0.message(msg))
            .unwrap()
    };
    // The passengers on board the window's counts mean, read from their
    // raw bytes (PGN 64960: byte 1 the type, byte 2 the count): the count
    // on board (type 0), plus boardings (1), minus exitings (2).
    let pc = dbc.0.message("PC");
    let mut on_board = None;
    for fr in frames.iter().filter(|fr| dbc.0.match_frame(fr) == pc) {
        let n = f64::from(fr.data[1]);
        on_board = Some(match (fr.data[0], on_board) {
            (0, _) => n,
            (1, Some(x)) => x + n,
            (2, Some(x)) => f64::max(x - n, 0.0),
            other => panic!("passenger count {other:?} in the window"),
        });
    }
    let want_last = [
        dbc.value(last_of("AMB"), "AMB", "AmbientAirTemp"),
        dbc.value(last_of("AMB2"), "AMB2", "SolarIntensity") / 100.0
            * (dbc.value(last_of("AMB2"), "AMB2", "SolarSensorMax") * 10.0),
        on_board.expect("passenger counts in the window"),
    ];
    for (k, w) in ["t_amb_c", "ghi_w_m2", "passengers"].iter().zip(want_last) {
        assert_eq!(f(last, &["inputs", k, "value"]), w, "the daemon's last {k}");
    }

    // The steady end: each replay setpoint from log STEADY_FROM_S on,
    // against the daemon's setpoint from the same ambient, sun and
    // passengers (the same frames' values, so equal) nearest in log time.
    // The door-open fraction there is the doors' open time over the time
    // since the first door report (doors closed since 91.2 s), so it
    // depends on the instant: compare the open time it implies, fraction ×
    // (t − first DC1), the same 24.2 s in both up to the arrival times of
    // the two door events the daemon stamped (each late by at most the
    // jitter measured above, 10–50 ms): allowed 0.25 s. The setpoints
    // hardly depend on the door fraction (the comfort window sets them; the
    // doors move the power: ≈ 2e-4 K per 0.01 on the cooling setpoint
    // here), and the other inputs are equal, so the setpoints must agree
    // to the table's f32 resolution: allowed 1e-3 K.
    let dc1 = dbc.0.message("DC1");
    let t_dc1 = times[frames.iter().position(|fr| dbc.0.match_frame(fr) == dc1).unwrap()] - log0;
    let open_s = |v: &Value, t: f64| f(v, &["inputs", "door_open_frac", "value"]) * (t - t_dc1);
    let nearest = |r: &Value| {
        let tr = t_replay(r);
        daemon_ok
            .iter()
            .copied()
            .filter(|v| same_inputs(v, r) && (t_daemon(v) - tr).abs() <= 1.5)
            .min_by(|a, b| (t_daemon(a) - tr).abs().total_cmp(&(t_daemon(b) - tr).abs()))
    };
    let mut compared = 0;
    let mut unmatched = 0;
    let (mut d_heat, mut d_cool, mut d_open, mut d_t) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let mut last_pair = None;
    let steady: Vec<&Value> = replay
        .iter()
        .filter(|v| v["status"] == "ok" && t_replay(v) >= STEADY_FROM_S)
        .collect();
    for r in &steady {
        let tr = t_replay(r);
        let Some(dm) = nearest(r) else {
            unmatched += 1;
            continue;
        };
        let td = t_daemon(dm);
        compared += 1;
        d_heat = d_heat.max((f(dm, &["heating_setpoint_c"]) - f(r, &["heating_setpoint_c"])).abs());
        d_cool = d_cool.max((f(dm, &["cooling_setpoint_c"]) - f(r, &["cooling_setpoint_c"])).abs());
        d_open = d_open.max((open_s(dm, td) - open_s(r, tr)).abs());
        d_t = d_t.max((td - tr).abs());
        assert_eq!(dm["mode"], r["mode"], "mode at log {tr:.2} s");
        last_pair = Some((*r, dm));
    }
    // For information: the same over the whole timeline (doors opening
    // and closing: the door fraction moves fast there).
    let (mut all_n, mut all_heat, mut all_cool) = (0, 0.0f64, 0.0f64);
    for r in replay.iter().filter(|v| v["status"] == "ok") {
        if let Some(dm) = nearest(r) {
            all_n += 1;
            all_heat = all_heat.max((f(dm, &["heating_setpoint_c"]) - f(r, &["heating_setpoint_c"])).abs());
            all_cool = all_cool.max((f(dm, &["cooling_setpoint_c"]) - f(r, &["cooling_setpoint_c"])).abs());
        }
    }
    report(&format!(
        "canplayer: {n} frames, {WINDOW_S} s of log, played in {play_s:.1} s; arrival jitter p99 {:.1} ms, max {:.1} ms; \
         daemon counted {} frames, {} decoded; Python subscriber ({}, from {python_from}) ready after {py_ready_s:.1} s",
        jitter_p99 * 1e3,
        jitter_max * 1e3,
        counter(&st, "frames"),
        counter(&st, "frames_decoded"),
        python.display(),
    ));
    report(&format!(
        "canplayer: subscribers: Rust {} messages (seq {}..{}), Python {} (seq {py_first}..), {} in both, payloads identical",
        rust_by_seq.len(),
        rust_by_seq.keys().next().unwrap(),
        rust_by_seq.keys().next_back().unwrap(),
        py_by_seq.len(),
        overlap.len(),
    ));
    let (r_last, d_last) = last_pair.expect("a matched setpoint at the steady end");
    report(&format!(
        "canplayer: daemon vs replay ({} daemon ok setpoints, {} replay setpoints): steady end (log ≥ {STEADY_FROM_S} s) \
         {compared} of {} replay setpoints matched ({unmatched} without a daemon setpoint from the same inputs within 1.5 s): \
         max |Δheat| {d_heat:.2e} K, |Δcool| {d_cool:.2e} K, |Δ door-open time| {:.1} ms (of {:.3} s), |Δt| {d_t:.2} s; \
         last: replay (log {:.2} s) heat < {:.6} cool > {:.6}, daemon (log {:.2} s) heat < {:.6} cool > {:.6}; \
         whole timeline {all_n} matched: max |Δheat| {all_heat:.2e} K, |Δcool| {all_cool:.2e} K",
        daemon_ok.len(),
        replay.len(),
        steady.len(),
        d_open * 1e3,
        open_s(r_last, t_replay(r_last)),
        t_replay(r_last),
        f(r_last, &["heating_setpoint_c"]),
        f(r_last, &["cooling_setpoint_c"]),
        t_daemon(d_last),
        f(d_last, &["heating_setpoint_c"]),
        f(d_last, &["cooling_setpoint_c"]),
    ));
    assert!(
        compared >= 2 && compared * 2 >= steady.len(),
        "too few replay setpoints of the steady end matched: {compared} of {}",
        steady.len()
    );
    assert!(d_open <= 0.25, "door-open time daemon vs replay: {d_open} s");
    assert!(d_heat <= 1e-3, "heating setpoint daemon vs replay: {d_heat} K");
    assert!(d_cool <= 1e-3, "cooling setpoint daemon vs replay: {d_cool} K");
}
