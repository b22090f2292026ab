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
//! - `claims_before_its_first_frame_and_yields_to_a_lower_name`,
//!   `without_an_address_left_it_sends_cannot_claim_and_goes_quiet`,
//!   `other_commanders_are_counted_by_source_and_yielded_to`: the daemon as
//!   a J1939 node (SAE J1939-81 address claim, `[j1939]`) against
//!   can-utils' `cansend` and `j1939acd` playing the other nodes, checked
//!   on a `candump -L` recording of the bus: Address Claimed before the
//!   first CM1, the address given up within 250 ms to a lower NAME (another
//!   claimed, or Cannot Claim and silence on CAN while Zenoh goes on), a
//!   request answered, bad frames survived, and other commanders' CM1
//!   counted by source and yielded to (`cm1_policy = "yield"`) or not
//!   (`"warn"`).
//!
//! The tests share vcan0 (and one takes it down), so they run one at a time
//! (a lock), each with its own daemon, config and Zenoh port. Built only
//! with `--features vcan-tests`; run by `bash tests/vm/can-tests.sh`. They
//! need root for `ip link` (the VM runs them as root), `canplayer`, and a
//! Python with eclipse-zenoh (`HVAC_TEST_PYTHON`, made by `tests/run.sh` or
//! the hook `tests/vm/prepare.d/50-python-venv.sh`). Measured figures go
//! to stderr directly, past the test harness's capture, as `daemon_can: …`.

#[path = "../common/mod.rs"]
mod common;

use hvac_setpoint::wire::Template;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex, mpsc};
use std::time::{Duration, Instant};

use common::python::{Collected, python};
use common::vcan::{BUCKETS, Bus, Dbc, backlog_drops, daemon_on_iface, iface, open_can, serial};
use common::{BIN, Daemon, Edit, ROOT, SLOW, TempDir, counter, edit, f, unix_now};
use hvac_setpoint::can::{DecodeOutcome, RawFrame};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use socketcan::{CanFrame, Socket};
use zenoh::Wait;

const VEHICLE: &str = "can-test-bus";
/// Stale time of ambient, irradiance and doors in the test config (s).
const STALE_S: f64 = 2.0;
// ---------------------------------------------------------------------------
// Helpers

/// A measured figure, written past the harness's output capture.
fn report(line: &str) {
    let _ = writeln!(std::io::stderr(), "daemon_can: {line}");
}

/// The daemon on the test config (`common::vcan::daemon_on_iface`) and
/// `more` edits.
fn start_with(tag: &str, more: &[Edit]) -> Daemon {
    daemon_on_iface(tag, VEHICLE, STALE_S, more)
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
        .declare_subscriber(Template::SETPOINT.key(VEHICLE))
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

mod address_claim;
mod canplayer;
mod cases;
mod junk;
mod kernel_drops;
mod outage;
mod output_frame;
use cases::*;
mod setpoints;
