//! The bus file's optional `[cabin_air]` section: whether the cabin's
//! humidity is the paper's fixed value or the result of its water balance,
//! how much outdoor air the unit takes in (fresh air) and the shell lets in
//! (leakage), the evaporator coil's air flow and bypass factor, and the
//! CO2 figures. The balances themselves are [`crate::physics::cabin_air`];
//! every number's source is in `config/bus.toml`.
//!
//! Without the section, or with `humidity = "fixed"`, no fresh air and no
//! leakage, the model is the paper's dry one, bit for bit.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::physics::config_error::ConfigError;

/// How the cabin's humidity is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Humidity {
    /// The PMV at `comfort.phi_cab_pct` and all of the passengers' heat
    /// sensible, as the paper.
    Fixed,
    /// Cabin humidity from the water balance; the PMV at it, the
    /// passengers' latent heat out of the cabin air's balance, the coil's
    /// latent load in the unit's.
    Balance,
}

/// How much outdoor air the unit takes in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FreshAir {
    /// None (the paper: only the doors exchange air).
    None,
    /// `fresh_air_m3_h_per_passenger` for every passenger, within
    /// `fresh_air_min_m3_h` … `fresh_air_max_m3_h`.
    Fixed,
    /// Demand-controlled: chosen with the setpoints at every solve, the
    /// flow of least power between `fresh_air_demand_min_m3_h_per_passenger`
    /// for every passenger (at least `fresh_air_min_m3_h`) and
    /// `fresh_air_max_m3_h` that keeps the cabin's CO2 at or below
    /// `co2_limit_ppm` (more where outdoor air cools for free); see
    /// [`crate::solver::fresh_air`].
    Demand,
}

/// What one solve takes for the cabin air where it is not the bus file's
/// `[cabin_air]`: the unit's outdoor-air flow (a demand-controlled choice,
/// [`crate::solver::fresh_air`]) and the outdoor air's humidity and
/// pressure (a weather hour's); and a cabin humidity held where the
/// model's is fixed (a measured one: the daemon's humidity correction,
/// [`crate::table::humidity`]). `None` takes the bus file's; without the
/// section only the cabin humidity applies (the paper's dry cabin).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AirOverride {
    /// The unit's outdoor air (m³/h at ρ∞).
    pub v_fresh_m3_h: Option<f64>,
    /// Ambient relative humidity (%).
    pub rh_amb_pct: Option<f64>,
    /// Ambient (station) pressure (Pa).
    pub p_amb_pa: Option<f64>,
    /// The cabin's relative humidity (%) the PMV is at where the model
    /// holds it fixed (instead of `comfort.phi_cab_pct`); a water balance
    /// (`humidity = "balance"`) ignores it.
    pub rh_cab_pct: Option<f64>,
}

impl AirOverride {
    /// The outdoor air of a weather hour (its humidity and pressure where
    /// the file gives them).
    pub fn weather(rh_amb_pct: Option<f64>, p_amb_pa: Option<f64>) -> Self {
        AirOverride {
            v_fresh_m3_h: None,
            rh_amb_pct,
            p_amb_pa,
            rh_cab_pct: None,
        }
    }

    /// This with the unit's outdoor air at `v_fresh_m3_h`.
    pub fn with_fresh_air(self, v_fresh_m3_h: f64) -> Self {
        AirOverride {
            v_fresh_m3_h: Some(v_fresh_m3_h),
            ..self
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CabinAirConfig {
    pub humidity: Humidity,
    pub fresh_air: FreshAir,
    /// Outdoor air per passenger (m³/h at ρ∞).
    pub fresh_air_m3_h_per_passenger: f64,
    /// The least outdoor air per passenger under demand control (m³/h;
    /// the CO2 limit may ask for more). Absent: 0.
    #[serde(default)]
    pub fresh_air_demand_min_m3_h_per_passenger: f64,
    /// Outdoor air however few ride (m³/h).
    pub fresh_air_min_m3_h: f64,
    /// The unit's most outdoor air (m³/h).
    pub fresh_air_max_m3_h: f64,
    /// Outdoor air through the closed shell (m³/h).
    pub leakage_m3_h: f64,
    /// Air through the evaporator, return plus fresh (m³/h).
    pub coil_air_m3_h: f64,
    /// The coil's bypass factor (0 … 1).
    pub bypass_factor: f64,
    /// Ambient relative humidity where the scenario gives none (%).
    pub rh_amb_pct: f64,
    /// Ambient (station) pressure where the scenario gives none (Pa).
    pub p_amb_pa: f64,
    /// CO2 each passenger breathes out (L/h).
    pub co2_l_h_per_passenger: f64,
    /// Outdoor CO2 (ppm).
    pub co2_outdoor_ppm: f64,
    /// The cabin's CO2 limit (ppm), reported against.
    pub co2_limit_ppm: f64,
}

impl CabinAirConfig {
    /// This section with the humidity and fresh-air modes set: the
    /// studies' cabins (the dry one of the paper also without leakage,
    /// the doors its only air exchange).
    pub fn with_modes(&self, humidity: Humidity, fresh_air: FreshAir) -> Self {
        let mut a = self.clone();
        (a.humidity, a.fresh_air) = (humidity, fresh_air);
        if humidity == Humidity::Fixed && fresh_air == FreshAir::None {
            a.leakage_m3_h = 0.0;
        }
        a
    }

    /// The outdoor air through the unit with `passengers` on board (m³/h);
    /// with demand control the least it may take (a solve chooses the
    /// flow, [`crate::solver::fresh_air`]).
    pub fn fresh_air_m3_h(&self, passengers: f64) -> f64 {
        let per_passenger = match self.fresh_air {
            FreshAir::None => return 0.0,
            FreshAir::Fixed => self.fresh_air_m3_h_per_passenger,
            FreshAir::Demand => self.fresh_air_demand_min_m3_h_per_passenger,
        };
        (per_passenger * passengers.max(0.0))
            .max(self.fresh_air_min_m3_h)
            .min(self.fresh_air_max_m3_h)
    }

    /// Every flow ≥ 0 and the unit's range in order, the bypass factor
    /// below 1, humidity and pressure physical; the error names the key.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, value: f64, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key: format!("cabin_air.{key}"),
            value: value.to_string(),
            problem: problem.to_string(),
        };
        for (key, v) in [
            ("fresh_air_m3_h_per_passenger", self.fresh_air_m3_h_per_passenger),
            (
                "fresh_air_demand_min_m3_h_per_passenger",
                self.fresh_air_demand_min_m3_h_per_passenger,
            ),
            ("fresh_air_min_m3_h", self.fresh_air_min_m3_h),
            ("fresh_air_max_m3_h", self.fresh_air_max_m3_h),
            ("leakage_m3_h", self.leakage_m3_h),
            ("co2_l_h_per_passenger", self.co2_l_h_per_passenger),
            ("co2_outdoor_ppm", self.co2_outdoor_ppm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(key, v, "must be a number ≥ 0"));
            }
        }
        if self.fresh_air_max_m3_h < self.fresh_air_min_m3_h {
            return Err(bad(
                "fresh_air_max_m3_h",
                self.fresh_air_max_m3_h,
                "must be at least fresh_air_min_m3_h",
            ));
        }
        if !(self.coil_air_m3_h.is_finite() && self.coil_air_m3_h > 0.0) {
            return Err(bad("coil_air_m3_h", self.coil_air_m3_h, "must be a number > 0"));
        }
        if self.fresh_air_max_m3_h > self.coil_air_m3_h {
            return Err(bad(
                "fresh_air_max_m3_h",
                self.fresh_air_max_m3_h,
                "the fresh air passes the coil: at most coil_air_m3_h",
            ));
        }
        if !(0.0..1.0).contains(&self.bypass_factor) {
            return Err(bad(
                "bypass_factor",
                self.bypass_factor,
                "must lie in 0 … 1 (1 excluded)",
            ));
        }
        if !(0.0..=100.0).contains(&self.rh_amb_pct) {
            return Err(bad("rh_amb_pct", self.rh_amb_pct, "is a percentage, 0 … 100"));
        }
        if !(50_000.0..=110_000.0).contains(&self.p_amb_pa) {
            return Err(bad("p_amb_pa", self.p_amb_pa, "must lie in 50,000 … 110,000 Pa"));
        }
        if !(self.co2_limit_ppm.is_finite() && self.co2_limit_ppm > self.co2_outdoor_ppm) {
            return Err(bad(
                "co2_limit_ppm",
                self.co2_limit_ppm,
                "must be above co2_outdoor_ppm",
            ));
        }
        Ok(())
    }
}
