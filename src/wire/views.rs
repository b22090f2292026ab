//! The setpoint message as the fleet reads it: tolerant views that take
//! the fields a reader needs and ignore the rest, so that a message with
//! more fields (a minor addition) still reads, while a message of another
//! major version, or one without a field a view needs, is refused. Each
//! view is parsed with its schema check in one call; the writer is
//! [`super::setpoint::SetpointMessage`], and the round-trip test of this
//! module's parent holds the two together.

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::schema::{self, SchemaError};

/// Why a payload is not a message this build reads.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ViewError {
    #[error("payload is not a message of this schema: {0}")]
    Payload(String),
    #[error(transparent)]
    Schema(#[from] SchemaError),
}

/// A view that carries the message's `schema`.
pub trait View: DeserializeOwned {
    fn schema(&self) -> &str;

    /// The schema's family, major version and full string this view reads
    /// (the setpoint message's unless the view says otherwise).
    fn family() -> (&'static str, u32, &'static str) {
        (schema::FAMILY, schema::MAJOR, schema::SCHEMA)
    }

    /// The view of a JSON payload, if its schema is this build's.
    fn parse(payload: &[u8]) -> Result<Self, ViewError> {
        let v: Self = serde_json::from_slice(payload).map_err(|e| ViewError::Payload(e.to_string()))?;
        let (family, major, expected) = Self::family();
        schema::check_family(v.schema(), family, major, expected)?;
        Ok(v)
    }
}

/// What the fleet's live view (`fleet watch`, `fleet serve`) shows of a
/// message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RowView {
    pub schema: String,
    pub seq: u64,
    pub time_unix_s: f64,
    pub status: String,
    pub heating_setpoint_c: f64,
    pub cooling_setpoint_c: f64,
    pub mode: Option<String>,
    pub t_cab_measured_c: Option<f64>,
    pub p_tot_w: Option<f64>,
    pub p_baseline_w: Option<f64>,
}

impl View for RowView {
    fn schema(&self) -> &str {
        &self.schema
    }
}

/// What the recorder (`fleet record`) stores of a message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StoredView {
    pub schema: String,
    pub vehicle: String,
    pub seq: u64,
    pub time_unix_s: f64,
    pub status: String,
    pub heating_setpoint_c: f64,
    pub cooling_setpoint_c: f64,
    pub t_cab_target_c: Option<f64>,
    pub t_cab_c: Option<f64>,
    pub mode: Option<String>,
    pub t_cab_measured_c: Option<f64>,
    pub rh_measured_pct: Option<f64>,
    pub p_tot_w: Option<f64>,
    pub p_baseline_w: Option<f64>,
    pub pmv: Option<f64>,
}

impl View for StoredView {
    fn schema(&self) -> &str {
        &self.schema
    }
}

/// What a depot or fleet reader needs of a preconditioning plan
/// ([`super::precondition::PreconditionMessage`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreconditionView {
    pub schema: String,
    pub vehicle: String,
    pub time_unix_s: f64,
    pub state: String,
    pub departure_unix_s: Option<f64>,
    pub start_unix_s: Option<f64>,
    pub setpoint_c: Option<f64>,
    pub grid_kwh: Option<f64>,
    pub battery_kwh_saved: Option<f64>,
    pub pmv_at_departure: Option<f64>,
    pub in_window: Option<bool>,
}

impl View for PreconditionView {
    fn schema(&self) -> &str {
        &self.schema
    }

    fn family() -> (&'static str, u32, &'static str) {
        (
            schema::PRECONDITION_FAMILY,
            schema::PRECONDITION_MAJOR,
            schema::PRECONDITION_SCHEMA,
        )
    }
}
