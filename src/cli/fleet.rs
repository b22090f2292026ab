//! `hvac-setpoint fleet …`: the fleet commands behind a Zenoh router
//! (`watch`, `serve`, `record`, `router`); the work is in `crate::fleet`.
//! Every one of them stops cleanly on SIGTERM, SIGINT and SIGHUP (a
//! closed terminal or an ssh session gone must not cost `record` its
//! buffer), and `record` exits non-zero when points were left unwritten.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::fleet::{record, router, serve, watch};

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
        }
        Ok(())
    })
}
