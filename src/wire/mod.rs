//! The wire contract between a bus and everything that listens to it: the
//! setpoint message the daemon publishes (its schema family and major
//! version) and its depot preconditioning plan, the Zenoh keys it
//! publishes and reads under a vehicle's space, and the readers the fleet side decodes the message with. The daemon
//! writes through this module and every fleet command reads through it,
//! so a field renamed on one side fails a test here, and a key the daemon
//! is configured with is checked against the templates the fleet
//! subscribes to before the daemon starts.
//!
//! - [`schema`]: the schema family, the major version, the check;
//! - [`keys`]: the key templates, their wildcards, the vehicle of a key,
//!   what a vehicle id may be;
//! - [`setpoint`]: the message as written;
//! - [`precondition`]: the depot preconditioning plan as written, and
//!   what a setpoint message carries while the plan is held;
//! - [`views`]: the tolerant views the fleet reads it with (unknown
//!   fields ignored, so a minor version reads), next to the writer.
//!
//! A change that renames or removes a field, or changes a field's meaning,
//! is a new major version; adding a field is not.

pub mod keys;
pub mod precondition;
pub mod schema;
pub mod setpoint;
pub mod views;

#[cfg(test)]
mod tests;

pub use keys::{KeyError, Template, VehicleError};
pub use schema::{SCHEMA, SchemaError};
pub use setpoint::SetpointMessage;
