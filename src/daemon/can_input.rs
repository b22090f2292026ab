//! CAN input: the configured DBC signals mapped to model inputs, and the
//! tokio task that reads a SocketCAN interface, decodes every frame, counts
//! it in exactly one bucket, and reopens the interface whenever it fails
//! (down, deleted, not yet there) without the daemon restarting.

use std::sync::{Arc, RwLock};
use std::time::Duration;

use socketcan::SocketOptions;
use socketcan::tokio::CanSocket;
use tokio::sync::mpsc;
use tracing::{info, warn};

use super::config::{CanConfig, DaemonConfig, Source};
use super::counters::Counters;
use super::message::{SetpointMessage, Status};
use super::pipeline::{InputId, Reading};
use super::serve::Event;
use crate::can::{DecodeOutcome, Decoder, MessageIndex, RawFrame, SignalId, SignalReading};
use crate::solver::Mode;

/// The signals of the optional CAN setpoint output (`output.can_message`,
/// e.g. HVAC_SETPOINT of config/bus.dbc).
struct SetpointOutput {
    message: MessageIndex,
    /// HeatingSetpoint, CoolingSetpoint, Mode, RadiantPanels, Status,
    /// ExpectedPower.
    signals: [SignalId; 6],
}

/// The decoder, which of its signals feed which input, and the optional
/// setpoint output message.
pub struct CanMapping {
    pub decoder: Option<Decoder>,
    map: Vec<(SignalId, InputId)>,
    output: Option<SetpointOutput>,
}

impl CanMapping {
    /// Load the DBC (when CAN is used) and resolve the configured signals;
    /// an unknown message or signal is an error naming it.
    pub fn new(cfg: &DaemonConfig) -> Result<Self, String> {
        let i = &cfg.inputs;
        let uses_can = [&i.ambient, &i.irradiance, &i.passengers, &i.doors]
            .iter()
            .any(|s| s.source == Source::Can);
        if !cfg.can.enabled && !uses_can {
            return Ok(CanMapping {
                decoder: None,
                map: Vec::new(),
                output: None,
            });
        }
        let decoder = Decoder::from_dbc_file(&cfg.dbc).map_err(|e| e.to_string())?;
        let mut map = Vec::new();
        let mut add = |name: &str, message: &Option<String>, signal: &Option<String>, input| -> Result<(), String> {
            let (m, s) = (
                message.as_deref().unwrap_or_default(),
                signal.as_deref().unwrap_or_default(),
            );
            let id = decoder.signal(m, s).ok_or_else(|| {
                format!(
                    "inputs.{name}: no signal {s:?} in message {m:?} of {}; check the DBC or the config",
                    cfg.dbc.display()
                )
            })?;
            map.push((id, input));
            Ok(())
        };
        for (name, spec, input) in [
            ("ambient", &i.ambient, InputId::Ambient),
            ("irradiance", &i.irradiance, InputId::Irradiance),
            ("passengers", &i.passengers, InputId::Passengers),
            ("doors", &i.doors, InputId::Doors),
        ] {
            if spec.source == Source::Can {
                add(name, &spec.message, &spec.signal, input)?;
                if input == InputId::Irradiance {
                    add(name, &spec.message, &spec.max_signal, InputId::IrradianceMax)?;
                }
            }
        }
        let name = cfg.output.can_message.as_str();
        let output = if name.is_empty() {
            None
        } else {
            let message = decoder
                .message(name)
                .ok_or_else(|| format!("output.can_message: no message {name:?} in {}", cfg.dbc.display()))?;
            let mut signals = Vec::new();
            for sig in [
                "HeatingSetpoint",
                "CoolingSetpoint",
                "Mode",
                "RadiantPanels",
                "Status",
                "ExpectedPower",
            ] {
                signals.push(decoder.signal_in(message, sig).ok_or_else(|| {
                    format!(
                        "output.can_message: message {name:?} of {} has no signal {sig:?}",
                        cfg.dbc.display()
                    )
                })?);
            }
            Some(SetpointOutput {
                message,
                signals: signals.try_into().expect("six signals"),
            })
        };
        Ok(CanMapping {
            decoder: Some(decoder),
            map,
            output,
        })
    }

    /// The setpoint as the configured output frame (None without one).
    /// Unknown quantities (fallback) go out as J1939 "not available".
    pub fn setpoint_frame(&self, m: &SetpointMessage) -> Option<RawFrame> {
        let (decoder, out) = (self.decoder.as_ref()?, self.output.as_ref()?);
        let mut enc = decoder.encoder(out.message);
        let [heat, cool, mode, rh, status, power] = out.signals;
        let mode_raw = m.mode.map(|x| match x {
            Mode::Passive => 0.0,
            Mode::Heating => 1.0,
            Mode::Cooling => 2.0,
        });
        let status_raw = match m.status {
            Status::Ok => 0.0,
            Status::Degraded => 1.0,
            Status::Fallback => 2.0,
            Status::Stopped => 15.0,
        };
        for (id, v) in [
            (heat, Some(m.heating_setpoint_c)),
            (cool, Some(m.cooling_setpoint_c)),
            (mode, mode_raw),
            (rh, m.rh_on.map(|b| if b { 1.0 } else { 0.0 })),
            (status, Some(status_raw)),
            (power, m.p_tot_w),
        ] {
            let ok = match v {
                Some(v) if v.is_finite() => enc.set(id, v).is_ok(),
                _ => enc.set_not_available(id).is_ok(),
            };
            if !ok {
                return None;
            }
        }
        Some(enc.frame())
    }

    /// Decode a frame, count it, and hand each mapped signal to `emit`.
    pub fn on_frame(&self, frame: &RawFrame, counters: &Counters, mut emit: impl FnMut(InputId, Reading)) {
        Counters::inc(&counters.frames);
        let Some(decoder) = &self.decoder else {
            Counters::inc(&counters.frames_unknown_id);
            return;
        };
        let outcome = decoder.decode(frame, |id, reading| {
            if let Some(&(_, input)) = self.map.iter().find(|(s, _)| *s == id) {
                emit(
                    input,
                    match reading {
                        SignalReading::Value(v) => Reading::Value(v),
                        SignalReading::NotAvailable | SignalReading::Error => Reading::Missing,
                    },
                );
            }
        });
        Counters::inc(match outcome {
            DecodeOutcome::Decoded { .. } => &counters.frames_decoded,
            DecodeOutcome::UnknownId => &counters.frames_unknown_id,
            DecodeOutcome::WrongDlc { .. } => &counters.frames_bad_dlc,
            DecodeOutcome::ErrorFrame => &counters.frames_error,
            DecodeOutcome::RemoteFrame => &counters.frames_remote,
            DecodeOutcome::Invalid => &counters.frames_unsupported,
        });
    }
}

/// Decode one frame and queue its readings; false when the pipeline is gone.
async fn forward(
    raw: &RawFrame,
    t_s: f64,
    mapping: &RwLock<Arc<CanMapping>>,
    tx: &mpsc::Sender<Event>,
    counters: &Counters,
) -> bool {
    let m = mapping.read().unwrap_or_else(|p| p.into_inner()).clone();
    let mut events = [None; 4];
    let mut n = 0;
    m.on_frame(raw, counters, |input, reading| {
        if n < events.len() {
            events[n] = Some(Event { t_s, input, reading });
            n += 1;
        }
    });
    for ev in events.into_iter().flatten() {
        if tx.send(ev).await.is_err() {
            return false;
        }
    }
    true
}

/// `interface = "-"`: frames as candump -L lines on standard input (for a
/// host without SocketCAN, e.g. `candump -L can0 | ssh edge hvac-setpoint
/// serve`, and for the throughput bench). Malformed lines are counted as
/// unsupported frames and skipped.
async fn run_stdin(
    mapping: Arc<RwLock<Arc<CanMapping>>>,
    tx: mpsc::Sender<Event>,
    counters: Arc<Counters>,
    now: Box<dyn Fn() -> f64 + Send + Sync>,
) {
    use tokio::io::AsyncBufReadExt;
    let mut lines = tokio::io::BufReader::new(tokio::io::stdin()).lines();
    let mut line_no = 0;
    loop {
        match lines.next_line().await {
            Ok(Some(line)) => {
                line_no += 1;
                match crate::can::candump::parse_line(&line, line_no) {
                    Ok(Some(rec)) => {
                        if let crate::can::LogFrame::Can(raw) = rec.frame {
                            if !forward(&raw, now(), &mapping, &tx, &counters).await {
                                return;
                            }
                        } else {
                            Counters::inc(&counters.frames);
                            Counters::inc(&counters.frames_unsupported);
                        }
                    }
                    Ok(None) => {}
                    Err(e) => {
                        Counters::inc(&counters.frames);
                        Counters::inc(&counters.frames_unsupported);
                        warn!("stdin: {e}");
                    }
                }
            }
            Ok(None) => {
                info!("stdin closed: no more CAN frames");
                return;
            }
            Err(e) => {
                warn!("stdin: {e}");
                return;
            }
        }
    }
}

/// Write setpoint frames to `cfg.interface`, reopening it after a failure
/// (a frame that cannot be written is dropped: the next one supersedes it).
pub async fn run_writer(cfg: CanConfig, mut rx: mpsc::Receiver<RawFrame>) {
    let retry = Duration::from_millis(cfg.reconnect_interval_ms.max(10));
    let mut sock: Option<CanSocket> = None;
    while let Some(raw) = rx.recv().await {
        if sock.is_none() {
            sock = CanSocket::open(&cfg.interface).ok();
        }
        let (Some(s), Ok(frame)) = (&sock, socketcan::CanFrame::try_from(raw)) else {
            tokio::time::sleep(retry).await;
            continue;
        };
        if let Err(e) = s.write_frame(frame).await {
            warn!(interface = %cfg.interface, "cannot send the setpoint frame, reopening: {e}");
            sock = None;
        }
    }
}

/// How long a silent CAN socket waits before it checks its interface.
const IDLE_CHECK: Duration = Duration::from_secs(1);
/// Read the kernel's drop count of the socket every this many frames (and
/// when it goes silent).
const DROPS_EVERY: u32 = 1024;

// Socket options from <asm-generic/socket.h>, the values of all of Linux's
// CAN platforms but MIPS, SPARC, PA-RISC and Alpha (which the daemon does
// not target); libc does not export them on every target.
const SO_RCVBUF: libc::c_int = 8;
const SO_RCVBUFFORCE: libc::c_int = 33;
const SO_MEMINFO: libc::c_int = 55;

/// Ask for a receive queue of `bytes` on the socket (`can.receive_buffer_bytes`),
/// as candump's `-r` does: SO_RCVBUF, which the kernel caps at
/// net.core.rmem_max, then SO_RCVBUFFORCE past the cap (allowed with
/// CAP_NET_ADMIN). Returns what the kernel granted; it reports twice the
/// request, the other half being its bookkeeping.
fn set_receive_buffer(sock: &CanSocket, bytes: u64) -> std::io::Result<u64> {
    let want = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX / 2);
    sock.set_socket_option_int(libc::SOL_SOCKET, SO_RCVBUF, want)?;
    let mut got = sock.get_socket_option_int(libc::SOL_SOCKET, SO_RCVBUF)?;
    if i64::from(got) < 2 * i64::from(want)
        && sock
            .set_socket_option_int(libc::SOL_SOCKET, SO_RCVBUFFORCE, want)
            .is_ok()
    {
        got = sock.get_socket_option_int(libc::SOL_SOCKET, SO_RCVBUF)?;
    }
    Ok(u64::try_from(got).unwrap_or(0))
}

/// Frames the kernel dropped on this socket since it was opened because
/// its receive queue was full (`sk_drops`; a reader too slow for the bus).
/// Read with getsockopt(SO_MEMINFO), which socketcan and nix do not wrap:
/// hence the one libc call.
fn kernel_drops(sock: &impl std::os::fd::AsRawFd) -> Option<u64> {
    const N: usize = libc::SK_MEMINFO_DROPS as usize + 1;
    let mut info = [0u32; N];
    let mut len = std::mem::size_of_val(&info) as libc::socklen_t;
    // SAFETY: `info` is a writable buffer of `len` bytes, and the kernel
    // writes at most `len` bytes into it (and the length it wrote into `len`).
    let rc = unsafe {
        libc::getsockopt(
            sock.as_raw_fd(),
            libc::SOL_SOCKET,
            SO_MEMINFO,
            info.as_mut_ptr().cast(),
            &mut len,
        )
    };
    (rc == 0 && len as usize >= std::mem::size_of_val(&info)).then_some(u64::from(info[N - 1]))
}

/// Read `cfg.interface` forever, reopening it after any failure.
pub async fn run(
    cfg: CanConfig,
    mapping: Arc<RwLock<Arc<CanMapping>>>,
    tx: mpsc::Sender<Event>,
    counters: Arc<Counters>,
    now: Box<dyn Fn() -> f64 + Send + Sync>,
) {
    if cfg.interface == "-" {
        return run_stdin(mapping, tx, counters, now).await;
    }
    let retry = Duration::from_millis(cfg.reconnect_interval_ms.max(10));
    let mut failures = 0u64;
    // Kernel drops of the sockets before this one.
    let mut drops_before = 0u64;
    let ifindex = |name: &str| socketcan::CanAddr::from_iface(name).ok().map(|a| a.ifindex());
    loop {
        let opened = socketcan::CanAddr::from_iface(&cfg.interface)
            .and_then(|addr| CanSocket::open_addr(&addr).map(|sock| (sock, addr.ifindex())));
        match opened {
            Ok((sock, index)) => {
                Counters::inc(&counters.can_reconnects);
                info!(interface = %cfg.interface, "CAN interface open");
                // The kernel hands error frames (bus-off, error-passive,
                // bus errors) only to sockets that ask for them: ask, so
                // that they are counted (`frames_error`).
                if let Err(e) = sock.set_error_filter_accept_all() {
                    warn!(interface = %cfg.interface, "cannot receive CAN error frames: {e}");
                }
                if cfg.receive_buffer_bytes > 0 {
                    match set_receive_buffer(&sock, cfg.receive_buffer_bytes) {
                        Ok(got) if got >= 2 * cfg.receive_buffer_bytes => {
                            info!(interface = %cfg.interface, "CAN receive queue {got} bytes");
                        }
                        Ok(got) => warn!(
                            interface = %cfg.interface,
                            "CAN receive queue {got} bytes, less than the {} asked for (can.receive_buffer_bytes): \
                             raise net.core.rmem_max (systemd/60-hvac-setpoint.conf)",
                            cfg.receive_buffer_bytes
                        ),
                        Err(e) => warn!(interface = %cfg.interface, "cannot set the CAN receive queue: {e}"),
                    }
                }
                failures = 0;
                let mut since_drops = 0u32;
                let mut drops = 0u64;
                let mut update_drops = |sock: &CanSocket| {
                    if let Some(d) = kernel_drops(sock) {
                        if d > drops {
                            warn!(interface = %cfg.interface, "the kernel dropped {} CAN frames: the daemon reads too slowly", d - drops);
                        }
                        drops = d;
                        counters
                            .can_kernel_drops
                            .store(drops_before + d, std::sync::atomic::Ordering::Relaxed);
                    }
                };
                loop {
                    // The kernel reports a deleted interface (ENODEV) as an
                    // error readiness only, which this read never wakes up
                    // for: a silent socket checks every second that its
                    // interface is still there, the same one.
                    match tokio::time::timeout(IDLE_CHECK, sock.read_frame()).await {
                        Err(_) => {
                            update_drops(&sock);
                            since_drops = 0;
                            if ifindex(&cfg.interface) != Some(index) {
                                warn!(interface = %cfg.interface, "CAN interface gone (deleted or replaced), reopening");
                                break;
                            }
                        }
                        Ok(Ok(frame)) => {
                            if !forward(&RawFrame::from(frame), now(), &mapping, &tx, &counters).await {
                                return; // the pipeline is gone: stopping
                            }
                            since_drops += 1;
                            if since_drops == DROPS_EVERY {
                                update_drops(&sock);
                                since_drops = 0;
                            }
                        }
                        Ok(Err(e)) if e.kind() == std::io::ErrorKind::NetworkDown => {
                            // The interface went down (reported on the first
                            // read after it came back up). The socket stays
                            // bound and already holds the frames since `up`:
                            // read on (reopening would drop them).
                            Counters::inc(&counters.can_reconnects);
                            warn!(interface = %cfg.interface, "CAN interface was down and is back: {e}");
                        }
                        Ok(Err(e)) => {
                            warn!(interface = %cfg.interface, "CAN read failed, reopening: {e}");
                            break;
                        }
                    }
                }
                update_drops(&sock);
                drops_before += drops;
            }
            Err(e) => {
                // Log the first failure and then every 60th, not every retry.
                if failures.is_multiple_of(60) {
                    warn!(interface = %cfg.interface, "cannot open CAN interface (retrying every {retry:?}): {e}");
                }
                failures += 1;
            }
        }
        tokio::time::sleep(retry).await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::pipeline::Pipeline;
    use crate::table::Table;
    use std::path::Path;

    #[test]
    fn setpoint_frame_round_trips_through_the_dbc() {
        let text = include_str!("../../config/daemon.toml")
            .replace(
                "dbc = \"bus.dbc\"",
                concat!("dbc = \"", env!("CARGO_MANIFEST_DIR"), "/config/bus.dbc\""),
            )
            .replace("can_message = \"\"", "can_message = \"HVAC_SETPOINT\"");
        let cfg = DaemonConfig::from_toml_str(&text, Path::new("daemon.toml")).unwrap();
        let mapping = CanMapping::new(&cfg).unwrap();
        let table = Table::load(concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table")).unwrap();
        let counters = Arc::new(Counters::default());
        let mut p = Pipeline::new(Arc::new(cfg), Arc::new(table), counters, 0.0).unwrap();
        p.on_reading(0.0, InputId::Ambient, Reading::Value(-3.0));
        let m = p.poll(0.0, 0.0).unwrap();
        let frame = mapping.setpoint_frame(&m).unwrap();
        let decoder = mapping.decoder.as_ref().unwrap();
        let mut got = Vec::new();
        decoder.decode(&frame, |id, r| got.push((decoder.qualified_name(id), r)));
        let value = |name: &str| got.iter().find(|(n, _)| n.ends_with(name)).unwrap().1;
        let heat = value("HeatingSetpoint").value().unwrap();
        assert!(
            (heat - m.heating_setpoint_c).abs() <= 0.03125 / 2.0 + 1e-9,
            "{heat} vs {}",
            m.heating_setpoint_c
        );
        assert_eq!(value("Mode"), SignalReading::Value(1.0)); // heating
        assert_eq!(value("Status"), SignalReading::Value(1.0)); // degraded: optional inputs missing
        assert!(matches!(value("ExpectedPower"), SignalReading::Value(_)));
    }
}
