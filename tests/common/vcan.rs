//! The CAN side of the daemon tests that run on a real SocketCAN interface
//! (`tests/daemon_can/`, `benches/daemon_vcan.rs`; in the test VM of
//! `tests/vm/` or on a host with vcan0): the interface's name, one test at
//! a time on it, the daemon on it with the tests' edits, the counters'
//! frame buckets, a counting frame writer, and frames encoded through
//! `config/bus.dbc`.

use std::sync::{Mutex, MutexGuard};
use std::time::Duration;

use hvac_setpoint::can::{Decoder, RawFrame};
use socketcan::{CanFrame, CanSocket, Socket};

use super::{Daemon, Edit, ROOT, edit, shipped_config};

/// The six frame buckets of the counters; every frame lands in one.
pub const BUCKETS: [&str; 6] = [
    "frames_decoded",
    "frames_unknown_id",
    "frames_bad_dlc",
    "frames_error",
    "frames_remote",
    "frames_unsupported",
];

/// One test at a time on the shared interface (a failed test must not
/// block the others: a poisoned lock is taken anyway).
pub fn serial() -> MutexGuard<'static, ()> {
    static SERIAL: Mutex<()> = Mutex::new(());
    SERIAL.lock().unwrap_or_else(|p| p.into_inner())
}

/// The daemon of `vehicle` on the test config: `config/daemon.toml` as
/// shipped (CAN inputs, DBC signals, clamping, plausibility, fallback) on
/// the test interface, τ = 0 for ambient and irradiance (conditioned =
/// decoded), no effective rate limit, ambient, irradiance and doors stale
/// after `stale_s`; and `more` edits.
pub fn daemon_on_iface(tag: &str, vehicle: &str, stale_s: f64, more: &[Edit]) -> Daemon {
    let mut edits = vec![edit("can.interface", iface()), edit("output.rate_limit_k_per_min", 1e6)];
    for input in ["ambient", "irradiance"] {
        edits.push(edit(format!("inputs.{input}.tau_s"), 0.0));
    }
    for input in ["ambient", "irradiance", "doors"] {
        edits.push(edit(format!("inputs.{input}.stale_after_s"), stale_s));
    }
    edits.extend(more.iter().cloned());
    Daemon::spawn(tag, vehicle, |_, port| shipped_config(vehicle, port, &edits), |_, _| {})
}

/// The test interface: `CAN_RIG_IFACE`, else vcan0.
pub fn iface() -> String {
    std::env::var("CAN_RIG_IFACE").unwrap_or_else(|_| "vcan0".to_owned())
}

pub fn open_can(iface: &str) -> CanSocket {
    CanSocket::open(iface).unwrap_or_else(|e| {
        panic!(
            "cannot open the SocketCAN interface {iface}: {e}. These tests need a vcan \
             interface: run them with `bash tests/vm/can-tests.sh` (it uses the host's vcan0, \
             or boots the test VM when this kernel has no CAN; see tests/vm/README.md)"
        )
    })
}

/// A writer on the CAN interface that counts what it wrote.
pub struct Bus {
    pub sock: CanSocket,
    pub written: u64,
}

impl Bus {
    pub fn open() -> Bus {
        Bus {
            sock: open_can(&iface()),
            written: 0,
        }
    }

    /// Write one frame (retrying while the queue is full). Once this
    /// returns, the kernel has the frame: vcan hands it to every other
    /// socket on the interface.
    pub fn send(&mut self, raw: &RawFrame) {
        let frame = CanFrame::try_from(*raw).unwrap_or_else(|e| panic!("{raw:?} is no CAN frame: {e}"));
        let mut tries = 0;
        loop {
            match self.sock.write_frame(&frame) {
                Ok(()) => break,
                Err(e) if e.raw_os_error() == Some(libc::ENOBUFS) && tries < 1000 => {
                    // The interface's queue is full for a moment.
                    tries += 1;
                    std::thread::sleep(Duration::from_millis(1));
                }
                Err(e) => panic!("write {raw:?} to {}: {e}", iface()),
            }
        }
        self.written += 1;
    }
}

/// `config/bus.dbc`, and frames encoded through it.
pub struct Dbc(pub Decoder);

impl Dbc {
    pub fn load() -> Dbc {
        Dbc(Decoder::from_dbc_file(format!("{ROOT}/config/bus.dbc")).expect("load config/bus.dbc"))
    }

    /// A frame of `message` with these physical signal values (none may
    /// need clamping).
    pub fn frame(&self, message: &str, signals: &[(&str, f64)]) -> RawFrame {
        let d = &self.0;
        let m = d
            .message(message)
            .unwrap_or_else(|| panic!("no message {message} in the DBC"));
        let mut e = d.encoder(m);
        for &(name, v) in signals {
            let id = d
                .signal(message, name)
                .unwrap_or_else(|| panic!("no signal {message}.{name}"));
            let enc = e.set(id, v).unwrap();
            assert!(!enc.clamped, "{message}.{name} = {v} was clamped");
        }
        e.frame()
    }

    /// The decoded value of one signal in a frame (None: not in it, or
    /// "not available").
    pub fn try_value(&self, frame: &RawFrame, message: &str, signal: &str) -> Option<f64> {
        let want = self.0.signal(message, signal)?;
        let mut got = None;
        self.0.decode(frame, |id, r| {
            if id == want {
                got = r.value();
            }
        });
        got
    }

    /// The decoded value of one signal in a frame.
    pub fn value(&self, frame: &RawFrame, message: &str, signal: &str) -> f64 {
        self.try_value(frame, message, signal)
            .unwrap_or_else(|| panic!("{message}.{signal} not decoded from {frame:?}"))
    }
}

/// Packets the kernel's per-CPU input backlogs dropped so far (the second
/// column of /proc/net/softnet_stat, hex, one line per CPU): vcan's
/// loopback goes through them, so a frame dropped there reached no socket.
pub fn backlog_drops() -> u64 {
    std::fs::read_to_string("/proc/net/softnet_stat")
        .unwrap_or_default()
        .lines()
        .filter_map(|l| l.split_whitespace().nth(1))
        .filter_map(|v| u64::from_str_radix(v, 16).ok())
        .sum()
}
