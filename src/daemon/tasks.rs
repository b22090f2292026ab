//! The daemon's tasks under supervision: the CAN reader and writer, the
//! stdin reader, the status queryable and the TLS guards run in one
//! `JoinSet` that the main loop watches. A task that ends while the daemon
//! runs (it returned, or it panicked) is never ignored: it is logged and
//! restarted after a pause (`task_restarts`), except the stdin reader at
//! the end of its input, which has nothing more to read (its inputs then go
//! stale, and the status says so).

use std::collections::HashMap;
use std::time::Duration;

use tokio::task::{Id, JoinSet};

/// Which task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskKind {
    CanReader,
    CanWriter,
    StdinReader,
    StatusQueryable,
    /// The guard of the n-th guarded TLS endpoint.
    Guard(usize),
}

impl std::fmt::Display for TaskKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TaskKind::CanReader => f.write_str("CAN reader"),
            TaskKind::CanWriter => f.write_str("CAN writer"),
            TaskKind::StdinReader => f.write_str("stdin reader"),
            TaskKind::StatusQueryable => f.write_str("status queryable"),
            TaskKind::Guard(i) => write!(f, "TLS guard {i}"),
        }
    }
}

/// What a task returns.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TaskEnd {
    /// It finished its work (cancelled, or its input ended).
    Done,
    /// It could not go on.
    Failed(String),
}

/// How a task ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Exit {
    Returned(TaskEnd),
    Panicked(String),
    Aborted,
}

/// What to do about a task that ended while the daemon runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Restart { after: Duration },
    Leave,
}

/// The pause before a restart (a task that fails at once must not spin).
pub const RESTART_PAUSE: Duration = Duration::from_secs(1);

/// The supervision policy (see the module comment).
pub fn action(kind: TaskKind, exit: &Exit) -> Action {
    match (kind, exit) {
        (_, Exit::Aborted) => Action::Leave,
        (TaskKind::StdinReader, Exit::Returned(_)) => Action::Leave,
        _ => Action::Restart { after: RESTART_PAUSE },
    }
}

/// The supervised set.
#[derive(Default)]
pub struct Tasks {
    set: JoinSet<TaskEnd>,
    kinds: HashMap<Id, TaskKind>,
}

impl Tasks {
    /// Start `task` as `kind`, after `delay` (zero: at once).
    pub fn spawn(&mut self, kind: TaskKind, delay: Duration, task: impl Future<Output = TaskEnd> + Send + 'static) {
        let handle = self.set.spawn(async move {
            if !delay.is_zero() {
                tokio::time::sleep(delay).await;
            }
            task.await
        });
        self.kinds.insert(handle.id(), kind);
    }

    /// The next task to end, and how (None when there are none).
    pub async fn next_exit(&mut self) -> Option<(TaskKind, Exit)> {
        let joined = self.set.join_next_with_id().await?;
        let (id, exit) = match joined {
            Ok((id, end)) => (id, Exit::Returned(end)),
            Err(e) => {
                let id = e.id();
                if e.is_panic() {
                    let payload = e.into_panic();
                    let text = payload
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| payload.downcast_ref::<String>().cloned())
                        .unwrap_or_else(|| "(no message)".into());
                    (id, Exit::Panicked(text))
                } else {
                    (id, Exit::Aborted)
                }
            }
        };
        let kind = self.kinds.remove(&id)?;
        Some((kind, exit))
    }

    pub fn len(&self) -> usize {
        self.set.len()
    }

    pub fn is_empty(&self) -> bool {
        self.set.is_empty()
    }

    /// Wait for all to end within `limit` (after cancellation), aborting
    /// the rest; returns how many were aborted.
    pub async fn join_within(&mut self, limit: Duration) -> usize {
        let n = crate::daemon::shutdown::join_within(&mut self.set, limit).await;
        self.kinds.clear();
        n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn a_task_that_dies_is_reported_with_its_kind_and_restarted() {
        let mut tasks = Tasks::default();
        tasks.spawn(TaskKind::CanReader, Duration::ZERO, async {
            panic!("socket exploded");
        });
        tasks.spawn(TaskKind::StdinReader, Duration::from_millis(20), async {
            TaskEnd::Done
        });
        let (kind, exit) = tasks.next_exit().await.unwrap();
        assert_eq!(kind, TaskKind::CanReader);
        assert_eq!(exit, Exit::Panicked("socket exploded".into()));
        assert_eq!(action(kind, &exit), Action::Restart { after: RESTART_PAUSE });
        let (kind, exit) = tasks.next_exit().await.unwrap();
        assert_eq!((kind, &exit), (TaskKind::StdinReader, &Exit::Returned(TaskEnd::Done)));
        assert_eq!(action(kind, &exit), Action::Leave, "stdin at its end is not restarted");
        assert!(tasks.next_exit().await.is_none());
        // A queryable whose session closed comes back.
        let failed = Exit::Returned(TaskEnd::Failed("closed".into()));
        assert!(matches!(
            action(TaskKind::StatusQueryable, &failed),
            Action::Restart { .. }
        ));
    }

    #[tokio::test]
    async fn join_within_aborts_what_does_not_stop() {
        let mut tasks = Tasks::default();
        tasks.spawn(TaskKind::CanWriter, Duration::ZERO, std::future::pending());
        tasks.spawn(TaskKind::CanReader, Duration::ZERO, async { TaskEnd::Done });
        let t0 = std::time::Instant::now();
        assert_eq!(tasks.join_within(Duration::from_millis(100)).await, 1);
        assert!(t0.elapsed() < Duration::from_secs(1));
        assert!(tasks.is_empty());
    }
}
