//! SocketCAN I/O: the reader task that receives every frame of the
//! configured interface, hands it to the (pure) [`CanMapping`] and queues
//! its readings for the pipeline, reopening the interface whenever it
//! fails (down, deleted, not yet there) without the daemon restarting; and
//! [`OutFrame`], what the writer (`j1939_node`, which claims the daemon's
//! J1939 address before it sends) is given. The reader stops when its
//! cancellation token fires.

use std::sync::Arc;
use std::time::Duration;

use socketcan::SocketOptions;
use socketcan::tokio::CanSocket;
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tracing::{info, warn};

use crate::can::RawFrame;
use crate::daemon::can_mapping::{SharedMapping, forward};
use crate::daemon::clock::Clock;
use crate::daemon::config::CanConfig;
use crate::daemon::counters::Counters;
use crate::daemon::event::Event;

/// A frame for the writer, and which output it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutFrame {
    pub raw: RawFrame,
    /// A CM1 command (counted also in `can_out_cm1_frames`), not the
    /// setpoint message.
    pub cm1: bool,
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

/// Read `cfg.interface` until `cancel` fires or the pipeline is gone,
/// reopening it after any failure.
pub async fn run_reader(
    cfg: CanConfig,
    mapping: SharedMapping,
    tx: mpsc::Sender<Event>,
    counters: Arc<Counters>,
    clock: Clock,
    cancel: CancellationToken,
) {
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
                    warn!(interface = %cfg.interface, error = %e, "cannot receive CAN error frames");
                }
                if cfg.receive_buffer_bytes > 0 {
                    match set_receive_buffer(&sock, cfg.receive_buffer_bytes) {
                        Ok(got) if got >= 2 * cfg.receive_buffer_bytes => {
                            info!(interface = %cfg.interface, bytes = got, "CAN receive queue");
                        }
                        Ok(got) => warn!(
                            interface = %cfg.interface,
                            bytes = got,
                            asked = cfg.receive_buffer_bytes,
                            "CAN receive queue smaller than can.receive_buffer_bytes asks: \
                             raise net.core.rmem_max (systemd/60-hvac-setpoint.conf)"
                        ),
                        Err(e) => warn!(interface = %cfg.interface, error = %e, "cannot set the CAN receive queue"),
                    }
                }
                failures = 0;
                let mut since_drops = 0u32;
                let mut drops = 0u64;
                let mut update_drops = |sock: &CanSocket| {
                    if let Some(d) = kernel_drops(sock) {
                        if d > drops {
                            warn!(interface = %cfg.interface, dropped = d - drops, "the kernel dropped CAN frames: the daemon reads too slowly (can_kernel_drops)");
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
                    let read = tokio::select! {
                        _ = cancel.cancelled() => return,
                        r = tokio::time::timeout(IDLE_CHECK, sock.read_frame()) => r,
                    };
                    match read {
                        Err(_) => {
                            update_drops(&sock);
                            since_drops = 0;
                            if ifindex(&cfg.interface) != Some(index) {
                                warn!(interface = %cfg.interface, "CAN interface gone (deleted or replaced), reopening");
                                break;
                            }
                        }
                        Ok(Ok(frame)) => {
                            if !forward(&RawFrame::from(frame), clock.now_s(), &mapping, &tx, &counters).await {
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
                            warn!(interface = %cfg.interface, error = %e, "CAN interface was down and is back");
                        }
                        Ok(Err(e)) => {
                            warn!(interface = %cfg.interface, error = %e, "CAN read failed, reopening");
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
                    warn!(interface = %cfg.interface, error = %e, retry = ?retry, failures, "cannot open the CAN interface, retrying");
                }
                failures += 1;
            }
        }
        tokio::select! {
            _ = cancel.cancelled() => return,
            _ = tokio::time::sleep(retry) => {}
        }
    }
}
