//! The setpoint message: the JSON payload published on Zenoh, printed by
//! `replay --json`, and answered by the status queryable (schema
//! `hvac-setpoint/setpoint/1`). Field names follow `solve --json` and
//! `table query --json` where the quantity is the same.

use serde::Serialize;

use super::counters::CounterSnapshot;
use super::event::InputName;
use crate::solver::Mode;

pub const SCHEMA: &str = "hvac-setpoint/setpoint/1";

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

/// The four model inputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InputsUsed {
    pub t_amb_c: InputUsed,
    pub ghi_w_m2: InputUsed,
    pub passengers: InputUsed,
    pub door_open_frac: InputUsed,
}

impl InputsUsed {
    /// From the four inputs in [`InputName::ALL`] order.
    pub fn from_list([t_amb_c, ghi_w_m2, passengers, door_open_frac]: [InputUsed; 4]) -> Self {
        InputsUsed {
            t_amb_c,
            ghi_w_m2,
            passengers,
            door_open_frac,
        }
    }

    pub fn get_mut(&mut self, name: InputName) -> &mut InputUsed {
        match name {
            InputName::Ambient => &mut self.t_amb_c,
            InputName::Irradiance => &mut self.ghi_w_m2,
            InputName::Passengers => &mut self.passengers,
            InputName::Doors => &mut self.door_open_frac,
        }
    }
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
    pub inputs: InputsUsed,
    pub table: TableId,
}

/// Energy since start: the optimal setpoints' and the baseline's, over the
/// same intervals (each message's powers held until the next message;
/// intervals where either is unknown are left out of both).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergyTally {
    pub e_optimal_wh: f64,
    pub e_baseline_wh: f64,
    /// Time the two sums cover (s).
    pub covered_s: f64,
}

impl EnergyTally {
    /// Add an interval of `dt_s` at these powers (W), if both are known.
    pub fn add(&mut self, dt_s: f64, p_optimal_w: Option<f64>, p_baseline_w: Option<f64>) {
        if let (Some(o), Some(b)) = (p_optimal_w, p_baseline_w)
            && dt_s > 0.0
            && dt_s.is_finite()
        {
            self.e_optimal_wh += o * dt_s / 3600.0;
            self.e_baseline_wh += b * dt_s / 3600.0;
            self.covered_s += dt_s;
        }
    }

    /// The saving against the baseline (%), if any energy was counted.
    pub fn saving_pct(&self) -> Option<f64> {
        (self.e_baseline_wh > 0.0).then(|| 100.0 * (1.0 - self.e_optimal_wh / self.e_baseline_wh))
    }
}

/// What the status queryable answers.
#[derive(Debug, Clone, Serialize)]
pub struct StatusReply<'a> {
    pub schema: &'static str,
    pub latest: Option<&'a SetpointMessage>,
    pub energy: EnergyTally,
    pub counters: CounterSnapshot,
    pub uptime_s: f64,
    pub config: String,
}
