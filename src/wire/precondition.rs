//! The depot preconditioning plan as the daemon writes it: the JSON
//! payload published on [`Template::PRECONDITION`](super::Template::PRECONDITION)
//! (schema [`PRECONDITION_SCHEMA`](super::schema::PRECONDITION_SCHEMA))
//! while the bus is plugged in and a departure is known, and the part of
//! it each setpoint message carries while the plan's setpoint is held
//! ([`PreconditionUsed`]). The plan itself is
//! `crate::dynamic::precondition::plan`; the state machine that decides
//! when to plan and when to hold is `crate::daemon::depot`.

use serde::{Deserialize, Serialize};

/// Where the daemon's depot plan stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PreconditionState {
    /// Plugged in, a departure ahead: planning, or the plan's start not yet
    /// reached (normal setpoints).
    Waiting,
    /// Between the plan's start and the departure: the setpoints are the
    /// plan's.
    Preconditioning,
    /// The departure was reached: normal setpoints again.
    Departed,
    /// Not plugged in (or not known to be): no preconditioning.
    Unplugged,
    /// The planner failed (`error` says why): normal setpoints.
    Infeasible,
}

impl std::fmt::Display for PreconditionState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PreconditionState::Waiting => "waiting",
            PreconditionState::Preconditioning => "preconditioning",
            PreconditionState::Departed => "departed",
            PreconditionState::Unplugged => "unplugged",
            PreconditionState::Infeasible => "infeasible",
        })
    }
}

/// Where the departure came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DepartureSource {
    /// A sample on the departure key.
    Received,
    /// `depot.timetable`, no departure received.
    Timetable,
}

/// The published plan. Times are unix seconds and RFC 3339 (UTC); every
/// plan field is null until a plan is there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreconditionMessage {
    pub schema: String,
    pub vehicle: String,
    /// Sequence number of plan messages since start.
    pub seq: u64,
    pub time_unix_s: f64,
    pub state: PreconditionState,
    pub plugged_in: bool,
    pub departure_unix_s: Option<f64>,
    pub departure: Option<String>,
    pub departure_source: Option<DepartureSource>,
    /// When the plan's setpoint is held from (departure − start_before_departure_min).
    pub start_unix_s: Option<f64>,
    pub start: Option<String>,
    pub start_before_departure_min: Option<f64>,
    /// The cabin setpoint held from start to departure (°C): the heating
    /// setpoint when `heating`, else the cooling setpoint.
    pub setpoint_c: Option<f64>,
    pub heating: Option<bool>,
    /// Grid energy of the plan at the depot (kWh).
    pub grid_kwh: Option<f64>,
    /// Battery energy over the service block saved against no
    /// preconditioning (kWh).
    pub battery_kwh_saved: Option<f64>,
    pub pmv_at_departure: Option<f64>,
    /// The PMV at departure lies in the comfort window (false: no plan
    /// reaches it; the closest is held all the same).
    pub in_window: Option<bool>,
    /// What the plan was made with: ambient (°C), irradiance (W/m²),
    /// the service setpoints (°C), and when (unix s).
    pub t_amb_c: Option<f64>,
    pub ghi_w_m2: Option<f64>,
    pub service_heat_c: Option<f64>,
    pub service_cool_c: Option<f64>,
    pub planned_unix_s: Option<f64>,
    /// Why there is no plan (the planner's error, no ambient yet), if so.
    pub error: Option<String>,
}

/// What a setpoint message says while the plan's setpoint is held (its
/// `precondition` field; null otherwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreconditionUsed {
    /// Always [`PreconditionState::Preconditioning`] (a state name, so a
    /// reader can show it beside `status`).
    pub state: PreconditionState,
    pub setpoint_c: f64,
    pub heating: bool,
    pub departure_unix_s: f64,
}
