//! `can.interface = "-"`: CAN frames as text lines on standard input, for
//! a host without SocketCAN (`candump -L can0 | ssh edge hvac-setpoint
//! serve`) and for the throughput bench. Any text format of
//! [`crate::can::logformat`] is taken (`candump -L`, candump's screen
//! format with or without timestamps, ASC, TRC, CSV), detected from the
//! first line that tells; the frames are stamped on the daemon's clock as
//! they arrive, whatever timestamps the lines carry.
//!
//! The lines are read on a thread of the daemon's own, not on tokio's
//! blocking pool: a read from a quiet pipe can block for ever, and a
//! runtime waits for its blocking pool at shutdown, so SIGTERM would wait
//! for the pipe. Nothing waits for this thread: at stop the process ends
//! with it blocked in `read`. Lines are bytes of at most a candump line's
//! length ([`crate::bounded_io`]); a line that is too long, not UTF-8 or
//! not a frame of the detected format is counted (`stdin_lines_malformed`), logged
//! (rate-limited) and skipped, and reading goes on. Only the end of the
//! input or a read error ends it.

use std::sync::Arc;

use tokio::sync::{mpsc, oneshot};
use tracing::{info, warn};

use crate::can::{CandumpError, LogFrame, LogReader};
use crate::daemon::can_mapping::{CanMapping, SharedMapping, arrival, current};
use crate::daemon::clock::Clock;
use crate::daemon::counters::Counters;
use crate::daemon::event::Event;

/// Why the reader stopped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StdinEnd {
    /// End of input: nobody will write more.
    Closed,
    /// The pipeline is gone (the daemon is stopping).
    PipelineGone,
    /// Reading failed.
    ReadError(String),
    /// The thread could not start, or it panicked.
    ThreadFailed(String),
}

/// Start the reader thread; the returned future resolves when it ends.
pub fn spawn(
    mapping: SharedMapping,
    tx: mpsc::Sender<Event>,
    counters: Arc<Counters>,
    clock: Clock,
) -> impl Future<Output = StdinEnd> + Send + 'static {
    let (done_tx, done_rx) = oneshot::channel();
    let started = std::thread::Builder::new().name("stdin-candump".into()).spawn(move || {
        let end = read_all(std::io::stdin().lock(), &mapping, &tx, &counters, clock);
        let _ = done_tx.send(end);
    });
    async move {
        if let Err(e) = started {
            return StdinEnd::ThreadFailed(format!("cannot start the stdin reader thread: {e}"));
        }
        done_rx
            .await
            .unwrap_or_else(|_| StdinEnd::ThreadFailed("the stdin reader thread panicked".into()))
    }
}

/// Read log lines from `input` until it ends (blocking).
pub fn read_all(
    input: impl std::io::BufRead,
    mapping: &SharedMapping,
    tx: &mpsc::Sender<Event>,
    counters: &Counters,
    clock: Clock,
) -> StdinEnd {
    for rec in LogReader::live(input) {
        match rec {
            Ok(rec) => match rec.frame {
                LogFrame::Can(raw) => {
                    let ev = arrival(&raw, clock.now_s(), &current(mapping), counters);
                    if !ev.is_empty() && tx.blocking_send(ev).is_err() {
                        return StdinEnd::PipelineGone;
                    }
                }
                LogFrame::Fd(_) => CanMapping::on_unsupported_frame(counters),
            },
            Err(CandumpError::Io { line, source }) => {
                warn!(line, error = %source, "stdin: cannot read standard input; no more CAN frames");
                return StdinEnd::ReadError(source.to_string());
            }
            Err(CandumpError::Malformed { line, reason }) => {
                Counters::inc(&counters.stdin_lines_malformed);
                warn!(line, %reason, "stdin: not a candump line, skipped (stdin_lines_malformed)");
            }
        }
    }
    info!("stdin closed: no more CAN frames");
    StdinEnd::Closed
}
