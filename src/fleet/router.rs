//! `hvac-setpoint fleet router`: a Zenoh router in this binary, for tests
//! and small depots; production runs `zenohd` with the same configuration
//! file (`config/fleet/router.json5`: access control, credentials).
//! Loopback only unless told otherwise: it listens on the `--listen`
//! endpoints alone (default `tcp/127.0.0.1:7447`; a file's `listen` is for
//! `zenohd`, and Zenoh's own default would be every interface), and it
//! never scouts.

use std::path::PathBuf;

use tracing::info;

use super::{FleetError, session};

/// The router's endpoint when neither `--listen` nor a file gives one.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// Run the router until `shutdown` resolves.
pub async fn run(
    listen: Vec<String>,
    config_file: Option<PathBuf>,
    shutdown: impl Future<Output = ()>,
) -> Result<(), FleetError> {
    let listen = if listen.is_empty() {
        vec![DEFAULT_LISTEN.to_owned()]
    } else {
        listen
    };
    let c = session::config("router", config_file.as_deref(), &listen)?;
    let endpoints = c.get_json("listen/endpoints").unwrap_or_default();
    let s = zenoh::open(c)
        .await
        .map_err(FleetError::zenoh(format!("cannot start the router on {endpoints}")))?;
    info!(zid = %s.zid(), listen = %endpoints, "router ready");
    shutdown.await;
    s.close().await.map_err(FleetError::zenoh("closing the router"))?;
    info!("router stopped");
    Ok(())
}
