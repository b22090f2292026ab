//! `hvac-setpoint serve`: run the online daemon.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::daemon::{server, shutdown};

#[derive(Debug, Args)]
#[command(after_long_help = "\
Signals: SIGHUP reloads the config and the table: everything is read and
checked first, then applied as a whole; a bad file, a table whose data
fail their checks, or a change of a key only a restart can apply (vehicle,
[zenoh], [can] interface and socket settings, the output keys, an input's
source or Zenoh key) is refused, logged, counted in `reloads_failed`, and
the old configuration keeps serving. SIGTERM or SIGINT stop within about
a second: a final \"stopped\" setpoint (and CAN frame) is published and
the liveliness token withdrawn.

Logs go to stderr (journald under systemd), colour only on a terminal;
each place in the code logs at most 5 lines per 10 s, the rest is counted
in one summary line. RUST_LOG=debug for more. Under systemd (Type=notify)
the daemon reports READY, WATCHDOG and STATUS.

Exit status: 0 after a clean stop; 2 if it cannot start (the error names
the file or key).")]
pub struct ServeArgs {
    /// Daemon config: inputs, conditioning, table, outputs (default: the
    /// first of config/daemon.toml, /etc/hvac-setpoint/daemon.toml; its
    /// path is in the "starting" log line).
    #[arg(long)]
    pub config: Option<PathBuf>,
}

pub fn run(a: ServeArgs) -> anyhow::Result<()> {
    let config = super::defaults::daemon_config(a.config.as_deref())?.path;
    crate::daemon::io::memory::fix_mmap_threshold();
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("cannot start the runtime")?;
    rt.block_on(async {
        crate::logging::init();
        let stop = shutdown::on_signals().context("cannot install the SIGTERM/SIGINT handlers")?;
        server::run(config, stop).await?;
        Ok(())
    })
}
