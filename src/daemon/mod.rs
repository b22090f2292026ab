//! The online half of the product: `hvac-setpoint serve` reads the bus's
//! signals (SocketCAN through a DBC, candump lines on stdin, or Zenoh),
//! conditions them to the steady state the model assumes, interpolates the
//! setpoint table and publishes setpoints on Zenoh (and optionally CAN);
//! `hvac-setpoint replay` runs the same pipeline over a candump log on the
//! log's own clock.
//!
//! Pure parts (no I/O, tested on injected clocks):
//! - `config`: `config/daemon.toml`, and which keys a reload can apply;
//!   `input_config`: its `[inputs.*]` sections; `interface_config`: its
//!   sections for the bus's standard interfaces;
//! - `event`: the inputs and the readings that flow to the pipeline;
//! - `condition`: filters, plausibility, staleness, the door-open fraction;
//! - `passenger_count`: absolute counts, boardings and exitings → occupancy;
//! - `cab_feedback`: the cabin's measured temperature and humidity, and
//!   whether the cabin reaches its target;
//! - `cab_command`: the controller's single target (the CM1 command);
//! - `pipeline`: inputs → table → status/fallback → rate limit → publish?;
//! - `message`: the published JSON; `counters`: everything accounted for;
//! - `can_mapping`: DBC signals → inputs, every frame in one bucket, the
//!   output frames (HVAC_SETPOINT, CM1).
//!
//! I/O and the running daemon:
//! - `load`: a config with its table, mapping and baseline, all or nothing;
//! - `baseline`: what the configured status-quo curve would draw, live;
//! - `can_socket`, `stdin_source`: the CAN readers and the frame writer;
//! - `zenoh_io`: the session, the input subscribers, the status queryable;
//! - `guard`: the daemon's own guard in front of Zenoh's TLS listeners;
//! - `fd_limit`: descriptors for the connection limits and a reserve;
//! - `memory`: large blocks returned to the system (reloads of tables);
//! - `tasks`: the supervised tasks; `shutdown`: cancellation and stop;
//! - `notify`: systemd notifications, from a thread that may block;
//! - `server`: the daemon type, one method per event; `error`: why it
//!   cannot start or reload; `replay`: the log player, with `digest` (its
//!   summary) and `day_plot` (its figure); `clock`.

pub mod baseline;
pub mod cab_command;
pub mod cab_feedback;
pub mod can_mapping;
pub mod can_socket;
pub mod clock;
pub mod condition;
pub mod config;
pub mod counters;
pub mod day_plot;
pub mod digest;
pub mod error;
pub mod event;
pub mod fd_limit;
pub mod guard;
pub mod input_config;
pub mod interface_config;
pub mod load;
pub mod memory;
pub mod message;
pub mod notify;
pub mod passenger_count;
pub mod pipeline;
pub mod replay;
pub mod server;
pub mod shutdown;
pub mod stdin_source;
pub mod tasks;
pub mod zenoh_io;
