//! The bus's standard interfaces (issue 12) with the real daemon on a real
//! SocketCAN interface (the test VM of `tests/vm/`, or a host with vcan0):
//!
//! - `cm1_commands_carry_the_published_targets` (`cm1.rs`): with `output.cm1` on (at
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
//! - `passenger_counts_of_each_type` (`passengers.rs`): PGN 64960 frames written by hand
//!   (byte 1 the type, byte 2 the count) of types 0, 1, 2, 7 and 0xFF: the
//!   published passengers follow the integration, the unknown types are
//!   counted and ignored.
//! - `cabin_feedback_and_the_not_reaching_reason` (`feedback.rs`): AMB's cab interior
//!   temperature and PGN 65164's humidity are published with each setpoint
//!   (`t_cab_measured_c`, `rh_measured_pct`, the tracking error); a cabin 4
//!   K below its target for longer than `feedback.after_s` (3 s here) makes
//!   the status degraded with the reason; back at its target, ok again.
//!
//! One test at a time on the shared interface (a lock). Figures go to
//! stderr as `bus_interfaces: …`.

#[path = "../common/mod.rs"]
mod common;

mod cm1;
mod feedback;
mod passengers;

use hvac_setpoint::wire::Template;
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
        .declare_subscriber(Template::SETPOINT.key(VEHICLE))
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

/// A PGN 64960 frame written by hand: byte 1 the type, byte 2 the count.
fn pc(kind: u8, count: u8) -> RawFrame {
    RawFrame::new_extended(0x18FD_C021, &[kind, count, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF]).unwrap()
}
