//! `hvac-setpoint serve`: the online daemon as one type with one method
//! per event. [`run`] starts it and drives it until its shutdown future
//! resolves:
//!
//! - an input event (CAN reader, stdin reader or Zenoh subscriber, all
//!   through one queue) → [`Daemon::on_input`]: the pipeline, then a
//!   message if one is due;
//! - the publish deadline (the period after the last message: at least
//!   one message every `output.period_ms`) → [`Daemon::on_tick`];
//! - SIGHUP → [`Daemon::on_reload`]: everything read and checked on a
//!   blocking thread, then [`Daemon::on_reload_loaded`] applies it as a
//!   whole, or refuses it as a whole (`server/reload.rs`);
//! - the CM1 period (`output.cm1.period_ms`) → [`Daemon::on_cm1_tick`]:
//!   the latest published setpoint's target as a J1939 CM1 command,
//!   through the CAN writer;
//! - a supervised task that ended → [`Daemon::on_task_exit`] (the tasks
//!   are started and restarted in `server/spawn.rs`);
//! - a depot sample (departure, plugged in) → [`Daemon::on_depot_sample`],
//!   a plan made on a blocking thread → [`Daemon::on_plan_done`]
//!   (`server/depot.rs`);
//! - the watchdog and the log-summary timers;
//! - shutdown → [`Daemon::shutdown`]: a final "stopped" message (and CAN
//!   frame, and a CM1 saying "not available": the controller goes back to
//!   its own setpoint), the tasks cancelled and joined within a deadline,
//!   the liveliness token withdrawn after it (never before: see
//!   `STOP_LINGER`).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use tokio::signal::unix::{SignalKind, signal};
use tokio::sync::mpsc;
use tracing::{info, warn};

use crate::daemon::can_mapping::{SharedMapping, current};
use crate::daemon::clock::{Clock, unix_now_s};
use crate::daemon::counters::Counters;
use crate::daemon::depot::{Depot, LocalClock};
use crate::daemon::error::DaemonError;
use crate::daemon::event::Event;
use crate::daemon::io::can_socket::OutFrame;
use crate::daemon::io::fd_limit;
use crate::daemon::io::guard::{self, GuardedEndpoint};
use crate::daemon::io::j1939_node;
use crate::daemon::io::notify::{Note, Notifier};
use crate::daemon::io::zenoh_io::{self, DepotSample, Latest};
use crate::daemon::load::{Loaded, load_all};
use crate::daemon::pipeline::Pipeline;
use crate::daemon::shutdown::CancellationToken;
use crate::daemon::status::{NodeShared, SharedNode};
use crate::daemon::tasks::{TaskKind, Tasks};
use crate::wire::Template;
use crate::wire::setpoint::{SetpointMessage, Status};

mod depot;
mod reload;
mod spawn;

/// Queued input events at most (a burst of about 1 s of a saturated bus).
const EVENT_QUEUE: usize = 8192;
/// Queued depot samples at most (departures and plugged-in states come
/// a few a day; more is a flood, dropped and counted).
const DEPOT_QUEUE: usize = 64;
/// Events taken from the queue before the pipeline is evaluated once.
const DRAIN_MAX: usize = 4096;
/// How long the tasks get to stop after the final message.
const STOP_DEADLINE: Duration = Duration::from_secs(1);
/// How long after the final message the liveliness token is withdrawn
/// (see [`Daemon::shutdown`]): far more than a hop takes to pass a message
/// on (well under a millisecond on the host, some 150 ms on a slow
/// cellular link), far less than a service manager's stop timeout.
const STOP_LINGER: Duration = Duration::from_millis(500);

/// The running daemon.
pub struct Daemon {
    config_path: PathBuf,
    loaded: Loaded,
    pipeline: Pipeline,
    counters: Arc<Counters>,
    clock: Clock,
    session: zenoh::Session,
    publisher: zenoh_ext::AdvancedPublisher<'static>,
    token: zenoh::liveliness::LivelinessToken,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    latest: Latest,
    mapping: SharedMapping,
    events_tx: mpsc::Sender<Event>,
    events_rx: mpsc::Receiver<Event>,
    can_out: Option<mpsc::Sender<OutFrame>>,
    /// The J1939 node's status (address claim, other commanders).
    node: SharedNode,
    /// The CM1 period, and the period it was set for.
    cm1_timer: tokio::time::Interval,
    cm1_period_ms: u64,
    tasks: Tasks,
    cancel: CancellationToken,
    notifier: Notifier,
    guarded: Vec<GuardedEndpoint>,
    last_status: Option<Status>,
    /// A reload being read and checked, and whether another was asked for
    /// meanwhile.
    reloading: Option<tokio::task::JoinHandle<Result<Loaded, DaemonError>>>,
    reload_again: bool,
    /// Depot preconditioning (`[depot]` enabled): the state machine, the
    /// plan's publisher, its sequence number, its samples, a plan being
    /// made.
    depot: Option<Depot>,
    depot_publisher: Option<zenoh::pubsub::Publisher<'static>>,
    depot_seq: u64,
    /// Held so that the depot queue stays open (its receiver never ends).
    _depot_tx: mpsc::Sender<DepotSample>,
    depot_rx: mpsc::Receiver<DepotSample>,
    planning: Option<depot::Planning>,
}

/// Run the daemon for the config at `config_path` until `shutdown`
/// resolves (the command line passes SIGTERM/SIGINT; tests their own).
pub async fn run(config_path: PathBuf, shutdown: impl Future<Output = ()>) -> Result<(), DaemonError> {
    let mut hup = signal(SignalKind::hangup()).map_err(|source| DaemonError::Os {
        what: "SIGHUP handler",
        source,
    })?;
    let mut d = Daemon::start(config_path).await?;
    let watchdog = sd_notify::watchdog_enabled();
    let mut dog = tokio::time::interval(watchdog.map_or(Duration::from_secs(3600), |w| w / 2));
    // Summaries of held-back log lines: due per call site an interval
    // after its first line, looked for every second.
    let mut log_flush = tokio::time::interval(Duration::from_secs(1));
    tokio::pin!(shutdown);
    loop {
        let due = tokio::time::Instant::from_std(d.clock.instant_at(d.pipeline.next_due_s()));
        tokio::select! {
            biased;
            _ = &mut shutdown => break,
            _ = tokio::time::sleep_until(due) => d.on_tick().await,
            _ = hup.recv() => d.on_reload(),
            loaded = async { d.reloading.as_mut().expect("guarded by the condition").await }, if d.reloading.is_some() => {
                d.reloading = None;
                d.on_reload_loaded(loaded.unwrap_or_else(|e| Err(DaemonError::Reload(e.to_string()))));
            }
            _ = dog.tick() => {
                if watchdog.is_some() {
                    d.notifier.send(Note::Watchdog);
                }
            }
            _ = d.cm1_timer.tick(), if d.loaded.cfg.output.cm1.enabled => d.on_cm1_tick(),
            done = async { (&mut d.planning.as_mut().expect("guarded by the condition").1).await }, if d.planning.is_some() => {
                let (departure, _) = d.planning.take().expect("guarded by the condition");
                d.on_plan_done(departure, done).await;
            }
            Some(s) = d.depot_rx.recv() => d.on_depot_sample(s).await,
            Some((kind, exit)) = d.tasks.next_exit() => d.on_task_exit(kind, exit),
            _ = log_flush.tick() => {
                crate::logging::flush_suppressed();
            }
            Some(ev) = d.events_rx.recv() => d.on_input(ev).await,
        }
    }
    d.shutdown().await
}

/// The CM1 timer: every `period_ms`, late ticks delayed (never a burst).
fn cm1_interval(period_ms: u64) -> tokio::time::Interval {
    let mut t = tokio::time::interval(Duration::from_millis(period_ms.max(1)));
    t.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    t
}

impl Daemon {
    /// Load everything, open the Zenoh session, declare the outputs and
    /// inputs, and start the tasks.
    pub async fn start(config_path: PathBuf) -> Result<Daemon, DaemonError> {
        let loaded = load_all(&config_path)?;
        let cfg = loaded.cfg.clone();
        let counters = Arc::new(Counters::default());
        let clock = Clock::start();
        let mut pipeline =
            Pipeline::new(cfg.clone(), loaded.table.clone(), counters.clone(), clock.now_s()).map_err(|source| {
                DaemonError::Window {
                    config: config_path.clone(),
                    source,
                }
            })?;
        pipeline.set_baseline(loaded.baseline.clone());
        info!(
            config = %config_path.display(),
            table = %cfg.table.display(),
            identity = %loaded.table.identity,
            window = %cfg.window,
            "starting"
        );
        let (listen, guarded) = guard::plan(&cfg.zenoh.listen, &cfg.zenoh.guard, guard::free_loopback_port)?;
        fd_limit::raise_and_check(fd_limit::needed(&cfg.zenoh, guarded.len()));

        let zenoh_err = |what: String| {
            move |e: zenoh::Error| DaemonError::Zenoh {
                what,
                message: e.to_string(),
            }
        };
        let session = zenoh::open(zenoh_io::zenoh_config(&cfg, &listen)?)
            .await
            .map_err(zenoh_err("cannot open the Zenoh session".into()))?;
        let out_key = cfg.key(&cfg.output.key);
        let publisher = zenoh_io::declare_setpoint_publisher(&session, &cfg.zenoh, out_key.clone())
            .await
            .map_err(zenoh_err(format!("cannot declare the publisher on {out_key}")))?;
        let token = session
            .liveliness()
            .declare_token(cfg.key(&cfg.output.liveliness_key))
            .await
            .map_err(zenoh_err("cannot declare the liveliness token".into()))?;
        let (events_tx, events_rx) = mpsc::channel(EVENT_QUEUE);
        let mut subscribers = zenoh_io::subscribe_inputs(&session, &cfg, &events_tx, &counters, clock).await?;
        let (depot_tx, depot_rx) = mpsc::channel(DEPOT_QUEUE);
        let (depot, depot_publisher) = if cfg.depot.enabled {
            subscribers.extend(zenoh_io::subscribe_depot(&session, &cfg, &depot_tx, &counters).await?);
            let key = Template::PRECONDITION.key(&cfg.vehicle);
            let publisher = session
                .declare_publisher(key.clone())
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .await
                .map_err(zenoh_err(format!("cannot declare the publisher on {key}")))?;
            (Some(Depot::new(&cfg.depot, LocalClock::System)), Some(publisher))
        } else {
            (None, None)
        };

        let mut d = Daemon {
            mapping: Arc::new(std::sync::RwLock::new(loaded.mapping.clone())),
            config_path,
            loaded,
            pipeline,
            counters,
            clock,
            session,
            publisher,
            token,
            _subscribers: subscribers,
            latest: Latest::default(),
            events_tx,
            events_rx,
            can_out: None,
            node: Arc::new(std::sync::Mutex::new(NodeShared {
                j1939: j1939_node::initial_status(&cfg),
                commanders_seen: Vec::new(),
            })),
            cm1_timer: cm1_interval(cfg.output.cm1.period_ms),
            cm1_period_ms: cfg.output.cm1.period_ms,
            tasks: Tasks::default(),
            cancel: CancellationToken::new(),
            notifier: Notifier::start(),
            guarded,
            last_status: None,
            reloading: None,
            reload_again: false,
            depot,
            depot_publisher,
            depot_seq: 0,
            _depot_tx: depot_tx,
            depot_rx,
            planning: None,
        };
        for i in 0..d.guarded.len() {
            let ep = d.guarded[i].clone();
            let listener = guard::bind(&ep).await.map_err(|e| DaemonError::Guard {
                endpoint: ep.configured.clone(),
                message: format!("cannot listen on {}: {e}", ep.public),
            })?;
            let task = d.guard_task(ep, Some(listener));
            d.tasks.spawn(TaskKind::Guard(i), Duration::ZERO, task);
        }
        let mut kinds = vec![TaskKind::StatusQueryable];
        if cfg.can.enabled {
            if cfg.can.interface == "-" {
                kinds.push(TaskKind::StdinReader);
            } else {
                kinds.extend([TaskKind::CanReader, TaskKind::CanWriter]);
            }
        }
        for kind in kinds {
            d.spawn_task(kind, Duration::ZERO);
        }
        d.notifier.send(Note::Ready);
        info!(key = %out_key, "ready");
        Ok(d)
    }

    /// One arrival (all its readings), with whatever else is queued, then
    /// a message if one is due.
    pub async fn on_input(&mut self, ev: Event) {
        self.pipeline.on_arrival(&ev);
        self.depot_readings(&ev);
        for _ in 0..DRAIN_MAX {
            match self.events_rx.try_recv() {
                Ok(ev) => {
                    self.pipeline.on_arrival(&ev);
                    self.depot_readings(&ev);
                }
                Err(_) => break,
            }
        }
        self.depot_step().await;
        self.node_reason();
        if let Some(msg) = self.pipeline.poll(self.clock.now_s(), unix_now_s()) {
            self.publish(msg).await;
        }
    }

    /// The publish deadline: the period since the last message is over.
    pub async fn on_tick(&mut self) {
        // The timer fires at or after the deadline; never judge it early.
        let now_s = self.clock.now_s().max(self.pipeline.next_due_s());
        self.depot_step().await;
        self.node_reason();
        if let Some(msg) = self.pipeline.poll(now_s, unix_now_s()) {
            self.publish(msg).await;
        }
    }

    /// The J1939 node's reason for a degraded status (no address), into
    /// the pipeline.
    fn node_reason(&mut self) {
        let reason = self
            .node
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .j1939
            .degraded_reason();
        self.pipeline.set_node_reason(reason);
    }

    /// The CM1 period: the latest published setpoint's target as the CM1
    /// command (nothing before the first message).
    pub fn on_cm1_tick(&mut self) {
        let target = self.pipeline.latest().map(|m| m.t_cab_target_c);
        if target.is_some() {
            self.send_cm1(target);
        }
    }

    /// Queue a CM1 command for the writer (`None`: "not available").
    fn send_cm1(&self, target_c: Option<f64>) {
        let cfg = &self.loaded.cfg.output.cm1;
        if let Some(out) = &self.can_out
            && cfg.enabled
            && let Some(raw) = current(&self.mapping).cm1_frame(target_c, cfg, self.loaded.cfg.j1939_address())
            && out.try_send(OutFrame { raw, cm1: true }).is_err()
        {
            Counters::inc(&self.counters.can_out_dropped);
        }
    }

    /// Send a message: the CAN frame (if configured), the latest for the
    /// status queryable, the Zenoh sample, and a status note on changes.
    async fn publish(&mut self, msg: SetpointMessage) {
        if let Some(out) = &self.can_out
            && let Some(raw) = current(&self.mapping).setpoint_frame(&msg)
            && out.try_send(OutFrame { raw, cm1: false }).is_err()
        {
            Counters::inc(&self.counters.can_out_dropped);
        }
        let body = serde_json::to_string(&msg).unwrap_or_default();
        let status_changed = self.last_status != Some(msg.status);
        if status_changed {
            info!(status = %msg.status, reasons = ?msg.reasons, "status");
            self.notifier.send(Note::Status(format!(
                "{}: heat below {:.1} °C, cool above {:.1} °C",
                msg.status, msg.heating_setpoint_c, msg.cooling_setpoint_c
            )));
            self.last_status = Some(msg.status);
        }
        *self.latest.lock().unwrap_or_else(|p| p.into_inner()) =
            (Some(msg), self.pipeline.energy(), self.pipeline.signal_health());
        let put = self.publisher.put(body).timestamp(self.session.new_timestamp());
        if let Err(e) = put.await {
            Counters::inc(&self.counters.publish_errors);
            warn!(error = %e, "publish failed (publish_errors)");
        }
    }

    /// Stop: the final message, then the tasks, then Zenoh.
    pub async fn shutdown(mut self) -> Result<(), DaemonError> {
        info!("stopping");
        self.notifier.send(Note::Stopping);
        let last = self.pipeline.stopping(self.clock.now_s(), unix_now_s());
        self.publish(last).await;
        let final_put = tokio::time::Instant::now();
        // The controller's command ends "not available": it takes its own
        // setpoint again at once, not after its CM1 timeout.
        self.send_cm1(None);
        // The writer sends what is queued (the final frame) and ends when
        // its queue's sender is gone; the others stop on cancellation.
        self.can_out = None;
        self.cancel.cancel();
        let aborted = self.tasks.join_within(STOP_DEADLINE).await;
        if aborted > 0 {
            warn!(aborted, "tasks aborted at stop");
        }
        drop(self._subscribers);
        // The token's withdrawal must not overtake the "stopped" message.
        // Zenoh sends declarations (the token's undeclaration among them)
        // at its Control priority, ahead of the Data priority the message
        // waits in on every hop, and offers no flush; so the withdrawal
        // leaves STOP_LINGER after the message, time for each hop to
        // forward it first.
        tokio::time::sleep_until(final_put + STOP_LINGER).await;
        if let Err(e) = self.token.undeclare().await {
            warn!(error = %e, "liveliness token");
        }
        if let Err(e) = self.publisher.undeclare().await {
            warn!(error = %e, "publisher");
        }
        self.notifier.finish(STOP_DEADLINE);
        self.session.close().await.map_err(|e| DaemonError::Zenoh {
            what: "closing the Zenoh session".into(),
            message: e.to_string(),
        })?;
        self.counters.snapshot().log_stopped();
        Ok(())
    }
}
