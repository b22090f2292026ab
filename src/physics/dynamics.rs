//! The bus file's `[dynamic]` section: what the steady state does not
//! need and the dynamic bus ([`crate::dynamic`]) does, the heat capacity
//! of each reservoir, the interior mass and its coupling to the cabin air,
//! and the rooftop unit's controller. Optional: a bus file without it
//! still solves steady states; `simulate` and `precondition` say which
//! section to add. Every number's source is in `config/bus.toml`.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::physics::config_error::ConfigError;

/// Heat capacities (J/K) and the interior mass's coupling (W/K).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dynamics {
    /// Cabin air, C_cab.
    pub c_cab_j_per_k: f64,
    /// Interior mass (seats, floor, partitions), C_int; a fifth reservoir
    /// that exchanges heat with the cabin air only.
    pub c_int_j_per_k: f64,
    /// h_int·A_int between the interior mass and the cabin air.
    pub h_int_a_w_per_k: f64,
    /// Radiant ceiling panels, C_rh.
    pub c_rh_j_per_k: f64,
    /// Inner shell (lining and glazing), C_si.
    pub c_si_j_per_k: f64,
    /// Outer shell (skin and structure), C_so.
    pub c_so_j_per_k: f64,
    pub controller: Controller,
}

/// The rooftop unit's controller and the panels' thermostat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// Sample period of the controllers and step of the integrator (s).
    pub sample_s: f64,
    /// Proportional gain on the cabin air temperature (W/K).
    pub kp_w_per_k: f64,
    /// Integral time (s).
    pub ti_s: f64,
    /// Heating ↔ cooling: the least dead band between the modes (K). The
    /// unit switches modes with its output at 0 and the cabin air beyond
    /// the other mode's setpoint; setpoints closer than this are moved
    /// apart about their middle.
    pub changeover_k: f64,
    /// Panels' proportional gain on the panel temperature (W/K).
    pub panel_kp_w_per_k: f64,
    /// Panels' integral time (s).
    pub panel_ti_s: f64,
    /// The panels' electric rating (W), their output limit.
    pub p_rh_max_w: f64,
    /// Demand-controlled fresh air (`[cabin_air] fresh_air = "demand"`):
    /// the CO2 loop's proportional gain, outdoor air per ppm above its
    /// setpoint (m³/h/ppm). Absent: [`DEFAULT_CO2_KP_M3_H_PER_PPM`].
    #[serde(default = "default_co2_kp")]
    pub co2_kp_m3_h_per_ppm: f64,
    /// The CO2 loop's integral time (s). Absent: [`DEFAULT_CO2_TI_S`].
    #[serde(default = "default_co2_ti")]
    pub co2_ti_s: f64,
    /// The CO2 loop's setpoint below `cabin_air.co2_limit_ppm` (ppm).
    /// Absent: [`DEFAULT_CO2_MARGIN_PPM`].
    #[serde(default = "default_co2_margin")]
    pub co2_margin_ppm: f64,
}

/// The CO2 loop's gain where the bus file gives none (m³/h/ppm); the
/// shipped bus file's value and its reasoning are in `config/bus.toml`.
pub const DEFAULT_CO2_KP_M3_H_PER_PPM: f64 = 2.0;
/// The CO2 loop's integral time where the bus file gives none (s).
pub const DEFAULT_CO2_TI_S: f64 = 300.0;
/// The CO2 loop's margin below the limit where the bus file gives none
/// (ppm).
pub const DEFAULT_CO2_MARGIN_PPM: f64 = 200.0;

fn default_co2_kp() -> f64 {
    DEFAULT_CO2_KP_M3_H_PER_PPM
}
fn default_co2_ti() -> f64 {
    DEFAULT_CO2_TI_S
}
fn default_co2_margin() -> f64 {
    DEFAULT_CO2_MARGIN_PPM
}

impl Dynamics {
    /// Every value finite and > 0 (the changeover ≥ 0); the error names
    /// the key.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let c = &self.controller;
        let positive = [
            ("dynamic.c_cab_j_per_k", self.c_cab_j_per_k),
            ("dynamic.c_int_j_per_k", self.c_int_j_per_k),
            ("dynamic.h_int_a_w_per_k", self.h_int_a_w_per_k),
            ("dynamic.c_rh_j_per_k", self.c_rh_j_per_k),
            ("dynamic.c_si_j_per_k", self.c_si_j_per_k),
            ("dynamic.c_so_j_per_k", self.c_so_j_per_k),
            ("dynamic.controller.sample_s", c.sample_s),
            ("dynamic.controller.kp_w_per_k", c.kp_w_per_k),
            ("dynamic.controller.ti_s", c.ti_s),
            ("dynamic.controller.panel_kp_w_per_k", c.panel_kp_w_per_k),
            ("dynamic.controller.panel_ti_s", c.panel_ti_s),
            ("dynamic.controller.p_rh_max_w", c.p_rh_max_w),
            ("dynamic.controller.co2_kp_m3_h_per_ppm", c.co2_kp_m3_h_per_ppm),
            ("dynamic.controller.co2_ti_s", c.co2_ti_s),
        ];
        let bad = |key: &str, value: f64, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key: key.to_string(),
            value: value.to_string(),
            problem: problem.to_string(),
        };
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, v, "must be a finite number > 0"));
            }
        }
        if !(c.changeover_k.is_finite() && c.changeover_k >= 0.0) {
            return Err(bad(
                "dynamic.controller.changeover_k",
                c.changeover_k,
                "must be a finite number ≥ 0",
            ));
        }
        if !(c.co2_margin_ppm.is_finite() && c.co2_margin_ppm >= 0.0) {
            return Err(bad(
                "dynamic.controller.co2_margin_ppm",
                c.co2_margin_ppm,
                "must be a finite number ≥ 0",
            ));
        }
        if c.sample_s > 60.0 {
            return Err(bad(
                "dynamic.controller.sample_s",
                c.sample_s,
                "must be at most 60 s (the cabin air settles in about a minute)",
            ));
        }
        Ok(())
    }
}
