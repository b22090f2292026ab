//! `hvac-setpoint fleet …`: the fleet commands behind a Zenoh router
//! (`watch`, `router`); the work is in `crate::fleet`.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};

use crate::daemon::shutdown;
use crate::fleet::{router, watch};

#[derive(Debug, Subcommand)]
pub enum FleetCommand {
    /// The live fleet view: one row per bus (status, mode, setpoints,
    /// cabin temperature, power, baseline power, age), from the setpoints
    /// and liveliness tokens behind a router; a bus whose token goes away
    /// is marked GONE. Redrawn in place on a terminal; one JSON line per
    /// update otherwise or with --json.
    Watch(WatchArgs),
    /// A Zenoh router (for tests and small depots; production runs zenohd
    /// with the same configuration file). Loopback only by default.
    Router(RouterArgs),
}

#[derive(Debug, Args)]
pub struct WatchArgs {
    /// Router endpoint to connect to (repeat for more).
    #[arg(long, default_value = router::DEFAULT_LISTEN)]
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
pub struct RouterArgs {
    /// Endpoint to listen on (repeat for more); only these are opened.
    #[arg(long, default_value = router::DEFAULT_LISTEN)]
    pub listen: Vec<String>,
    /// Zenoh router configuration (JSON5: access control, credentials,
    /// TLS), e.g. config/fleet/router.json5.
    #[arg(long)]
    pub config: Option<PathBuf>,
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
        let stop = shutdown::on_signals().context("cannot install the SIGTERM/SIGINT handlers")?;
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
            FleetCommand::Router(a) => router::run(a.listen, a.config, stop).await?,
        }
        Ok(())
    })
}
