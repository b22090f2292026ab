//! Graceful stop, after tokio's mini-redis: one cancellation token for the
//! whole daemon, which every task watches (child tokens), and the future
//! the command line gives `serve` to say "stop now" (SIGTERM or SIGINT; a
//! test gives its own). Stopping is ordered by the server: the last
//! message out, then the tasks cancelled and joined within a deadline.

use std::time::Duration;

use tokio::signal::unix::{SignalKind, signal};
use tokio::task::JoinSet;
use tracing::warn;

pub use tokio_util::sync::CancellationToken;

/// Resolves on the first SIGTERM or SIGINT (what `systemctl stop` and a
/// terminal's Ctrl-C send). An error if the handlers cannot be installed.
pub fn on_signals() -> std::io::Result<impl Future<Output = ()> + Send + 'static> {
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    Ok(async move {
        tokio::select! {
            _ = term.recv() => {}
            _ = int.recv() => {}
        }
    })
}

/// Wait for every task of `set` for at most `limit`, then abort the rest;
/// returns how many had to be aborted.
pub async fn join_within<T: 'static>(set: &mut JoinSet<T>, limit: Duration) -> usize {
    let deadline = tokio::time::Instant::now() + limit;
    while !set.is_empty() {
        match tokio::time::timeout_at(deadline, set.join_next()).await {
            Ok(Some(_)) => {}
            Ok(None) => break,
            Err(_) => {
                let n = set.len();
                warn!(tasks = n, "tasks still running at the stop deadline: aborted");
                set.abort_all();
                while set.join_next().await.is_some() {}
                return n;
            }
        }
    }
    0
}
