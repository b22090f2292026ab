//! The online half of the product: `hvac-setpoint serve` reads the bus's
//! signals (SocketCAN through a DBC, or Zenoh), conditions them to the
//! steady state the model assumes, interpolates the setpoint table and
//! publishes setpoints on Zenoh; `hvac-setpoint replay` runs the same
//! pipeline over a candump log on the log's own clock.
//!
//! - `config`: `config/daemon.toml`;
//! - `condition`: filters, plausibility, staleness, the door-open fraction;
//! - `pipeline`: inputs → table → status/fallback → rate limit → publish?;
//! - `message`: the published JSON;
//! - `counters`: every frame and sample accounted for;
//! - `can_input`: DBC mapping and the SocketCAN reader;
//! - `notify`: systemd notifications, from a thread that may block;
//! - `serve`: the tokio/Zenoh daemon; `replay`: the log player.

pub mod can_input;
pub mod condition;
pub mod config;
pub mod counters;
pub mod message;
pub mod notify;
pub mod pipeline;
pub mod replay;
pub mod serve;
