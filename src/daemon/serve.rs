//! `hvac-setpoint serve`: the online daemon. Tokio tasks feed one pipeline
//! through a channel: the CAN reader (which reopens the interface whenever
//! it fails), one Zenoh subscriber per Zenoh input, a period timer, and the
//! signals (SIGHUP reloads config and table atomically, SIGTERM/SIGINT stop
//! cleanly: a final "stopped" message, the liveliness token withdrawn).
//! Setpoints go out on a Zenoh publisher; a queryable answers the latest
//! setpoint and the counters; systemd hears READY, WATCHDOG and STATUS.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use tokio::signal::unix::{SignalKind, signal};
use tokio::sync::mpsc;
use tracing::{error, info, warn};

use super::can_input::{self, CanMapping};
use super::config::{DaemonConfig, Source};
use super::counters::Counters;
use super::message::{SCHEMA, SetpointMessage, StatusReply};
use super::notify::{Note, Notifier};
use super::pipeline::{InputId, Pipeline, Reading};
use crate::table::Table;

/// One event for the pipeline.
#[derive(Debug, Clone, Copy)]
pub struct Event {
    pub t_s: f64,
    pub input: InputId,
    pub reading: Reading,
}

/// Everything a configuration file brings, loaded and checked together so
/// that a reload is all or nothing.
pub struct Loaded {
    pub cfg: Arc<DaemonConfig>,
    pub table: Arc<Table>,
    pub mapping: Arc<CanMapping>,
}

pub fn load_all(path: &Path) -> Result<Loaded, String> {
    let cfg = DaemonConfig::load(path).map_err(|e| e.to_string())?;
    let table = Table::load(&cfg.table).map_err(|e| e.to_string())?;
    table
        .window_index(&cfg.window)
        .map_err(|e| format!("{}: window: {e}", path.display()))?;
    let mapping = CanMapping::new(&cfg).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(Loaded {
        cfg: Arc::new(cfg),
        table: Arc::new(table),
        mapping: Arc::new(mapping),
    })
}

fn unix_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Parse a Zenoh input payload: a plain number, or JSON (a number or an
/// object with a numeric "value").
pub fn parse_payload(bytes: &[u8]) -> Option<f64> {
    let text = std::str::from_utf8(bytes).ok()?.trim();
    if let Ok(v) = text.parse::<f64>() {
        return Some(v);
    }
    match serde_json::from_str::<serde_json::Value>(text).ok()? {
        serde_json::Value::Number(n) => n.as_f64(),
        serde_json::Value::Object(o) => o.get("value")?.as_f64(),
        _ => None,
    }
}

/// The Zenoh configuration of a daemon config.
pub fn zenoh_config(cfg: &DaemonConfig) -> Result<zenoh::Config, String> {
    let z = &cfg.zenoh;
    let mut c = match &z.config_file {
        Some(f) => zenoh::Config::from_file(f).map_err(|e| format!("zenoh.config_file {}: {e}", f.display()))?,
        None => zenoh::Config::default(),
    };
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| format!("zenoh setting {k} = {v}: {e}"))
    };
    set(&mut c, "mode", format!("\"{}\"", z.mode))?;
    set(
        &mut c,
        "listen/endpoints",
        serde_json::to_string(&z.listen).unwrap_or_default(),
    )?;
    set(
        &mut c,
        "connect/endpoints",
        serde_json::to_string(&z.connect).unwrap_or_default(),
    )?;
    set(&mut c, "scouting/multicast/enabled", z.multicast_scouting.to_string())?;
    Ok(c)
}

/// Run the daemon until SIGTERM or SIGINT.
pub async fn serve(config_path: PathBuf) -> Result<(), String> {
    let loaded = load_all(&config_path)?;
    let counters = Arc::new(Counters::default());
    let t0 = Instant::now();
    let now = move || t0.elapsed().as_secs_f64();
    let mut pipeline = Pipeline::new(loaded.cfg.clone(), loaded.table.clone(), counters.clone(), now())?;
    let cfg = loaded.cfg.clone();
    info!(
        config = %config_path.display(),
        table = %cfg.table.display(),
        identity = %loaded.table.identity,
        window = %cfg.window,
        "starting"
    );

    let session = zenoh::open(zenoh_config(&cfg)?)
        .await
        .map_err(|e| format!("cannot open the Zenoh session: {e}"))?;
    let out_key = cfg.key(&cfg.output.key);
    let publisher = session
        .declare_publisher(out_key.clone())
        // Express: no batching delay; setpoints are small and latency counts.
        .express(true)
        .await
        .map_err(|e| format!("cannot declare the publisher on {out_key}: {e}"))?;
    let token = session
        .liveliness()
        .declare_token(cfg.key(&cfg.output.liveliness_key))
        .await
        .map_err(|e| format!("cannot declare the liveliness token: {e}"))?;

    let (tx, mut rx) = mpsc::channel::<Event>(8192);

    // Zenoh inputs.
    let mut subscribers = Vec::new();
    for (spec, input) in [
        (&cfg.inputs.ambient, InputId::Ambient),
        (&cfg.inputs.irradiance, InputId::Irradiance),
        (&cfg.inputs.passengers, InputId::Passengers),
        (&cfg.inputs.doors, InputId::Doors),
    ] {
        if spec.source != Source::Zenoh {
            continue;
        }
        let key = cfg.key(spec.key.as_deref().unwrap_or_default());
        let tx = tx.clone();
        let c = counters.clone();
        let sub = session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                Counters::inc(&c.zenoh_samples);
                let reading = match parse_payload(&sample.payload().to_bytes()) {
                    Some(v) => Reading::Value(v),
                    None => {
                        Counters::inc(&c.zenoh_bad_payload);
                        return;
                    }
                };
                // Never block Zenoh's thread: a full channel drops and counts.
                if tx
                    .try_send(Event {
                        t_s: now(),
                        input,
                        reading,
                    })
                    .is_err()
                {
                    Counters::inc(&c.samples_rejected);
                }
            })
            .await
            .map_err(|e| format!("cannot subscribe to {key}: {e}"))?;
        info!(%key, ?input, "zenoh input");
        subscribers.push(sub);
    }

    // CAN input, with a mapping that SIGHUP may swap.
    let mapping = Arc::new(RwLock::new(loaded.mapping.clone()));
    let can_task = cfg.can.enabled.then(|| {
        tokio::spawn(can_input::run(
            cfg.can.clone(),
            mapping.clone(),
            tx.clone(),
            counters.clone(),
            Box::new(now),
        ))
    });

    // Optional setpoint frames on CAN.
    let (can_out, can_out_rx) = mpsc::channel(16);
    let writer_task = (cfg.can.enabled && cfg.can.interface != "-" && !cfg.output.can_message.is_empty())
        .then(|| tokio::spawn(can_input::run_writer(cfg.can.clone(), can_out_rx)));

    // Status queryable.
    let latest: Arc<Mutex<Option<SetpointMessage>>> = Arc::new(Mutex::new(None));
    let status_key = cfg.key(&cfg.output.status_key);
    let queryable = session
        .declare_queryable(status_key.clone())
        .await
        .map_err(|e| format!("cannot declare the queryable on {status_key}: {e}"))?;
    let q_latest = latest.clone();
    let q_counters = counters.clone();
    let q_config = config_path.display().to_string();
    let q_task = tokio::spawn(async move {
        while let Ok(query) = queryable.recv_async().await {
            let body = {
                let guard = q_latest.lock().unwrap_or_else(|p| p.into_inner());
                serde_json::to_string(&StatusReply {
                    schema: SCHEMA,
                    latest: guard.as_ref(),
                    counters: q_counters.snapshot(),
                    uptime_s: now(),
                    config: q_config.clone(),
                })
                .unwrap_or_default()
            };
            if let Err(e) = query.reply(query.key_expr().clone(), body).await {
                warn!("status reply failed: {e}");
            }
        }
    });

    let mut hup = signal(SignalKind::hangup()).map_err(|e| e.to_string())?;
    let mut term = signal(SignalKind::terminate()).map_err(|e| e.to_string())?;
    let mut int = signal(SignalKind::interrupt()).map_err(|e| e.to_string())?;
    let period = Duration::from_millis(cfg.output.period_ms.min(1000));
    let mut ticker = tokio::time::interval(period);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let watchdog = sd_notify::watchdog_enabled();
    let mut dog = tokio::time::interval(watchdog.map_or(Duration::from_secs(3600), |d| d / 2));
    let notifier = Notifier::start();
    notifier.send(Note::Ready);
    info!(key = %out_key, "ready");

    let publish = |msg: &SetpointMessage| {
        let body = serde_json::to_string(msg).unwrap_or_default();
        *latest.lock().unwrap_or_else(|p| p.into_inner()) = Some(msg.clone());
        body
    };
    let mut last_status = None;
    loop {
        let msg = tokio::select! {
            Some(ev) = rx.recv() => {
                pipeline.on_reading(ev.t_s, ev.input, ev.reading);
                // Drain what is queued before evaluating once.
                while let Ok(ev) = rx.try_recv() {
                    pipeline.on_reading(ev.t_s, ev.input, ev.reading);
                }
                pipeline.poll(now(), unix_now_s())
            }
            _ = ticker.tick() => pipeline.poll(now(), unix_now_s()),
            _ = dog.tick() => {
                if watchdog.is_some() {
                    notifier.send(Note::Watchdog);
                }
                None
            }
            _ = hup.recv() => {
                match load_all(&config_path).and_then(|l| {
                    pipeline.reload(l.cfg.clone(), l.table.clone())?;
                    Ok(l)
                }) {
                    Ok(l) => {
                        *mapping.write().unwrap_or_else(|p| p.into_inner()) = l.mapping.clone();
                        Counters::inc(&counters.reloads_ok);
                        info!(identity = %l.table.identity, "reloaded configuration and table");
                    }
                    Err(e) => {
                        Counters::inc(&counters.reloads_failed);
                        error!("reload refused, the old configuration keeps serving: {e}");
                    }
                }
                None
            }
            _ = term.recv() => break,
            _ = int.recv() => break,
        };
        if let Some(msg) = msg {
            if writer_task.is_some()
                && let Some(f) = mapping.read().unwrap_or_else(|p| p.into_inner()).setpoint_frame(&msg)
            {
                let _ = can_out.try_send(f);
            }
            let body = publish(&msg);
            if let Err(e) = publisher.put(body).await {
                warn!("publish failed: {e}");
            }
            if last_status != Some(msg.status) {
                info!(status = %msg.status, reasons = ?msg.reasons, "status");
                notifier.send(Note::Status(format!(
                    "{}: heat below {:.1} °C, cool above {:.1} °C",
                    msg.status, msg.heating_setpoint_c, msg.cooling_setpoint_c
                )));
                last_status = Some(msg.status);
            }
        }
    }

    info!("stopping");
    notifier.send(Note::Stopping);
    let last = pipeline.stopping(now(), unix_now_s());
    let body = publish(&last);
    if let Err(e) = publisher.put(body).await {
        warn!("final publish failed: {e}");
    }
    if let Some(t) = can_task {
        t.abort();
    }
    if let Some(t) = writer_task {
        t.abort();
    }
    q_task.abort();
    drop(subscribers);
    if let Err(e) = token.undeclare().await {
        warn!("liveliness token: {e}");
    }
    if let Err(e) = publisher.undeclare().await {
        warn!("publisher: {e}");
    }
    notifier.finish(Duration::from_secs(1));
    session.close().await.map_err(|e| e.to_string())?;
    info!(counters = ?counters.snapshot(), "stopped");
    Ok(())
}
