//! systemd notifications (READY, WATCHDOG, STATUS, STOPPING; crate
//! sd-notify) sent from a thread of their own. A datagram send to the
//! notify socket blocks while the socket's queue is full, and a notify
//! socket nobody reads (a broken supervisor, a test harness) must not stall
//! the daemon's loop: the loop only queues a note, never waits. A note
//! that does not fit the small queue is dropped (the next watchdog ping or
//! status line supersedes it) and logged. If the loop itself stalls, its
//! watchdog pings stop, and systemd restarts the daemon, as it should.
//! Without NOTIFY_SOCKET (not under systemd) nothing is started.

use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::Duration;

use sd_notify::NotifyState;
use tracing::warn;

/// What the daemon tells systemd.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Note {
    Ready,
    Watchdog,
    Status(String),
    Stopping,
}

/// Queued notes at most (a few watchdog periods' worth).
const QUEUE: usize = 16;

/// The notification thread's handle; `None` inside when not under systemd.
pub struct Notifier {
    inner: Option<(SyncSender<Note>, JoinHandle<()>, Receiver<()>)>,
}

impl Notifier {
    /// Start the thread when NOTIFY_SOCKET is set.
    pub fn start() -> Notifier {
        if std::env::var_os("NOTIFY_SOCKET").is_none() {
            return Notifier { inner: None };
        }
        let (tx, rx) = mpsc::sync_channel::<Note>(QUEUE);
        let (done_tx, done_rx) = mpsc::channel();
        let thread = std::thread::Builder::new().name("sd-notify".into()).spawn(move || {
            for note in rx {
                let state = match &note {
                    Note::Ready => NotifyState::Ready,
                    Note::Watchdog => NotifyState::Watchdog,
                    Note::Status(s) => NotifyState::Status(s),
                    Note::Stopping => NotifyState::Stopping,
                };
                if let Err(e) = sd_notify::notify(&[state]) {
                    warn!("systemd notify failed: {e}");
                }
            }
            let _ = done_tx.send(());
        });
        match thread {
            Ok(handle) => Notifier {
                inner: Some((tx, handle, done_rx)),
            },
            Err(e) => {
                warn!("cannot start the systemd notification thread, not notifying: {e}");
                Notifier { inner: None }
            }
        }
    }

    /// Queue a note; never blocks.
    pub fn send(&self, note: Note) {
        let Some((tx, _, _)) = &self.inner else { return };
        match tx.try_send(note) {
            Ok(()) => {}
            Err(TrySendError::Full(n)) => {
                warn!("systemd is not reading its notify socket: {n:?} dropped");
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// Send what is queued (the last note, STOPPING, included), waiting at
    /// most `limit` for a notify socket that does not read.
    pub fn finish(self, limit: Duration) {
        let Some((tx, handle, done)) = self.inner else { return };
        drop(tx);
        if done.recv_timeout(limit).is_ok() {
            let _ = handle.join();
        } else {
            warn!("systemd notifications still pending after {limit:?}: left behind");
        }
    }
}
