//! The bus's standard interfaces (issue 12) with the real daemon on a real
//! SocketCAN interface (the test VM of `tests/vm/`, or a host with vcan0):
//!
//! - `cm1_commands_carry_the_published_targets`: with `output.cm1` on (at
//!   250 ms, addresses 0x28 → 0x1A, not the shipped ones) and
//!   HVAC_SETPOINT too, a listener on vcan0 hears the daemon's CM1 frames,
//!   decoded by python `cantools` through `config/bus.dbc` (an independent
//!   decoder; the identifier split by `cantools.j1939`) and by hand from
//!   the raw bytes: priority 6, PGN 57344, the configured addresses, the fan
//!   speed "not requested", bytes 4–8 all ones; the temperature command
//!   equals the `t_cab_target_c` of the Zenoh setpoints (the fallback's
//!   middle before any input, the heating setpoint in a winter case, the
//!   cooling setpoint in a summer case); one frame per period; the last
//!   frame, after SIGTERM, "not available".
//! - `passenger_counts_of_each_type`: PGN 64960 frames written by hand
//!   (byte 1 the type, byte 2 the count) of types 0, 1, 2, 7 and 0xFF: the
//!   published passengers follow the integration, the unknown types are
//!   counted and ignored.
//! - `cabin_feedback_and_the_not_reaching_reason`: AMB's cab interior
//!   temperature and PGN 65164's humidity are published with each setpoint
//!   (`t_cab_measured_c`, `rh_measured_pct`, the tracking error); a cabin 4
//!   K below its target for longer than `feedback.after_s` (3 s here) makes
//!   the status degraded with the reason; back at its target, ok again.
//!
//! One test at a time on the shared interface (a lock). Figures go to
//! stderr as `bus_interfaces: …`.

mod common;

use std::io::Write;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use common::python::python;
use common::vcan::{Bus, Dbc, daemon_on_iface, iface, open_can, serial};
use common::{Daemon, Edit, ROOT, SLOW, counter, edit, f, unix_now};
use hvac_setpoint::can::RawFrame;
use serde_json::Value;
use socketcan::Socket;
use zenoh::Wait;

const VEHICLE: &str = "bus-if-test";
const STALE_S: f64 = 2.0;

fn report(line: &str) {
    let _ = writeln!(std::io::stderr(), "bus_interfaces: {line}");
}

/// The daemon on the test config (`common::vcan::daemon_on_iface`) and
/// `more` edits.
fn start_with(tag: &str, more: &[Edit]) -> Daemon {
    daemon_on_iface(tag, VEHICLE, STALE_S, more)
}

/// Every setpoint, with the unix time it arrived.
fn subscribe(s: &zenoh::Session) -> (zenoh::pubsub::Subscriber<()>, mpsc::Receiver<(f64, Value)>) {
    let (tx, rx) = mpsc::channel();
    let sub = s
        .declare_subscriber(format!("bus/{VEHICLE}/hvac/setpoint"))
        .callback(move |sample| {
            let v: Value = serde_json::from_slice(&sample.payload().to_bytes()).expect("JSON setpoint");
            let _ = tx.send((unix_now(), v));
        })
        .wait()
        .unwrap();
    (sub, rx)
}

/// A listener on the interface, open before the daemon: every frame heard,
/// with its arrival time.
struct Listener {
    heard: Arc<Mutex<Vec<(f64, RawFrame)>>>,
    done: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Listener {
    fn start() -> Listener {
        let sock = open_can(&iface());
        sock.set_read_timeout(Duration::from_millis(100)).unwrap();
        let heard: Arc<Mutex<Vec<(f64, RawFrame)>>> = Arc::default();
        let done = Arc::new(AtomicBool::new(false));
        let (h, d) = (heard.clone(), done.clone());
        let thread = std::thread::spawn(move || {
            while !d.load(Ordering::Relaxed) {
                if let Ok(fr) = sock.read_frame() {
                    h.lock().unwrap().push((unix_now(), RawFrame::from(fr)));
                }
            }
        });
        Listener {
            heard,
            done,
            thread: Some(thread),
        }
    }

    fn frames(&self) -> Vec<(f64, RawFrame)> {
        self.heard.lock().unwrap().clone()
    }
}

impl Drop for Listener {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Inputs of one case: AMB (ambient, optionally the cabin), AMB2, DC1
/// (doors closed), and an absolute passenger count unless `None`.
fn case_frames(
    dbc: &Dbc,
    ambient_c: f64,
    intensity_pct: f64,
    cabin_c: Option<f64>,
    on_board: Option<u8>,
) -> Vec<RawFrame> {
    let mut amb = vec![("AmbientAirTemp", ambient_c)];
    if let Some(c) = cabin_c {
        amb.push(("CabInteriorTemp", c));
    }
    let mut frames = vec![
        dbc.frame("AMB", &amb),
        dbc.frame("AMB2", &[("SolarIntensity", intensity_pct), ("SolarSensorMax", 100.0)]),
        dbc.frame("DC1", &[("PositionOfDoors", 2.0)]),
    ];
    frames.extend(on_board.map(|n| pc(0, n)));
    frames
}

/// Send `frames` every 200 ms until a setpoint satisfies `pred`; every
/// setpoint received meanwhile goes to `seen` (that one too).
fn drive(
    d: &mut Daemon,
    bus: &mut Bus,
    rx: &mpsc::Receiver<(f64, Value)>,
    seen: &mut Vec<(f64, Value)>,
    frames: &[RawFrame],
    what: &str,
    pred: impl Fn(&Value) -> bool,
) -> (f64, Value) {
    let t0 = Instant::now();
    loop {
        for fr in frames {
            bus.send(fr);
        }
        let until = Instant::now() + Duration::from_millis(200);
        while let Some(left) = until.checked_duration_since(Instant::now()) {
            match rx.recv_timeout(left) {
                Ok((t, v)) => {
                    seen.push((t, v.clone()));
                    if pred(&v) {
                        return (t, v);
                    }
                }
                Err(_) => break,
            }
        }
        d.assert_running();
        assert!(
            t0.elapsed() < SLOW,
            "no setpoint where {what} within {SLOW:?}\n{}",
            d.log()
        );
    }
}

/// The CM1 frames heard, decoded by python cantools: (arrival, decoded).
fn cantools_decode(frames: &[(f64, RawFrame)]) -> (String, Vec<(f64, Value)>) {
    let (py, _) = python();
    let mut child = Command::new(&py)
        .arg(format!("{ROOT}/tests/python/decode_frames.py"))
        .arg(format!("{ROOT}/config/bus.dbc"))
        .arg("CM1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", py.display()));
    let mut input = String::new();
    for (t, fr) in frames {
        let data: String = fr.data[..usize::from(fr.len)]
            .iter()
            .map(|b| format!("{b:02X}"))
            .collect();
        input.push_str(&format!("{t:.6} {:08X} {data}\n", fr.id));
    }
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "decode_frames.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines = std::str::from_utf8(&out.stdout).unwrap().lines();
    let head: Value = serde_json::from_str(lines.next().expect("a header line")).unwrap();
    let decoded: Vec<(f64, Value)> = lines
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .map(|v| (f(&v, &["t"]), v))
        .collect();
    assert_eq!(decoded.len(), frames.len(), "one decoded line per frame");
    (head["cantools"].as_str().unwrap_or("?").to_owned(), decoded)
}

/// The target rule (issue 12), applied to a published message.
fn rule_target(v: &Value) -> f64 {
    let (heat, cool) = (f(v, &["heating_setpoint_c"]), f(v, &["cooling_setpoint_c"]));
    match v["mode"].as_str() {
        Some("heating") => heat,
        Some("cooling") => cool,
        Some("passive") => f(v, &["t_cab_c"]).clamp(heat, cool),
        _ => (heat + cool) / 2.0,
    }
}

#[test]
fn cm1_commands_carry_the_published_targets() {
    let _serial = serial();
    let dbc = Dbc::load();
    let cm1 = dbc.0.message("CM1").expect("CM1 in the DBC");
    let sp = dbc.0.message("HVAC_SETPOINT").unwrap();
    let listener = Listener::start();
    let mut d = start_with(
        "cm1",
        &[
            edit("output.cm1.enabled", true),
            edit("output.cm1.period_ms", 250),
            edit("output.cm1.source_address", 0x28),
            edit("output.cm1.destination_address", 0x1A),
            edit("output.can_message", "HVAC_SETPOINT"),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let mut published: Vec<(f64, Value)> = Vec::new();
    // Before any input: the fallback (no mode), for 1.5 s.
    let t_start = Instant::now();
    while t_start.elapsed() < Duration::from_millis(1500) {
        if let Ok(m) = rx.recv_timeout(Duration::from_millis(100)) {
            published.push(m);
        }
    }
    assert!(
        published
            .iter()
            .all(|(_, v)| v["status"] == "fallback" && v["mode"].is_null())
    );
    // Winter (heating), then, after the inputs went stale, summer (cooling):
    // 3 s of steady inputs each.
    let mut phases = Vec::new();
    for (name, ambient, sun, mode) in [
        ("winter", -8.46875, 12.4, "heating"),
        ("summer", 31.59375, 71.6, "cooling"),
    ] {
        if name == "summer" {
            std::thread::sleep(Duration::from_secs_f64(STALE_S + 0.5));
            published.extend(rx.try_iter());
        }
        let frames = case_frames(&dbc, ambient, sun, None, Some(12));
        drive(
            &mut d,
            &mut bus,
            &rx,
            &mut published,
            &frames,
            &format!("{name} ok"),
            |v| v["status"] == "ok" && v["mode"] == mode,
        );
        let steady_from = unix_now();
        while unix_now() - steady_from < 3.0 {
            for fr in &frames {
                bus.send(fr);
            }
            std::thread::sleep(Duration::from_millis(200));
            published.extend(rx.try_iter());
        }
        phases.push((name, mode, steady_from, unix_now()));
    }
    let st = d.status(&s);
    let heard_at_status = listener
        .frames()
        .iter()
        .filter(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .count();
    d.terminate();
    std::thread::sleep(Duration::from_millis(300));
    published.extend(rx.try_iter());
    let stopped_at = published
        .iter()
        .find(|(_, v)| v["status"] == "stopped")
        .map(|(t, _)| *t)
        .expect("a stopped setpoint");
    let heard = listener.frames();
    drop(listener);
    let ours: Vec<(f64, RawFrame)> = heard
        .iter()
        .filter(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .copied()
        .collect();
    let setpoint_frames = heard.iter().filter(|(_, fr)| dbc.0.match_frame(fr) == Some(sp)).count();
    let (version, decoded) = cantools_decode(&ours);

    // Every frame: the identifier and the fixed bytes, by cantools and by hand.
    for ((_, fr), (_, v)) in ours.iter().zip(&decoded) {
        assert_eq!(
            (v["priority"].as_u64(), v["pgn"].as_u64()),
            (Some(6), Some(57344)),
            "{v}"
        );
        assert_eq!((v["da"].as_u64(), v["sa"].as_u64()), (Some(0x1A), Some(0x28)), "{v}");
        assert_eq!(fr.id, 0x18E0_1A28, "by hand: priority 6, PF 0xE0, DA 0x1A, SA 0x28");
        assert!(fr.extended && fr.len == 8 && fr.data[3..] == [0xFF; 5], "{fr:?}");
        assert_eq!(v["raw"]["RequestedPercentFanSpeed"], 255, "fan speed not requested");
        assert_eq!(fr.data[0], 0xFF);
        let by_hand = f64::from(u16::from_le_bytes([fr.data[1], fr.data[2]])) * 0.03125 - 273.0;
        let raw = v["raw"]["CabInteriorTempCommand"].as_u64().unwrap();
        if raw != 0xFFFF {
            assert_eq!(f(v, &["phys", "CabInteriorTempCommand"]), by_hand);
        }
    }
    // The last frame came after the stopped setpoint's HVAC_SETPOINT frame
    // (Status 3, byte 6 bits 1-4): "not available".
    let (t_last, last) = decoded.last().expect("CM1 frames on the bus");
    assert_eq!(
        last["raw"]["CabInteriorTempCommand"], 0xFFFF,
        "the last CM1: not available"
    );
    let stopped_frame = heard
        .iter()
        .position(|(_, fr)| dbc.0.match_frame(fr) == Some(sp) && fr.data[5] & 0x0F == 3)
        .expect("the stopped HVAC_SETPOINT frame");
    let last_cm1 = heard
        .iter()
        .rposition(|(_, fr)| dbc.0.match_frame(fr) == Some(cm1))
        .unwrap();
    assert!(last_cm1 > stopped_frame, "the n/a CM1 after the stopped setpoint frame");
    let commands = &decoded[..decoded.len() - 1];
    assert!(
        commands
            .iter()
            .all(|(_, v)| v["raw"]["CabInteriorTempCommand"] != 0xFFFF)
    );

    // Each command is the target of a setpoint published within the
    // 1.5 s before it (the CM1 period repeats the latest), and the target
    // follows the rule.
    for (_, v) in &published {
        let want = rule_target(v);
        assert!(
            (f(v, &["t_cab_target_c"]) - want).abs() < 1e-9,
            "target {} vs rule {want}: {v}",
            v["t_cab_target_c"]
        );
    }
    let half_lsb = 0.03125 / 2.0 + 1e-9;
    // (From the first setpoint this subscriber got: the daemon published
    // before it subscribed.)
    let first_seen = published[0].0;
    for (t, v) in commands.iter().filter(|(t, _)| *t >= first_seen) {
        let cmd = f(v, &["phys", "CabInteriorTempCommand"]);
        let matched = published
            .iter()
            .filter(|(tp, _)| *tp <= t + 0.3 && *tp >= t - 1.5)
            .any(|(_, m)| (f(m, &["t_cab_target_c"]) - cmd).abs() <= half_lsb);
        let near: Vec<String> = published
            .iter()
            .filter(|(tp, _)| (tp - t).abs() <= 3.0)
            .map(|(tp, m)| format!("{:+.3} s {} {}", tp - t, m["status"], m["t_cab_target_c"]))
            .collect();
        assert!(
            matched,
            "the CM1 command {cmd} °C at {t} matches no setpoint published just before: {near:?}"
        );
    }
    // The steady phases: every command is the phase's heating/cooling setpoint.
    let mut lines = Vec::new();
    for (name, mode, from, to) in &phases {
        let ok: Vec<&Value> = published
            .iter()
            .filter(|(t, v)| t >= from && t <= to && v["status"] == "ok")
            .map(|(_, v)| v)
            .collect();
        let key = if *mode == "heating" {
            "heating_setpoint_c"
        } else {
            "cooling_setpoint_c"
        };
        let want = f(ok.first().expect("ok setpoints in the phase"), &[key]);
        let in_phase: Vec<f64> = commands
            .iter()
            .filter(|(t, _)| t >= &(from + 0.3) && t <= to)
            .map(|(_, v)| f(v, &["phys", "CabInteriorTempCommand"]))
            .collect();
        assert!(
            in_phase.len() >= 9,
            "{name}: {} CM1 frames in 3 s at 250 ms",
            in_phase.len()
        );
        assert!(
            in_phase.iter().all(|c| (c - want).abs() <= half_lsb),
            "{name}: {in_phase:?} vs {key} {want}"
        );
        lines.push(format!("{name} {} frames = {key} {want:.4} °C", in_phase.len()));
    }
    let fallback_cmd = f(&commands[0].1, &["phys", "CabInteriorTempCommand"]);
    assert!(
        (fallback_cmd - 22.5).abs() <= half_lsb,
        "before any input: the middle of 19–26 °C, got {fallback_cmd}"
    );
    // One frame per period.
    let mut gaps: Vec<f64> = commands.windows(2).map(|w| w[1].0 - w[0].0).collect();
    gaps.sort_by(f64::total_cmp);
    let (p50, max) = (gaps[gaps.len() / 2], gaps[gaps.len() - 1]);
    assert!(
        (0.2..=0.3).contains(&p50),
        "median CM1 interval {p50} s (period 0.25 s)"
    );
    assert!(max < 1.0, "longest CM1 interval {max} s");
    let counted = counter(&st, "can_out_cm1_frames") as i64;
    assert!(
        (counted - heard_at_status as i64).abs() <= 1,
        "can_out_cm1_frames {counted} vs {heard_at_status} heard"
    );
    assert!(
        setpoint_frames >= published.len() - 1,
        "HVAC_SETPOINT frames {setpoint_frames} for {} setpoints",
        published.len()
    );
    report(&format!(
        "cm1: {} CM1 frames decoded by cantools {version} (and by hand): 0x18E01A28, fan 0xFF, first {fallback_cmd} °C \
         (fallback), {}; interval p50 {:.0} ms, max {:.0} ms; last frame not available, {:.0} ms after the stopped \
         setpoint; {setpoint_frames} HVAC_SETPOINT frames beside them",
        ours.len(),
        lines.join(", "),
        p50 * 1e3,
        max * 1e3,
        (t_last - stopped_at) * 1e3,
    ));
}

/// A PGN 64960 frame written by hand: byte 1 the type, byte 2 the count.
fn pc(kind: u8, count: u8) -> RawFrame {
    RawFrame::new_extended(0x18FD_C021, &[kind, count, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]).unwrap()
}

#[test]
fn passenger_counts_of_each_type() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start_with("pc", &[]);
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let inputs = case_frames(&dbc, -8.46875, 12.4, None, None);
    let mut seen = Vec::new();
    let passengers = |v: &Value| v["inputs"]["passengers"]["value"].as_f64();
    let mut log = Vec::new();
    // (type, count, occupancy after it; None: ignored, counted unknown).
    for (kind, n, want) in [
        (0u8, 40u8, Some(40.0)),
        (1, 3, Some(43.0)), // on the code before issue 12: 3
        (2, 10, Some(33.0)),
        (7, 99, None),
        (0xFF, 50, None),
        (2, 40, Some(0.0)),
        (0, 31, Some(31.0)),
    ] {
        let unknown0 = counter(&d.status(&s), "passenger_counts_unknown_type");
        bus.send(&pc(kind, n));
        match want {
            Some(w) => {
                let (_, v) = drive(
                    &mut d,
                    &mut bus,
                    &rx,
                    &mut seen,
                    &inputs,
                    &format!("passengers {w}"),
                    |v| v["status"] != "fallback" && passengers(v) == Some(w),
                );
                log.push(format!("type {kind} count {n} → {w}"));
                if kind == 0 && w == 31.0 {
                    assert_eq!(v["passenger_count"]["last_drift"], -31.0, "{}", v["passenger_count"]);
                }
                if w == 0.0 {
                    assert_eq!(v["passenger_count"]["clamped_since_absolute"], 7.0);
                }
            }
            None => {
                let st = d.wait_status(&s, "the unknown type counted", SLOW, |st| {
                    counter(st, "passenger_counts_unknown_type") > unknown0
                });
                let before = st["latest"]["inputs"]["passengers"]["value"].as_f64();
                // The next setpoints keep the count.
                let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "a setpoint after it", |v| {
                    v["seq"].as_u64() > st["latest"]["seq"].as_u64()
                });
                assert_eq!(passengers(&v), before, "type {kind} must not change the count");
                log.push(format!("type {kind} count {n} ignored"));
            }
        }
    }
    let st = d.status(&s);
    let c = &st["counters"];
    assert_eq!(
        (
            counter(&st, "passenger_counts_on_board"),
            counter(&st, "passenger_counts_boarding"),
            counter(&st, "passenger_counts_exiting"),
            counter(&st, "passenger_counts_unknown_type")
        ),
        (2, 1, 2, 2),
        "{c}"
    );
    report(&format!("passenger counts on {}: {}", iface(), log.join("; ")));
    d.assert_running();
}

#[test]
fn cabin_feedback_and_the_not_reaching_reason() {
    let _serial = serial();
    let dbc = Dbc::load();
    let mut d = start_with(
        "cabin",
        &[
            edit("feedback.after_s", 3.0),
            edit("feedback.cabin_temperature.tau_s", 0.0),
            edit("feedback.cabin_temperature.stale_after_s", STALE_S),
            edit("feedback.cabin_humidity.stale_after_s", STALE_S),
        ],
    );
    let s = d.session();
    let (_sub, rx) = subscribe(&s);
    d.wait_status(&s, "the CAN socket open", SLOW, |st| counter(st, "can_reconnects") >= 1);
    let mut bus = Bus::open();
    let mut seen = Vec::new();
    let inputs = case_frames(&dbc, -8.46875, 12.4, None, Some(12));
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &inputs, "ok", |v| v["status"] == "ok");
    assert!(
        v["t_cab_measured_c"].is_null() && v["rh_measured_pct"].is_null(),
        "nothing measured yet: {v}"
    );
    assert_eq!(v["rh_table_pct"], 40.0, "config/bus.toml comfort.phi_cab_pct");
    let target = f(&v, &["t_cab_target_c"]);
    // 4 K below the target (on the 0.03125 K grid), RH 45.2 % (113 × 0.4).
    let cold = ((target - 4.0) / 0.03125).round() * 0.03125;
    let mut frames = case_frames(&dbc, -8.46875, 12.4, Some(cold), Some(12));
    let aai = RawFrame::new_extended(0x18FE_8C19, &[0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 113, 0xFF]).unwrap();
    frames.push(aai);
    let by_hand = f64::from(u16::from_le_bytes([frames[0].data[1], frames[0].data[2]])) * 0.03125 - 273.0;
    assert_eq!(by_hand, cold);
    let t0 = unix_now();
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &frames, "the cabin measured", |v| {
        v["t_cab_measured_c"].as_f64() == Some(cold)
    });
    assert_eq!(
        v["rh_measured_pct"].as_f64().map(|x| (x * 10.0).round() / 10.0),
        Some(45.2),
        "{v}"
    );
    assert!((f(&v, &["t_cab_error_k"]) - (cold - target)).abs() < 1e-9);
    assert_eq!(v["status"], "ok", "not yet longer than after_s: {}", v["reasons"]);
    let (t_deg, v) = drive(
        &mut d,
        &mut bus,
        &rx,
        &mut seen,
        &frames,
        "degraded: not reaching",
        |v| v["status"] == "degraded",
    );
    let reasons = v["reasons"].to_string();
    assert!(
        reasons.contains("below its target") && reasons.contains("not reaching"),
        "{reasons}"
    );
    assert!(f(&v, &["t_cab_off_target_s"]) > 3.0);
    let after_s = t_deg - t0;
    assert!(after_s > 3.0, "degraded after {after_s} s, before after_s = 3 s");
    // Back at the target: ok again.
    let at_target = ((target / 0.03125).round()) * 0.03125;
    let mut frames = case_frames(&dbc, -8.46875, 12.4, Some(at_target), Some(12));
    frames.push(aai);
    let (_, v) = drive(&mut d, &mut bus, &rx, &mut seen, &frames, "ok at the target", |v| {
        v["status"] == "ok"
    });
    assert!(v["t_cab_off_target_s"].is_null() && f(&v, &["t_cab_error_k"]).abs() <= 0.03125);
    report(&format!(
        "cabin: target {target:.4} °C; cabin {cold} °C, RH 45.2 % published as measured; degraded 'not reaching' \
         {after_s:.2} s after the first cold frame (after_s 3 s); ok again at the target"
    ));
    d.assert_running();
}
