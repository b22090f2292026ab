//! The fleet side: what runs beside the buses rather than on them. Every
//! bus daemon publishes `bus/{vehicle}/hvac/{setpoint,status,alive}` (the
//! README's "Key space" is the contract); these commands read it behind a
//! Zenoh router:
//! - `session`: the Zenoh configuration of a fleet client (a router to
//!   connect to, an optional JSON5 file with credentials);
//! - `row`: one row per bus from the messages and liveliness tokens heard
//!   (pure);
//! - `watch`: `fleet watch`, the live view in a terminal or as JSON lines;
//! - `record`: `fleet record`, the setpoints into InfluxDB 1.x, each
//!   message once (`seen`), as line protocol (`line_protocol`) over HTTP
//!   (`influx`);
//! - `publishers`: which vehicles more than one daemon publishes as;
//! - `serve`: `fleet serve`, the same view as a web page (live rows by
//!   server-sent events, the last hour per bus, `series`, as plots);
//! - `router`: `fleet router`, a Zenoh router for tests and small depots
//!   (production runs `zenohd`);
//! - `load`: `fleet load`, N simulated buses on loopback, to measure what
//!   the rest holds;
//! - `error`: why a fleet command cannot run.

pub mod error;
pub mod influx;
pub mod line_protocol;
pub mod load;
pub mod publishers;
pub mod record;
pub mod router;
pub mod row;
pub mod seen;
pub mod series;
pub mod serve;
pub mod session;
pub mod watch;

pub use error::FleetError;
