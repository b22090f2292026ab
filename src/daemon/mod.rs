//! The online half of the product: `hvac-setpoint serve` reads the bus's
//! signals (SocketCAN through a DBC, candump lines on stdin, or Zenoh),
//! conditions them to the steady state the model assumes, interpolates the
//! setpoint table and publishes setpoints on Zenoh (and optionally CAN);
//! `hvac-setpoint replay` runs the same pipeline over a candump log on the
//! log's own clock. The messages it publishes and the keys it publishes
//! them on are the wire contract, [`crate::wire`].
//!
//! Pure parts (no I/O, tested on injected clocks):
//! - [`config`]: `config/daemon.toml`, and which keys a reload can apply;
//! - [`event`]: the inputs and the readings that flow to the pipeline;
//! - [`condition`]: filters, plausibility, staleness, the door-open
//!   fraction;
//! - [`pipeline`]: inputs → table → status/fallback → rate limit →
//!   publish?, with the passenger count, the cabin feedback, the CM1
//!   target and the live baseline;
//! - [`counters`]: everything accounted for; [`status`]: what the status
//!   queryable answers;
//! - [`commanders`]: other nodes that send CM1 or HVAC_SETPOINT, and the
//!   `yield` policy;
//! - [`can_mapping`]: DBC signals → inputs, every frame in one bucket, the
//!   output frames (HVAC_SETPOINT, CM1);
//! - [`depot`]: depot preconditioning: plugged in, the next departure,
//!   when to plan, when the plan's setpoint is held.
//!
//! I/O and the running daemon:
//! - [`load`]: a config with its table, mapping and baseline, all or
//!   nothing;
//! - [`io`]: the CAN readers and writer, Zenoh, the TLS guard, systemd
//!   notifications, descriptors and memory;
//! - [`tasks`]: the supervised tasks; [`shutdown`]: cancellation and stop;
//! - [`server`]: the daemon type, one method per event; [`error`]: why it
//!   cannot start or reload; [`replay`]: the log player, with its summary
//!   and its figure; [`clock`].

pub mod can_mapping;
pub mod clock;
pub mod commanders;
pub mod condition;
pub mod config;
pub mod counters;
pub mod depot;
pub mod error;
pub mod event;
pub mod io;
pub mod load;
pub mod pipeline;
pub mod replay;
pub mod server;
pub mod shutdown;
pub mod status;
pub mod tasks;
