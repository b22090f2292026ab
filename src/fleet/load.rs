//! `hvac-setpoint fleet load`: a city's fleet on one machine, to measure
//! what the fleet side holds. It publishes what N bus daemons publish:
//! per bus a setpoint message per period on `bus/{vehicle}/hvac/setpoint`
//! (the wire contract's [`SetpointMessage`], from the real table and the
//! configured baseline at inputs that move like a service day's), through
//! zenoh-ext's advanced publisher as the daemon declares it (sequence
//! numbers, a cache for late joiners and recovery, heartbeats, publisher
//! detection), each sample stamped by its session's clock, and a
//! liveliness token on `bus/{vehicle}/hvac/alive`; at the end every bus
//! sends its "stopped" message and its token goes, as a daemon's does.
//! Every bus gets a Zenoh client session of its own while the machine and
//! the router give one (the file-descriptor limit, the router's session
//! limit); the rest share the sessions opened, round robin. What it sent
//! is reported at the end (per bus: messages, last sequence number), as
//! text or as one JSON object, so that a test can compare it with what
//! arrived. It is bounded (buses, rate, duration, messages in all are
//! checked before anything opens) and it connects to loopback endpoints
//! only: it is a test and benchmark tool, never pointed at a real fleet's
//! router.

use std::net::IpAddr;
use std::path::PathBuf;
use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use tokio::time::Instant;
use tracing::{info, warn};

use super::{FleetError, session};
use crate::daemon::pipeline::baseline::LiveBaseline;
use crate::daemon::pipeline::cab_command;
use crate::table::grid::AxisName;
use crate::table::{Table, TableInputs};
use crate::wire::setpoint::{CountBasis, InputUsed, InputsUsed, PassengerCountUsed, SetpointMessage, Status, TableId};
use crate::wire::{SCHEMA, Template};

/// Most buses one run simulates.
pub const MAX_BUSES: usize = 20_000;
/// The rate's bounds per bus (messages a second): the daemon publishes
/// every `output.period_ms` (1 s as shipped) and on change.
pub const MIN_RATE_HZ: f64 = 0.01;
pub const MAX_RATE_HZ: f64 = 10.0;
/// The longest run (s).
pub const MAX_SECONDS: f64 = 4.0 * 3600.0;
/// Most messages a second over all buses.
pub const MAX_FLEET_RATE_HZ: f64 = 20_000.0;
/// Most sessions opened at once (the router's `accept_pending` is 100 by
/// default; this stays well below).
const OPENING_AT_ONCE: usize = 16;
/// Descriptors kept for the process's own needs (the runtimes, the table,
/// the log) when the sessions are counted against the limit.
const RESERVED_FDS: u64 = 128;
/// Publishing tasks (each owns a share of the buses).
const SHARDS: usize = 4;

/// What `fleet load` was asked for.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    pub buses: usize,
    pub rate_hz: f64,
    pub seconds: f64,
    pub connect: Vec<String>,
    /// Most sessions to open (None: one per bus, as far as the descriptor
    /// limit allows).
    pub sessions: Option<usize>,
    /// Vehicle ids are this and the bus's number (`load-0001`).
    pub prefix: String,
    pub cache_samples: usize,
    pub heartbeat_ms: u64,
    /// After the stopped messages, the caches stay up this long (s) for
    /// subscribers that recover the last samples.
    pub linger_s: f64,
    pub table: PathBuf,
    pub baselines: PathBuf,
    pub baseline: String,
    pub seed: u64,
}

/// What one bus sent.
#[derive(Debug, Clone, Serialize)]
pub struct BusReport {
    pub vehicle: String,
    /// Index of the session it published on.
    pub session: usize,
    /// Messages put (the stopped one included); their sequence numbers are
    /// 1..=sent.
    pub sent: u64,
    /// Puts that Zenoh refused (counted, their sequence number used).
    pub failed: u64,
    pub last_seq: u64,
}

/// What a run sent, at its end.
#[derive(Debug, Clone, Serialize)]
pub struct LoadReport {
    pub buses: usize,
    pub rate_hz: f64,
    pub seconds: f64,
    pub sessions_wanted: usize,
    pub sessions_opened: usize,
    /// Why no more sessions were opened (null: every one wanted was).
    pub session_limit: Option<String>,
    /// The descriptor limit in force (soft RLIMIT_NOFILE).
    pub fd_limit: u64,
    /// Seconds from the first message to the last stopped one.
    pub elapsed_s: f64,
    /// Messages put in all, and those Zenoh refused.
    pub sent: u64,
    pub failed: u64,
    /// Messages put later than one period after they were due (the
    /// generator fell behind), and the largest delay (ms).
    pub late: u64,
    pub max_lag_ms: f64,
    /// Stopped early by a signal.
    pub interrupted: bool,
    pub per_bus: Vec<BusReport>,
}

impl LoadReport {
    /// The report for a person: the totals, then the buses grouped by
    /// what they sent.
    pub fn text(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{} buses at {} Hz for {} s over {} Zenoh sessions ({} wanted{}; descriptor limit {})",
            self.buses,
            self.rate_hz,
            self.seconds,
            self.sessions_opened,
            self.sessions_wanted,
            self.session_limit
                .as_deref()
                .map_or(String::new(), |r| format!("; stopped opening: {r}")),
            self.fd_limit
        );
        let _ = writeln!(
            out,
            "sent {} messages in {:.1} s, {} refused by Zenoh, {} late by more than a period (largest delay {:.1} ms){}",
            self.sent,
            self.elapsed_s,
            self.failed,
            self.late,
            self.max_lag_ms,
            if self.interrupted { "; stopped by a signal" } else { "" }
        );
        // Runs of consecutive buses that sent the same.
        let mut i = 0;
        while i < self.per_bus.len() {
            let b = &self.per_bus[i];
            let mut j = i;
            while j + 1 < self.per_bus.len()
                && self.per_bus[j + 1].sent == b.sent
                && self.per_bus[j + 1].failed == b.failed
            {
                j += 1;
            }
            let who = if i == j {
                b.vehicle.clone()
            } else {
                format!("{} … {} ({} buses)", b.vehicle, self.per_bus[j].vehicle, j - i + 1)
            };
            let _ = writeln!(
                out,
                "{who}: {} messages each, seq 1..={}, {} refused",
                b.sent, b.last_seq, b.failed
            );
            i = j + 1;
        }
        out
    }
}

/// The vehicle id of bus `i` (0-based) of `n`.
pub fn vehicle_id(prefix: &str, i: usize, n: usize) -> String {
    let width = n.to_string().len().max(4);
    format!("{prefix}{:0width$}", i + 1)
}

/// Whether `endpoint` is a loopback one (`tcp/127.0.0.1:P`, `tcp/[::1]:P`,
/// `tcp/localhost:P`, and the same for `tls/` and `udp/`).
pub fn is_loopback(endpoint: &str) -> bool {
    let Some((proto, rest)) = endpoint.split_once('/') else {
        return false;
    };
    if !matches!(proto, "tcp" | "tls" | "udp" | "quic") {
        return false;
    }
    let addr = rest.split(['?', '#']).next().unwrap_or_default();
    let Some((host, port)) = addr.rsplit_once(':') else {
        return false;
    };
    if port.parse::<u16>().is_err() {
        return false;
    }
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The options checked before anything opens.
pub fn check(o: &LoadOptions) -> Result<(), FleetError> {
    let bad = |m: String| Err(FleetError::Load(m));
    if o.buses == 0 || o.buses > MAX_BUSES {
        return bad(format!("--buses {}: give 1 to {MAX_BUSES}", o.buses));
    }
    if !(MIN_RATE_HZ..=MAX_RATE_HZ).contains(&o.rate_hz) {
        return bad(format!(
            "--rate-hz {}: give {MIN_RATE_HZ} to {MAX_RATE_HZ} messages a second per bus (the daemon publishes once a second as shipped)",
            o.rate_hz
        ));
    }
    if !(o.seconds > 0.0 && o.seconds <= MAX_SECONDS) {
        return bad(format!(
            "--seconds {}: give more than 0 and at most {MAX_SECONDS}",
            o.seconds
        ));
    }
    let fleet_rate = o.buses as f64 * o.rate_hz;
    if fleet_rate > MAX_FLEET_RATE_HZ {
        return bad(format!(
            "--buses {} × --rate-hz {} = {fleet_rate} messages a second: at most {MAX_FLEET_RATE_HZ} (lower one of them)",
            o.buses, o.rate_hz
        ));
    }
    if o.connect.is_empty() {
        return bad("--connect: give the router's endpoint (loopback)".into());
    }
    if let Some(ep) = o.connect.iter().find(|e| !is_loopback(e)) {
        return bad(format!(
            "--connect {ep}: fleet load connects to loopback endpoints only (127.0.0.1, [::1], localhost); \
             it is for measuring on one machine, never for a real fleet's router"
        ));
    }
    if o.sessions == Some(0) {
        return bad("--sessions 0: give 1 or more".into());
    }
    if o.cache_samples == 0 || o.cache_samples > 10_000 {
        return bad(format!("--cache-samples {}: give 1 to 10000", o.cache_samples));
    }
    if !(10..=60_000).contains(&o.heartbeat_ms) {
        return bad(format!("--heartbeat-ms {}: give 10 to 60000", o.heartbeat_ms));
    }
    if !(0.0..=600.0).contains(&o.linger_s) {
        return bad(format!("--linger-s {}: give 0 to 600", o.linger_s));
    }
    for i in [0, o.buses - 1] {
        let v = vehicle_id(&o.prefix, i, o.buses);
        crate::wire::keys::check_vehicle(&v).map_err(|e| FleetError::Load(format!("--prefix: {e}")))?;
    }
    Ok(())
}

/// Inputs of one bus that move like a service day's, from its own seeded
/// generator: the ambient and the irradiance on slow waves of their own
/// phase (so the fleet spans winter heating to summer cooling), the
/// passengers a random walk, the doors open at stops.
struct Inputs {
    rng: ChaCha8Rng,
    phase: f64,
    passengers: f64,
    doors: f64,
}

impl Inputs {
    fn new(seed: u64, i: usize) -> Inputs {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let phase = rng.r#gen::<f64>() * std::f64::consts::TAU;
        let passengers = rng.gen_range(0.0..60.0_f64).round();
        Inputs {
            rng,
            phase,
            passengers,
            doors: 0.0,
        }
    }

    /// (ambient °C, irradiance W/m², passengers, door open fraction) at
    /// `t` s after the start.
    fn at(&mut self, t: f64) -> [f64; 4] {
        let w = std::f64::consts::TAU * t / 1200.0 + self.phase;
        let ambient = 10.0 + 18.0 * w.sin();
        let ghi = (700.0 * (w * 0.7).cos()).max(0.0);
        self.passengers = (self.passengers + f64::from(self.rng.gen_range(-3_i32..=3))).clamp(0.0, 80.0);
        self.doors = if self.rng.gen_bool(0.2) { 0.3 } else { 0.0 };
        [ambient, ghi, self.passengers, self.doors]
    }
}

/// The model behind the messages: the table and the baseline, shared by
/// every bus.
struct Model {
    table: Table,
    window: usize,
    baseline: Option<LiveBaseline>,
}

impl Model {
    fn load(o: &LoadOptions) -> Result<Model, FleetError> {
        let table = Table::load(&o.table).map_err(|e| FleetError::Load(format!("--table: {e}")))?;
        let window = table
            .default_window_index()
            .map_err(|e| FleetError::Load(format!("--table: {e}")))?;
        let baseline = if o.baseline.is_empty() {
            None
        } else {
            Some(
                LiveBaseline::load(&o.baselines, &o.baseline, &table)
                    .map_err(|e| FleetError::Load(format!("--baselines / --baseline: {e}")))?,
            )
        };
        Ok(Model {
            table,
            window,
            baseline,
        })
    }

    /// The message of `vehicle` number `seq` at `x` (see [`Inputs::at`]).
    fn message(&self, vehicle: &str, seq: u64, unix_s: f64, x: [f64; 4], rng: &mut ChaCha8Rng) -> SetpointMessage {
        let sp = self.table.query(&TableInputs::new(x[0], x[1], x[2], x[3]), self.window);
        let mut outside = [false; 4];
        for (d, axis) in self.table.axes().enumerate() {
            let k = match axis {
                AxisName::TAmbC => 0,
                AxisName::GhiWM2 => 1,
                AxisName::Passengers => 2,
                AxisName::DoorOpenFrac => 3,
                _ => continue,
            };
            outside[k] = sp.outside[d];
        }
        let used = |k: usize| InputUsed {
            value: Some(x[k]),
            age_s: Some(0.2),
            stale: false,
            clamped: false,
            defaulted: false,
            outside_grid: outside[k],
            rejected_recently: false,
        };
        let target = cab_command::target_c(
            sp.heating_setpoint_c,
            sp.cooling_setpoint_c,
            Some(sp.mode),
            Some(sp.t_cab_c),
        );
        // The cabin follows its target within a few tenths.
        let measured = target + rng.gen_range(-0.4..0.4);
        let win = &self.table.header.windows[self.window];
        SetpointMessage {
            schema: SCHEMA,
            vehicle: vehicle.to_owned(),
            seq,
            time_unix_s: unix_s,
            status: Status::Ok,
            reasons: Vec::new(),
            heating_setpoint_c: sp.heating_setpoint_c,
            cooling_setpoint_c: sp.cooling_setpoint_c,
            t_cab_c: Some(sp.t_cab_c),
            mode: Some(sp.mode),
            rh_on: Some(sp.rh_on),
            q_hvac_w: Some(sp.q_hvac_w),
            p_hvac_w: Some(sp.p_hvac_w),
            p_rh_w: Some(sp.p_rh_w),
            p_tot_w: Some(sp.p_tot_w),
            pmv: Some(sp.pmv),
            ppd: Some(sp.ppd),
            p_baseline_w: self.baseline.as_ref().and_then(|b| b.power_w(x[0], x[1], x[2], x[3])),
            baseline: self.baseline.as_ref().map(|b| b.name.clone()),
            t_cab_target_c: target,
            t_cab_measured_c: Some(measured),
            rh_measured_pct: Some(40.0),
            co2_measured_ppm: None,
            rh_amb_measured_pct: None,
            rh_table_pct: Some(40.0),
            humidity_shift: None,
            t_cab_error_k: Some(measured - target),
            t_cab_off_target_s: None,
            passenger_count: PassengerCountUsed {
                basis: Some(CountBasis::Absolute),
                boarded_since_absolute: 0.0,
                exited_since_absolute: 0.0,
                clamped_since_absolute: 0.0,
                drift_bound: 0.0,
                last_drift: None,
            },
            inputs: InputsUsed::from_list([used(0), used(1), used(2), used(3)]),
            table: TableId {
                identity: self.table.identity.clone(),
                window: win.name.clone(),
                pmv_min: win.pmv_min,
                pmv_max: win.pmv_max,
            },
            precondition: None,
            cabin_air: None,
        }
    }
}

/// One simulated bus.
struct Bus {
    vehicle: String,
    session: usize,
    key: String,
    /// Its offset in the period (s).
    phase_s: f64,
    inputs: Inputs,
    seq: u64,
    failed: u64,
    publisher: Option<zenoh_ext::AdvancedPublisher<'static>>,
    token: Option<zenoh::liveliness::LivelinessToken>,
}

/// The Zenoh configuration of one load session: a client of `connect`,
/// its samples stamped by its clock.
fn client_config(connect: &[String]) -> Result<zenoh::Config, FleetError> {
    let mut c = session::config("client", None, connect)?;
    c.insert_json5("timestamping/enabled", "true")
        .map_err(|e| FleetError::ConfigKey {
            key: "timestamping/enabled = true".into(),
            message: e.to_string(),
        })?;
    Ok(c)
}

/// Open up to `wanted` sessions, [`OPENING_AT_ONCE`] at a time. A
/// session refused is tried again after 0.5, 1 and 2 s (a router busy
/// with handshakes refuses some for a moment); one still refused then
/// stops the opening, with its reason (the router's session limit, the
/// descriptors).
async fn open_sessions(connect: &[String], wanted: usize) -> Result<(Vec<zenoh::Session>, Option<String>), FleetError> {
    let mut sessions = Vec::with_capacity(wanted);
    let mut reason = None;
    while sessions.len() < wanted && reason.is_none() {
        let mut set = tokio::task::JoinSet::new();
        for _ in 0..OPENING_AT_ONCE.min(wanted - sessions.len()) {
            let c = client_config(connect)?;
            set.spawn(async move {
                let mut wait = Duration::from_millis(500);
                loop {
                    match zenoh::open(c.clone()).await {
                        Ok(s) => return Ok(s),
                        Err(e) if wait > Duration::from_secs(2) => return Err(e),
                        Err(_) => {
                            tokio::time::sleep(wait).await;
                            wait *= 2;
                        }
                    }
                }
            });
        }
        while let Some(r) = set.join_next().await {
            match r {
                Ok(Ok(s)) => sessions.push(s),
                Ok(Err(e)) => {
                    reason.get_or_insert_with(|| {
                        format!("session {} refused, 4 tries in 3.5 s: {e}", sessions.len() + 1)
                    });
                }
                Err(e) => {
                    reason.get_or_insert_with(|| format!("opening a session failed: {e}"));
                }
            }
        }
        if sessions.len() % 200 == 0 || reason.is_some() {
            info!(opened = sessions.len(), wanted, "sessions");
        }
    }
    if sessions.is_empty() {
        return Err(FleetError::Zenoh {
            what: format!("cannot open a session to {connect:?}"),
            message: reason.unwrap_or_default(),
        });
    }
    Ok((sessions, reason))
}

/// Declare the publisher and the token of every bus.
async fn declare(o: &LoadOptions, sessions: &[zenoh::Session], buses: &mut [Bus]) -> Result<(), FleetError> {
    use zenoh_ext::{AdvancedPublisherBuilderExt, CacheConfig, MissDetectionConfig};
    for b in buses.iter_mut() {
        let s = &sessions[b.session];
        // Declared first, as the daemon's (`declare_setpoint_publisher`).
        let key = s
            .declare_keyexpr(b.key.clone())
            .await
            .map_err(FleetError::zenoh(format!("cannot declare the key of {}", b.vehicle)))?;
        let p = s
            .declare_publisher(key)
            .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
            .express(true)
            .cache(CacheConfig::default().max_samples(o.cache_samples))
            .sample_miss_detection(MissDetectionConfig::default().heartbeat(Duration::from_millis(o.heartbeat_ms)))
            .publisher_detection()
            .await
            .map_err(FleetError::zenoh(format!(
                "cannot declare the publisher of {}",
                b.vehicle
            )))?;
        let t = s
            .liveliness()
            .declare_token(Template::ALIVE.key(&b.vehicle))
            .await
            .map_err(FleetError::zenoh(format!("cannot declare the token of {}", b.vehicle)))?;
        b.publisher = Some(p);
        b.token = Some(t);
    }
    Ok(())
}

/// Unix seconds now.
fn unix_now_s() -> f64 {
    super::watch::unix_now_s()
}

/// What a shard tallies besides its buses.
#[derive(Default)]
struct ShardTally {
    late: u64,
    max_lag_s: f64,
    interrupted: bool,
}

/// Publish the messages of `buses` on schedule until `end_s`; each bus's
/// next slot after it carries its stopped message (so the stops are
/// spread over a period, as a fleet's are); `stop` sends them at once.
async fn run_shard(
    model: std::sync::Arc<Model>,
    sessions: std::sync::Arc<Vec<zenoh::Session>>,
    mut buses: Vec<Bus>,
    t0: Instant,
    period_s: f64,
    end_s: f64,
    mut stop: tokio::sync::watch::Receiver<bool>,
) -> (Vec<Bus>, ShardTally) {
    let mut tally = ShardTally::default();
    let mut rng = ChaCha8Rng::seed_from_u64(buses.first().map_or(0, |b| b.phase_s.to_bits()));
    let mut stopped = vec![false; buses.len()];
    let mut round = 0u64;
    while stopped.iter().any(|s| !s) {
        for (b, done) in buses.iter_mut().zip(stopped.iter_mut()) {
            if *done {
                continue;
            }
            let due_s = b.phase_s + round as f64 * period_s;
            let due = t0 + Duration::from_secs_f64(due_s);
            if !tally.interrupted && due > Instant::now() {
                tokio::select! {
                    _ = tokio::time::sleep_until(due) => {}
                    _ = stop.changed() => tally.interrupted = true,
                }
            }
            let last = tally.interrupted || due_s >= end_s;
            if !tally.interrupted {
                let lag = Instant::now().duration_since(due).as_secs_f64();
                tally.max_lag_s = tally.max_lag_s.max(lag);
                if lag > period_s {
                    tally.late += 1;
                }
            }
            b.seq += 1;
            let x = b.inputs.at(due_s.min(end_s));
            let mut msg = model.message(&b.vehicle, b.seq, unix_now_s(), x, &mut rng);
            if last {
                // As a daemon's last message.
                msg.status = Status::Stopped;
                msg.reasons.push("daemon stopping".into());
                *done = true;
            }
            put(&sessions[b.session], b, &msg).await;
        }
        round += 1;
    }
    (buses, tally)
}

async fn put(s: &zenoh::Session, b: &mut Bus, msg: &SetpointMessage) {
    let body = serde_json::to_vec(msg).unwrap_or_default();
    let Some(p) = b.publisher.as_ref() else { return };
    if let Err(e) = p.put(body).timestamp(s.new_timestamp()).await {
        b.failed += 1;
        if b.failed == 1 {
            warn!(vehicle = %b.vehicle, error = %e, "put refused");
        }
    }
}

/// Run the load until its end or `shutdown`, and say what was sent.
pub async fn run(o: LoadOptions, shutdown: impl Future<Output = ()>) -> Result<LoadReport, FleetError> {
    check(&o)?;
    let model = std::sync::Arc::new(Model::load(&o)?);
    let fd_limit = rlimit::increase_nofile_limit(u64::MAX).unwrap_or(0);
    // One descriptor per client session (its TCP link), the rest reserved.
    let by_fds = usize::try_from(fd_limit.saturating_sub(RESERVED_FDS)).unwrap_or(usize::MAX);
    let wanted = o.sessions.unwrap_or(o.buses).min(o.buses);
    let mut limit_reason = None;
    let to_open = if wanted > by_fds {
        limit_reason = Some(format!(
            "the descriptor limit ({fd_limit}, {RESERVED_FDS} kept) holds {by_fds} sessions"
        ));
        by_fds.max(1)
    } else {
        wanted
    };
    info!(buses = o.buses, sessions = to_open, "opening the sessions");
    let (sessions, refused) = open_sessions(&o.connect, to_open).await?;
    let limit_reason = refused.or(limit_reason);
    if let Some(r) = &limit_reason {
        warn!(
            opened = sessions.len(),
            wanted,
            reason = %r,
            "fewer sessions than buses: the rest share them"
        );
    }
    let n = o.buses;
    let period_s = 1.0 / o.rate_hz;
    let mut buses: Vec<Bus> = (0..n)
        .map(|i| {
            let vehicle = vehicle_id(&o.prefix, i, n);
            Bus {
                key: Template::SETPOINT.key(&vehicle),
                vehicle,
                session: i % sessions.len(),
                phase_s: period_s * i as f64 / n as f64,
                inputs: Inputs::new(o.seed, i),
                seq: 0,
                failed: 0,
                publisher: None,
                token: None,
            }
        })
        .collect();
    declare(&o, &sessions, &mut buses).await?;
    info!(
        buses = n,
        sessions = sessions.len(),
        "publishers and tokens declared; publishing"
    );
    // Give the subscribers a moment to see the publishers.
    tokio::time::sleep(Duration::from_millis(500)).await;

    let sessions = std::sync::Arc::new(sessions);
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let t0 = Instant::now();
    let started_unix = unix_now_s();
    let mut shards: Vec<Vec<Bus>> = (0..SHARDS.min(n)).map(|_| Vec::new()).collect();
    let k = shards.len();
    // Consecutive phases in one shard: bus i in shard i % k keeps the
    // shard's list in phase order.
    for (i, b) in buses.into_iter().enumerate() {
        shards[i % k].push(b);
    }
    let mut set = tokio::task::JoinSet::new();
    for bs in shards {
        set.spawn(run_shard(
            model.clone(),
            sessions.clone(),
            bs,
            t0,
            period_s,
            o.seconds,
            stop_rx.clone(),
        ));
    }
    tokio::pin!(shutdown);
    let mut done: Vec<(Vec<Bus>, ShardTally)> = Vec::new();
    loop {
        tokio::select! {
            _ = &mut shutdown, if !*stop_tx.borrow() => {
                info!("stopping early: the stopped messages go out now");
                let _ = stop_tx.send(true);
            }
            r = set.join_next() => match r {
                Some(Ok(x)) => done.push(x),
                Some(Err(e)) => return Err(FleetError::Load(format!("a publishing task failed: {e}"))),
                None => break,
            }
        }
    }
    let elapsed_s = unix_now_s() - started_unix;
    if o.linger_s > 0.0 && !*stop_tx.borrow() {
        info!(linger_s = o.linger_s, "publishers kept for the subscribers' recovery");
        tokio::time::sleep(Duration::from_secs_f64(o.linger_s)).await;
    }
    let mut per_bus = Vec::with_capacity(n);
    let (mut late, mut max_lag_s, mut interrupted) = (0, 0.0_f64, false);
    let mut all: Vec<Bus> = Vec::with_capacity(n);
    for (bs, t) in done {
        late += t.late;
        max_lag_s = max_lag_s.max(t.max_lag_s);
        interrupted |= t.interrupted;
        all.extend(bs);
    }
    all.sort_by(|a, b| a.vehicle.cmp(&b.vehicle));
    for b in &mut all {
        per_bus.push(BusReport {
            vehicle: b.vehicle.clone(),
            session: b.session,
            sent: b.seq,
            failed: b.failed,
            last_seq: b.seq,
        });
        // The token goes, then the publisher, as when a daemon stops.
        drop(b.token.take());
        drop(b.publisher.take());
    }
    drop(all);
    let opened = sessions.len();
    if let Ok(sessions) = std::sync::Arc::try_unwrap(sessions) {
        for s in sessions {
            let _ = s.close().await;
        }
    }
    Ok(LoadReport {
        buses: n,
        rate_hz: o.rate_hz,
        seconds: o.seconds,
        sessions_wanted: wanted,
        sessions_opened: opened,
        session_limit: limit_reason,
        fd_limit,
        elapsed_s,
        sent: per_bus.iter().map(|b| b.sent).sum(),
        failed: per_bus.iter().map(|b| b.failed).sum(),
        late,
        max_lag_ms: max_lag_s * 1e3,
        interrupted,
        per_bus,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> LoadOptions {
        LoadOptions {
            buses: 10,
            rate_hz: 1.0,
            seconds: 10.0,
            connect: vec!["tcp/127.0.0.1:7447".into()],
            sessions: None,
            prefix: "load-".into(),
            cache_samples: 60,
            heartbeat_ms: 1000,
            linger_s: 2.0,
            table: concat!(env!("CARGO_MANIFEST_DIR"), "/lookup/default.table").into(),
            baselines: concat!(env!("CARGO_MANIFEST_DIR"), "/config/baselines.toml").into(),
            baseline: "fixed 22 °C".into(),
            seed: 1,
        }
    }

    #[test]
    fn only_loopback_endpoints_are_taken() {
        for ok in [
            "tcp/127.0.0.1:7447",
            "tcp/[::1]:7447",
            "tcp/localhost:1",
            "tls/127.0.0.2:7447?x=1",
        ] {
            assert!(is_loopback(ok), "{ok}");
        }
        for bad in [
            "tcp/10.0.0.1:7447",
            "tcp/0.0.0.0:7447",
            "tcp/example.org:7447",
            "tcp/127.0.0.1",
            "x",
        ] {
            assert!(!is_loopback(bad), "{bad}");
        }
    }

    #[test]
    fn absurd_runs_are_refused_before_anything_opens() {
        assert!(check(&opts()).is_ok());
        type Edit = fn(&mut LoadOptions);
        let cases: [(&str, Edit); 8] = [
            ("--buses 0", |o| o.buses = 0),
            ("--buses", |o| o.buses = MAX_BUSES + 1),
            ("--rate-hz", |o| o.rate_hz = 0.0),
            ("--rate-hz", |o| o.rate_hz = f64::NAN),
            ("--seconds", |o| o.seconds = 1e9),
            ("messages a second", |o| {
                o.buses = 5000;
                o.rate_hz = 10.0
            }),
            ("loopback", |o| o.connect = vec!["tcp/192.168.1.1:7447".into()]),
            ("--prefix", |o| o.prefix = "@x".into()),
        ];
        for (want, edit) in cases {
            let mut o = opts();
            edit(&mut o);
            let e = check(&o).unwrap_err().to_string();
            assert!(e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn messages_are_the_contracts_with_the_tables_values() {
        use crate::wire::views::View;
        let o = opts();
        let m = Model::load(&o).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut x = Inputs::new(1, 0);
        let mut modes = std::collections::BTreeSet::new();
        for t in 0..1200 {
            let msg = m.message("load-0001", 1, 1.7e9, x.at(f64::from(t)), &mut rng);
            let v: serde_json::Value = serde_json::to_value(&msg).unwrap();
            let row = crate::wire::views::RowView::parse(v.to_string().as_bytes()).unwrap();
            assert!(row.heating_setpoint_c <= row.cooling_setpoint_c);
            assert!(row.p_tot_w.unwrap() >= 0.0 && row.p_baseline_w.is_some(), "{v}");
            modes.insert(row.mode.unwrap());
        }
        assert!(modes.len() >= 2, "a day's wave spans modes: {modes:?}");
        assert_eq!(vehicle_id("load-", 0, 1000), "load-0001");
        assert_eq!(vehicle_id("load-", 9999, 10000), "load-10000");
    }
}
