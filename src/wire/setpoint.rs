//! The setpoint message as the daemon writes it: the JSON payload
//! published on [`Template::SETPOINT`](super::Template::SETPOINT), printed
//! by `replay --json`, and answered by the status queryable (schema
//! [`SCHEMA`](super::SCHEMA)). Field names follow `solve --json` and
//! `table query --json` where the quantity is the same. The fleet reads
//! it through [`super::views`].

use serde::Serialize;

use crate::solver::Mode;

/// Health of a published setpoint (the README's "Status" section says the
/// same).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every input fresh and plausible; the table's optimum.
    Ok,
    /// The table's setpoint from less than fresh inputs: an optional input
    /// is stale (its configured default stands in), a required input had a
    /// sample rejected as implausible lately, or the needed heat exceeds
    /// the unit's capacity; or a required input is stale and the last good
    /// setpoint is held (grace period). `reasons` says which.
    Degraded,
    /// A required input has been stale for longer than the grace period:
    /// the conservative curve of the config applies.
    Fallback,
    /// The daemon is stopping (last message before the liveliness token
    /// goes away).
    Stopped,
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Status::Ok => "ok",
            Status::Degraded => "degraded",
            Status::Fallback => "fallback",
            Status::Stopped => "stopped",
        })
    }
}

/// One input as used for a setpoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InputUsed {
    /// The value given to the table (conditioned, or the default).
    pub value: Option<f64>,
    /// Seconds since its last accepted sample (null: never received).
    pub age_s: Option<f64>,
    pub stale: bool,
    /// The last sample was clamped into its configured range.
    pub clamped: bool,
    /// The configured default stands in for it.
    pub defaulted: bool,
    /// The table clamped it to its grid.
    pub outside_grid: bool,
    /// A sample was rejected as implausible within the input's
    /// `stale_after_s` (the value used is the last plausible one).
    pub rejected_recently: bool,
}

/// The four model inputs, in the daemon's input order (ambient,
/// irradiance, passengers, doors).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InputsUsed {
    pub t_amb_c: InputUsed,
    pub ghi_w_m2: InputUsed,
    pub passengers: InputUsed,
    pub door_open_frac: InputUsed,
}

impl InputsUsed {
    /// From the four inputs in the daemon's input order.
    pub fn from_list([t_amb_c, ghi_w_m2, passengers, door_open_frac]: [InputUsed; 4]) -> Self {
        InputsUsed {
            t_amb_c,
            ghi_w_m2,
            passengers,
            door_open_frac,
        }
    }
}

/// Where the passenger count given to the table comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CountBasis {
    /// The last report was an absolute count of the passengers on board.
    Absolute,
    /// Boardings and exitings integrated since the last absolute count.
    Integrated,
    /// Boardings and exitings integrated from an empty bus: no absolute
    /// count yet.
    IntegratedFromEmpty,
}

/// How the passenger count was made (see `daemon::pipeline::passenger_count`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PassengerCountUsed {
    /// Null before any count.
    pub basis: Option<CountBasis>,
    pub boarded_since_absolute: f64,
    pub exited_since_absolute: f64,
    /// Passengers the clamping at 0 and the capacity removed since then.
    pub clamped_since_absolute: f64,
    /// The bound on the drift gathered since the last absolute count
    /// (passengers): `drift_per_movement` × movements.
    pub drift_bound: f64,
    /// Integrated minus absolute at the last absolute count that followed
    /// an integration (passengers; null: none yet).
    pub last_drift: Option<f64>,
}

/// The setpoints' shift for the cabin's measured humidity
/// (`daemon::pipeline::humidity`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HumidityShiftUsed {
    /// Added to the heating and to the cooling setpoint (K).
    pub heating_k: f64,
    pub cooling_k: f64,
    /// The humidity it is for, and the table's it is against (%): the
    /// water balance's RH of the table's state in a cabin-air table.
    pub rh_measured_pct: f64,
    pub rh_table_pct: f64,
    /// The model's shift was beyond `max_shift_k` and is held there.
    pub limited: bool,
}

/// Which table produced it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TableId {
    pub identity: String,
    pub window: String,
    pub pmv_min: f64,
    pub pmv_max: f64,
}

/// The published setpoint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SetpointMessage {
    /// [`SCHEMA`](super::SCHEMA).
    pub schema: &'static str,
    pub vehicle: String,
    /// Sequence number since start.
    pub seq: u64,
    /// Unix time of the message (s); in replay, the log's clock.
    pub time_unix_s: f64,
    pub status: Status,
    /// Why the status is not ok.
    pub reasons: Vec<String>,
    /// Heat below this cabin temperature (°C), rate-limited.
    pub heating_setpoint_c: f64,
    /// Cool above this cabin temperature (°C), rate-limited.
    pub cooling_setpoint_c: f64,
    /// Optimal cabin temperature of the table (°C), null in fallback.
    pub t_cab_c: Option<f64>,
    pub mode: Option<Mode>,
    pub rh_on: Option<bool>,
    /// Expected powers and comfort at the optimum (null in fallback).
    pub q_hvac_w: Option<f64>,
    pub p_hvac_w: Option<f64>,
    pub p_rh_w: Option<f64>,
    pub p_tot_w: Option<f64>,
    pub pmv: Option<f64>,
    pub ppd: Option<f64>,
    /// What the configured baseline (`[baseline]`, by name in `baseline`)
    /// would draw in the same conditions (W); null without a baseline, in
    /// fallback, or where its balance cannot be solved.
    pub p_baseline_w: Option<f64>,
    pub baseline: Option<String>,
    /// The controller's single target, the CM1 command (°C): see
    /// `daemon::pipeline::cab_command` for the rule.
    pub t_cab_target_c: f64,
    /// The cabin's measured air temperature (SPN 170), conditioned; null
    /// when stale or never received.
    pub t_cab_measured_c: Option<f64>,
    /// The cabin's measured relative humidity (SPN 354, %); where it is
    /// not the table's (`rh_table_pct`) the setpoints are moved by what
    /// keeps the PMV (`humidity_shift`).
    pub rh_measured_pct: Option<f64>,
    /// The cabin's measured CO2 (ppm, `[feedback.cabin_co2]`) and the
    /// outdoor air's measured relative humidity (%,
    /// `[feedback.ambient_humidity]`), conditioned; absent (not null)
    /// when the sensor is off, stale or never received.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub co2_measured_ppm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rh_amb_measured_pct: Option<f64>,
    /// The relative humidity of the table's comfort model (the bus file's
    /// `comfort.phi_cab_pct` it was built from), %.
    pub rh_table_pct: Option<f64>,
    /// The setpoints' shift for the cabin's measured humidity
    /// (`[feedback.humidity_correction]`), already in the setpoints and
    /// `t_cab_c`; absent (not null) without a fresh humidity reading, with
    /// the correction off, and in fallback.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub humidity_shift: Option<HumidityShiftUsed>,
    /// Tracking error: measured minus target (K).
    pub t_cab_error_k: Option<f64>,
    /// How long the cabin has been more than `feedback.margin_k` off its
    /// target (s); null when it is within the margin or not measured.
    pub t_cab_off_target_s: Option<f64>,
    pub passenger_count: PassengerCountUsed,
    pub inputs: InputsUsed,
    pub table: TableId,
    /// Depot preconditioning: the plan's setpoint replaces the table's
    /// (heating or cooling setpoint, and the mode with it) between the
    /// plan's start and the departure; null otherwise. `status` keeps its
    /// meaning (the inputs' health).
    pub precondition: Option<super::precondition::PreconditionUsed>,
    /// The cabin air at the table's optimum, from a table whose bus models
    /// it (`table inspect` shows the cabin air's fields): the fresh-air
    /// command `v_fresh_m3_h` to the unit's damper, all outdoor air with
    /// the doors closed, the door exchange, the cabin's RH and CO2 the
    /// table expects, and the outdoor humidity they are at (the measured
    /// one on a table with that axis). Under demand control a cabin CO2
    /// measured above the limit raises the command (`v_fresh_co2_m3_h`,
    /// the correction, is then set). Absent (not null) for a table of the
    /// dry cabin, and in fallback.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cabin_air: Option<crate::table::air::AirSetpoint>,
}
