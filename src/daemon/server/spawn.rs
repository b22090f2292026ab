//! The daemon's supervised tasks: starting each kind (the CAN reader and
//! writer, the stdin reader, the status queryable, the guards of
//! `zenoh.guard`) with what it needs from the daemon, and restarting one
//! that ended unexpectedly after the delay [`tasks::action`] gives. The
//! policy (what is restarted, after how long) is in `daemon/tasks.rs`;
//! this is only its wiring into [`Daemon`].

use std::time::Duration;

use tokio::sync::mpsc;
use tracing::{error, info, warn};

use super::Daemon;
use crate::daemon::counters::Counters;
use crate::daemon::io::guard::{self, GuardedEndpoint};
use crate::daemon::io::j1939_node::{self, NodeConfig};
use crate::daemon::io::{can_socket, stdin_source, zenoh_io};
use crate::daemon::tasks::{self, Action, Exit, TaskEnd, TaskKind};

/// Queued setpoint frames for the CAN writer at most.
const CAN_OUT_QUEUE: usize = 16;

impl Daemon {
    /// Start (or restart) a task of `kind` after `delay`.
    pub(super) fn spawn_task(&mut self, kind: TaskKind, delay: Duration) {
        let cfg = self.loaded.cfg.clone();
        let (mapping, tx, counters, clock) = (
            self.mapping.clone(),
            self.events_tx.clone(),
            self.counters.clone(),
            self.clock,
        );
        let cancel = self.cancel.child_token();
        match kind {
            TaskKind::CanReader => self.tasks.spawn(kind, delay, async move {
                can_socket::run_reader(cfg.can.clone(), mapping, tx, counters, clock, cancel).await;
                TaskEnd::Done
            }),
            TaskKind::CanWriter => {
                let (out_tx, out_rx) = mpsc::channel(CAN_OUT_QUEUE);
                self.can_out = Some(out_tx);
                let (node, shared) = (NodeConfig::from_config(&cfg), self.node.clone());
                self.tasks.spawn(kind, delay, async move {
                    j1939_node::run(node, out_rx, counters, shared, clock).await;
                    TaskEnd::Done
                });
            }
            TaskKind::StdinReader => {
                let reader = stdin_source::spawn(mapping, tx, counters, clock);
                self.tasks.spawn(kind, delay, async move {
                    // At stop nobody waits for the thread (see stdin_source).
                    tokio::select! {
                        _ = cancel.cancelled() => TaskEnd::Done,
                        end = reader => match end {
                            stdin_source::StdinEnd::ReadError(e) => TaskEnd::Failed(e),
                            // A panic is restarted (reading goes on).
                            stdin_source::StdinEnd::ThreadFailed(e) => panic!("{e}"),
                            _ => TaskEnd::Done,
                        },
                    }
                });
            }
            TaskKind::StatusQueryable => {
                let task = zenoh_io::run_status_queryable(
                    self.session.clone(),
                    cfg.key(&cfg.output.status_key),
                    (self.latest.clone(), self.node.clone()),
                    counters,
                    clock,
                    self.config_path.display().to_string(),
                    cancel,
                );
                self.tasks.spawn(kind, delay, async move {
                    match task.await {
                        Ok(()) => TaskEnd::Done,
                        Err(e) => TaskEnd::Failed(e.to_string()),
                    }
                });
            }
            TaskKind::Guard(i) => {
                let task = self.guard_task(self.guarded[i].clone(), None);
                self.tasks.spawn(kind, delay, task);
            }
        }
    }

    /// A guard's task; it binds its listener itself when not given one.
    pub(super) fn guard_task(
        &self,
        ep: GuardedEndpoint,
        listener: Option<tokio::net::TcpListener>,
    ) -> impl Future<Output = TaskEnd> + Send + 'static {
        let (cfg, counters, cancel) = (
            self.loaded.cfg.zenoh.guard.clone(),
            self.counters.clone(),
            self.cancel.child_token(),
        );
        async move {
            let listener = match listener {
                Some(l) => l,
                None => match guard::bind(&ep).await {
                    Ok(l) => l,
                    Err(e) => return TaskEnd::Failed(format!("cannot listen on {}: {e}", ep.public)),
                },
            };
            guard::run(listener, ep, cfg, counters, cancel).await;
            TaskEnd::Done
        }
    }

    /// A supervised task ended while the daemon runs.
    pub fn on_task_exit(&mut self, kind: TaskKind, exit: Exit) {
        match (&exit, tasks::action(kind, &exit)) {
            (Exit::Returned(TaskEnd::Done), Action::Leave) => info!(task = %kind, "task finished"),
            (_, Action::Leave) => warn!(task = %kind, exit = ?exit, "task ended; not restarted"),
            (_, Action::Restart { after }) => {
                Counters::inc(&self.counters.task_restarts);
                error!(task = %kind, exit = ?exit, restart_in = ?after, "task ended unexpectedly, restarting (task_restarts)");
                self.spawn_task(kind, after);
            }
        }
    }
}
