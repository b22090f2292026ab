//! The fleet side: what runs beside the buses rather than on them. Every
//! bus daemon publishes `bus/{vehicle}/hvac/{setpoint,status,alive}` (the
//! README's "Key space" is the contract); these commands read it behind a
//! Zenoh router:
//! - `session`: the Zenoh configuration of a fleet client (a router to
//!   connect to, an optional JSON5 file with credentials);
//! - `row`: one row per bus from the messages and liveliness tokens heard
//!   (pure);
//! - `watch`: `fleet watch`, the live view in a terminal or as JSON lines;
//! - `router`: `fleet router`, a Zenoh router for tests and small depots
//!   (production runs `zenohd`);
//! - `error`: why a fleet command cannot run.

pub mod error;
pub mod router;
pub mod row;
pub mod session;
pub mod watch;

pub use error::FleetError;
