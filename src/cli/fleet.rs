//! `hvac-setpoint fleet …`: the fleet commands behind a Zenoh router
//! (`watch`, `serve`, `record`, `router`, and `load`, which simulates a
//! fleet to measure them); the work is in `crate::fleet`.
//! Every one of them stops cleanly on SIGTERM, SIGINT and SIGHUP (a
//! closed terminal or an ssh session gone must not cost `record` its
//! buffer), and `record` exits non-zero when points were left unwritten.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::fleet::{load, record, router, serve, watch};

/// The help of `--connect` of the fleet's clients.
const CONNECT_HELP: &str = "Router endpoint to connect to; repeat for fallbacks: a client session \
    uses the first endpoint that answers, not all of them (to see buses behind two routers, connect \
    the routers to each other, or run one command per router)";

#[derive(Debug, Subcommand)]
pub enum FleetCommand {
    /// The live fleet view: one row per bus (status, mode, setpoints,
    /// cabin temperature, power, baseline power, age), from the setpoints
    /// and liveliness tokens behind a router; a bus whose token goes away
    /// is marked GONE. Redrawn in place on a terminal; one JSON line per
    /// update otherwise or with --json.
    Watch(WatchArgs),
    /// Store every bus's setpoints in InfluxDB 1.x (measurement `setpoint`,
    /// tag `vehicle`, the sample's source timestamp as the point's time),
    /// each message once, none lost to an InfluxDB outage while the buffer
    /// holds; prints what happened as one JSON line at stop.
    Record(RecordArgs),
    /// The same live view as one web page for a depot's screen: a row per
    /// bus by server-sent events and the last hour of setpoints, cabin
    /// temperature and power per bus as small plots. Loopback by default.
    Serve(ServeArgs),
    /// A Zenoh router (for tests and small depots; production runs zenohd
    /// with the same configuration file). Loopback only by default.
    Router(RouterArgs),
    /// Simulate a city's fleet on this machine, to measure the router, the
    /// watcher, the page and the recorder behind it: N buses publish what
    /// the daemon publishes (a setpoint message per period from the real
    /// table and baseline, the advanced publisher's sequence numbers,
    /// cache and heartbeats, a liveliness token, a "stopped" message at
    /// the end), each on a Zenoh session of its own as far as the
    /// descriptor limit and the router's session limit allow, the rest
    /// sharing the sessions opened. Prints what each bus sent (text, or
    /// one JSON object with --json) so that it can be compared with what
    /// arrived. Loopback endpoints only; buses, rate and duration are
    /// bounded.
    #[command(after_help = LOAD_AFTER_HELP)]
    Load(LoadArgs),
}

/// `fleet load --help`'s closing part.
const LOAD_AFTER_HELP: &str = "\
Vehicle ids are --prefix and the bus's number (load-0001 …), so a run's buses are told apart from \
real ones; each bus's messages carry sequence numbers 1..=N, the last one with status \"stopped\". \
Bus i of N publishes at i/N of the period, so the fleet's messages are spread evenly over it.

Limits: 1 to 20,000 buses, 0.01 to 10 messages a second each, at most 20,000 a second in all, at \
most 4 h. A client session takes one file descriptor; the soft limit is raised to the hard one \
(ulimit -Hn), and zenoh's router accepts 1,000 sessions unless its transport/unicast/max_sessions \
says more: the report says how many sessions were opened and what stopped it.

Example (one router, one watcher, 200 buses for a minute):
  hvac-setpoint fleet router --listen tcp/127.0.0.1:7447 &
  hvac-setpoint fleet watch --json --connect tcp/127.0.0.1:7447 > rows.jsonl &
  hvac-setpoint fleet load --buses 200 --rate-hz 1 --seconds 60 --connect tcp/127.0.0.1:7447 --json";

#[derive(Debug, Args)]
pub struct LoadArgs {
    /// Buses to simulate (1 to 20,000).
    #[arg(long)]
    pub buses: usize,
    /// Setpoint messages a second per bus (the daemon's `output.period_ms`
    /// is 1,000 as shipped: 1 Hz).
    #[arg(long, default_value_t = 1.0)]
    pub rate_hz: f64,
    /// How long to publish (s); then every bus sends its stopped message.
    #[arg(long)]
    pub seconds: f64,
    /// Router endpoint to connect to, on loopback (tcp/127.0.0.1:P,
    /// tcp/[::1]:P); repeat for fallbacks, as the fleet's clients do.
    #[arg(long, default_value = router::DEFAULT_LISTEN)]
    pub connect: Vec<String>,
    /// Most Zenoh sessions to open (default: one per bus, as far as the
    /// descriptor limit holds); buses beyond them share them round robin.
    #[arg(long)]
    pub sessions: Option<usize>,
    /// Vehicle ids are this and the bus's number.
    #[arg(long, default_value = "load-")]
    pub prefix: String,
    /// Messages each bus's advanced publisher keeps for late joiners and
    /// recovery (the daemon keeps 600; 60 is a minute at 1 Hz, enough for
    /// a router restart, at some 1.3 kB a message per bus).
    #[arg(long, default_value_t = 60)]
    pub cache_samples: usize,
    /// The advanced publisher's heartbeat period (ms), as the daemon's
    /// `zenoh.heartbeat_ms`.
    #[arg(long, default_value_t = 1000)]
    pub heartbeat_ms: u64,
    /// After the stopped messages, keep the publishers (and their caches)
    /// this long (s) before the tokens go, for subscribers that recover
    /// the last messages.
    #[arg(long, default_value_t = 3.0)]
    pub linger_s: f64,
    /// The setpoint table the messages come from.
    #[arg(long, default_value = "lookup/default.table")]
    pub table: PathBuf,
    /// The baselines file and the baseline whose power each message
    /// carries (`p_baseline_w`); an empty --baseline for none.
    #[arg(long, default_value = "config/baselines.toml")]
    pub baselines: PathBuf,
    #[arg(long, default_value = "fixed 22 °C")]
    pub baseline: String,
    /// Seed of the simulated inputs (ambient, irradiance, passengers,
    /// doors): the same seed, the same messages.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print the report as one JSON object (totals, sessions, and per bus
    /// its vehicle, session, messages sent and last sequence number).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct WatchArgs {
    #[arg(long, default_value = router::DEFAULT_LISTEN, help = CONNECT_HELP)]
    pub connect: Vec<String>,
    /// Zenoh client configuration (JSON5: credentials, TLS), e.g.
    /// config/fleet/backend-client.json5; --connect applies on top.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// One JSON line per update, also on a terminal.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// InfluxDB 1.x base URL, plain HTTP (e.g. http://127.0.0.1:8086).
    #[arg(long)]
    pub influx: String,
    /// Database (created if missing).
    #[arg(long, default_value = "hvac")]
    pub db: String,
    #[arg(long, default_value = router::DEFAULT_LISTEN, help = CONNECT_HELP)]
    pub connect: Vec<String>,
    /// Zenoh client configuration (JSON5: credentials, TLS), e.g.
    /// config/fleet/backend-client.json5; --connect applies on top.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Points held while InfluxDB cannot take them (then new ones are
    /// dropped and counted): 100,000 is some 14 h of one bus at 2 Hz, or
    /// 8 min of 100 buses, in about 40 MB. At least 1.
    #[arg(long, default_value_t = 100_000, value_parser = points)]
    pub buffer_points: usize,
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address of the page (loopback by default; 0.0.0.0:PORT opens it to
    /// the depot's network).
    #[arg(long, default_value = serve::DEFAULT_HTTP)]
    pub http: std::net::SocketAddr,
    #[arg(long, default_value = router::DEFAULT_LISTEN, help = CONNECT_HELP)]
    pub connect: Vec<String>,
    /// Zenoh client configuration (JSON5: credentials, TLS), e.g.
    /// config/fleet/backend-client.json5; --connect applies on top.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct RouterArgs {
    /// Endpoint to listen on (repeat for more); only these are opened.
    #[arg(long, default_value = router::DEFAULT_LISTEN)]
    pub listen: Vec<String>,
    /// Zenoh router configuration (JSON5: access control, credentials,
    /// TLS), e.g. config/fleet/router.json5.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// A point count of 1 or more.
fn points(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("0 points would drop every point; give 1 or more".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("{e}; give a whole number of points, 1 or more")),
    }
}

/// Resolves at the first SIGTERM, SIGINT or SIGHUP.
fn on_stop_signals() -> std::io::Result<impl Future<Output = ()> + Send + 'static> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate())?;
    let mut int = signal(SignalKind::interrupt())?;
    let mut hup = signal(SignalKind::hangup())?;
    Ok(async move {
        tokio::select! {
            _ = term.recv() => {}
            _ = int.recv() => {}
            _ = hup.recv() => {}
        }
    })
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the runtime")
}

pub fn run(cmd: FleetCommand) -> anyhow::Result<()> {
    runtime()?.block_on(async {
        crate::logging::init();
        let stop = on_stop_signals().context("cannot install the SIGTERM/SIGINT/SIGHUP handlers")?;
        match cmd {
            FleetCommand::Watch(a) => {
                let json = a.json || !std::io::stdout().is_terminal();
                let opts = watch::WatchOptions {
                    connect: a.connect,
                    config_file: a.config,
                    json,
                };
                watch::run(opts, std::io::stdout().lock(), stop).await?;
            }
            FleetCommand::Record(a) => {
                let opts = record::RecordOptions {
                    connect: a.connect,
                    config_file: a.config,
                    influx_url: a.influx,
                    db: a.db,
                    buffer_points: a.buffer_points,
                };
                let tally = record::run(opts, std::io::stdout().lock(), stop).await?;
                if tally.unflushed > 0 {
                    anyhow::bail!(
                        "{} points were never written to InfluxDB (still buffered at the flush deadline; \
                         the tally and the log above say why): make InfluxDB reachable before stopping the recorder",
                        tally.unflushed
                    );
                }
            }
            FleetCommand::Serve(a) => {
                let opts = serve::ServeOptions {
                    http: a.http,
                    connect: a.connect,
                    config_file: a.config,
                };
                serve::run(opts, stop).await?;
            }
            FleetCommand::Router(a) => router::run(a.listen, a.config, stop).await?,
            FleetCommand::Load(a) => {
                let json = a.json;
                let opts = load::LoadOptions {
                    buses: a.buses,
                    rate_hz: a.rate_hz,
                    seconds: a.seconds,
                    connect: a.connect,
                    sessions: a.sessions,
                    prefix: a.prefix,
                    cache_samples: a.cache_samples,
                    heartbeat_ms: a.heartbeat_ms,
                    linger_s: a.linger_s,
                    table: a.table,
                    baselines: a.baselines,
                    baseline: a.baseline,
                    seed: a.seed,
                };
                let report = load::run(opts, stop).await?;
                let out = if json {
                    serde_json::to_string(&report).context("the report as JSON")?
                } else {
                    report.text()
                };
                println!("{}", out.trim_end());
            }
        }
        Ok(())
    })
}
