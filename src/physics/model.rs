//! The bus model ready to solve: the configuration, its COP curves, the
//! radiant panels and the passenger spots with their view fractions, and
//! the operating scenario (weather, passengers, doors) it is solved for.
//!
//! Building a [`BusModel`] does the expensive geometry once (view factors
//! for every passenger spot); solving a [`Scenario`] then costs microseconds.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::comfort::view_factor::CeilingRect;
use crate::physics::config::{BusConfig, Heating};
use crate::physics::cop::CopModel;
use crate::physics::geometry::{self, GeometryError, PassengerSpot};

/// Gravitational acceleration (m/s²), eq. (6).
pub const G_M_PER_S2: f64 = 9.81;
/// Stefan–Boltzmann constant (W/m²K⁴), eqs. (13)–(14).
pub const SIGMA_W_PER_M2K4: f64 = 5.67e-8;
/// °C → K.
pub const KELVIN_OFFSET: f64 = 273.15;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error("radiant panel scale {0} must be a finite number ≥ 0")]
    PanelScale(f64),
    #[error("radiant panel temperature {0} °C must be finite and above absolute zero")]
    PanelTemperature(f64),
}

/// A configured bus, ready to solve scenarios.
#[derive(Debug, Clone)]
pub struct BusModel {
    pub config: BusConfig,
    pub cop: CopModel,
    /// Ceiling panels of the radiant heaters (empty when not installed).
    pub panels: Vec<CeilingRect>,
    /// A_rh (m²).
    pub a_rh_m2: f64,
    /// T_rh,tgt of eq. (23) (°C).
    pub t_rh_target_c: f64,
    /// Passenger spots, `capacity` of them, in boarding order.
    pub spots: Vec<PassengerSpot>,
    /// For each spot, the view factor from an upward-facing plane element
    /// at `local_comfort.plane_height_m` to the panels (Howell B-3), the
    /// weight of T_rh⁴ in the upper plane radiant temperature; empty
    /// without `[local_comfort]` or panels.
    pub rh_up_view_factors: Vec<f64>,
    /// ρ∞·c_p·C_d·√(g·h³)/3·w_door of eq. (6) (W/K).
    pub door_coeff_w_per_k: f64,
    /// The panels' edge scale relative to the bus file's layout.
    panel_scale: f64,
}

impl BusModel {
    /// Build the model of a validated configuration.
    pub fn new(config: BusConfig) -> Result<Self, ModelError> {
        let scale = if config.radiant_heaters.installed { 1.0 } else { 0.0 };
        let t_rh = config.radiant_heaters.t_rh_target_c;
        Self::build(config, scale, t_rh)
    }

    /// The bundled default bus.
    pub fn bundled() -> Self {
        Self::new(BusConfig::bundled()).expect("bundled bus builds (checked by tests)")
    }

    fn build(config: BusConfig, panel_scale: f64, t_rh_target_c: f64) -> Result<Self, ModelError> {
        Self::build_reusing(config, panel_scale, t_rh_target_c, None)
    }

    /// Build a model; `reuse` (panels and passenger spots) is used
    /// instead of recomputing it when the caller knows it is what
    /// `config` and `panel_scale` give.
    fn build_reusing(
        config: BusConfig,
        panel_scale: f64,
        t_rh_target_c: f64,
        reuse: Option<(Vec<CeilingRect>, Vec<PassengerSpot>)>,
    ) -> Result<Self, ModelError> {
        if !panel_scale.is_finite() || panel_scale < 0.0 {
            return Err(ModelError::PanelScale(panel_scale));
        }
        if !t_rh_target_c.is_finite() || t_rh_target_c <= -KELVIN_OFFSET {
            return Err(ModelError::PanelTemperature(t_rh_target_c));
        }
        let (panels, spots) = match reuse {
            Some(g) => g,
            None => {
                let panels = if panel_scale > 0.0 {
                    geometry::panel_layout(&config.radiant_heaters, &config.cabin, panel_scale)
                } else {
                    Vec::new()
                };
                let spots = geometry::place_passengers(&config, &panels)?;
                (panels, spots)
            }
        };
        let d = &config.doors;
        let a = &config.air;
        let door_coeff = a.rho_inf_kg_per_m3 * a.c_p_air_j_per_kgk * d.c_d * (G_M_PER_S2 * d.h_door_m.powi(3)).sqrt()
            / 3.0
            * d.w_door_tot_m;
        let cop = CopModel {
            heating: config.hvac.heating,
            heat_pump: config.hvac.heat_pump.clone(),
            air_conditioner: config.hvac.air_conditioner.clone(),
        };
        let rh_up_view_factors = match &config.local_comfort {
            Some(l) if !panels.is_empty() => {
                let c_m = config.cabin.height_m - l.plane_height_m;
                spots
                    .iter()
                    .map(|s| {
                        panels
                            .iter()
                            .map(|p| crate::comfort::local::element_view_factor_up(s.x_m, s.y_m, c_m, p))
                            .sum()
                    })
                    .collect()
            }
            _ => Vec::new(),
        };
        Ok(BusModel {
            a_rh_m2: geometry::panel_area_m2(&panels),
            rh_up_view_factors,
            config,
            cop,
            panels,
            t_rh_target_c,
            spots,
            door_coeff_w_per_k: door_coeff,
            panel_scale,
        })
    }

    /// [`BusModel::new`] for another configuration of the same bus: the
    /// panels and passenger spots (random placement and view factors, the
    /// expensive part) are reused when the sections they come from
    /// (`passengers`, `cabin`, `radiant_heaters`) are unchanged, and
    /// computed afresh otherwise. The result is the same as `new`'s.
    pub fn with_config(&self, config: BusConfig) -> Result<Self, ModelError> {
        let scale = if config.radiant_heaters.installed { 1.0 } else { 0.0 };
        let t_rh = config.radiant_heaters.t_rh_target_c;
        let same_geometry = scale == self.panel_scale
            && config.passengers == self.config.passengers
            && config.cabin == self.config.cabin
            && config.radiant_heaters == self.config.radiant_heaters;
        let reuse = same_geometry.then(|| (self.panels.clone(), self.spots.clone()));
        Self::build_reusing(config, scale, t_rh, reuse)
    }

    /// The same bus with another heating concept (HP or PTC).
    pub fn with_heating(&self, heating: Heating) -> Self {
        let mut m = self.clone();
        m.cop.heating = heating;
        m.config.hvac.heating = heating;
        m
    }

    /// The same bus with the panels' edges scaled by `scale` (area by
    /// scale²; 0 removes them) and run at `t_rh_target_c`.
    pub fn with_radiant_heaters(&self, scale: f64, t_rh_target_c: f64) -> Result<Self, ModelError> {
        let mut cfg = self.config.clone();
        cfg.radiant_heaters.installed = scale > 0.0;
        cfg.radiant_heaters.t_rh_target_c = t_rh_target_c;
        let mut m = Self::build(cfg, scale, t_rh_target_c)?;
        m.cop.heating = self.cop.heating;
        Ok(m)
    }

    /// Whether radiant panels exist to be switched on.
    pub fn has_radiant_heaters(&self) -> bool {
        self.a_rh_m2 > 0.0
    }

    /// Passenger capacity.
    pub fn capacity(&self) -> usize {
        self.spots.len()
    }

    /// Shading fraction ζ_sh for a calendar month (1–12), or the default.
    ///
    /// ```
    /// use hvac_setpoint::physics::model::BusModel;
    ///
    /// let bus = BusModel::bundled();
    /// assert_eq!(bus.zeta_sh(None), bus.config.shading.zeta_sh_default);
    /// assert_eq!(bus.zeta_sh(Some(7)), bus.config.shading.zeta_sh_by_month[6]);
    /// assert_eq!(bus.zeta_sh(Some(13)), bus.zeta_sh(None));
    /// ```
    pub fn zeta_sh(&self, month: Option<u32>) -> f64 {
        match month {
            Some(m @ 1..=12) => self.config.shading.zeta_sh_by_month[m as usize - 1],
            _ => self.config.shading.zeta_sh_default,
        }
    }
}

#[derive(Debug, Error, Clone, PartialEq)]
pub enum ScenarioError {
    #[error("scenario input {name} = {value} is not a finite number")]
    NotFinite { name: &'static str, value: f64 },
    #[error("scenario input {name} = {value} is outside {range}")]
    OutOfRange {
        name: &'static str,
        value: f64,
        range: String,
    },
}

/// The conditions one steady state is solved for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scenario {
    /// Ambient temperature T∞ (°C).
    pub t_amb_c: f64,
    /// Direct normal irradiance I_dni (W/m²).
    pub dni_w_m2: f64,
    /// Diffuse horizontal irradiance I_dhi (W/m²).
    pub dhi_w_m2: f64,
    /// Sun altitude β (degrees; ≤ 0 at night).
    pub sun_altitude_deg: f64,
    /// Passengers on board N_pass (may be fractional: an hourly mean).
    pub passengers: f64,
    /// Fraction of time the doors are open ζ_door.
    pub door_open_frac: f64,
    /// Fraction of time the bus is shaded ζ_sh.
    pub zeta_sh: f64,
}

impl Scenario {
    /// Check every input for the model; `capacity` bounds the passengers.
    ///
    /// ```
    /// use hvac_setpoint::physics::model::{BusModel, Scenario, ScenarioError};
    ///
    /// let bus = BusModel::bundled();
    /// let sc = Scenario {
    ///     t_amb_c: 5.0,
    ///     dni_w_m2: 0.0,
    ///     dhi_w_m2: 50.0,
    ///     sun_altitude_deg: 10.0,
    ///     passengers: 30.0,
    ///     door_open_frac: 0.1,
    ///     zeta_sh: 0.4,
    /// };
    /// assert_eq!(sc.validate(bus.capacity()), Ok(()));
    /// let doors = Scenario { door_open_frac: 1.5, ..sc };
    /// assert!(matches!(
    ///     doors.validate(bus.capacity()),
    ///     Err(ScenarioError::OutOfRange { name: "door_open_frac", .. })
    /// ));
    /// let crowd = Scenario { passengers: bus.capacity() as f64 + 1.0, ..sc };
    /// assert!(crowd.validate(bus.capacity()).is_err());
    /// ```
    pub fn validate(&self, capacity: usize) -> Result<(), ScenarioError> {
        let fields = [
            ("ambient (t_amb_c)", self.t_amb_c),
            ("dni_w_m2", self.dni_w_m2),
            ("dhi_w_m2", self.dhi_w_m2),
            ("sun_altitude_deg", self.sun_altitude_deg),
            ("passengers", self.passengers),
            ("door_open_frac", self.door_open_frac),
            ("zeta_sh", self.zeta_sh),
        ];
        for (name, value) in fields {
            if !value.is_finite() {
                return Err(ScenarioError::NotFinite { name, value });
            }
        }
        let range = |name, value: f64, lo: f64, hi: f64| {
            if value < lo || value > hi {
                Err(ScenarioError::OutOfRange {
                    name,
                    value,
                    range: format!("[{lo}, {hi}]"),
                })
            } else {
                Ok(())
            }
        };
        range("ambient (t_amb_c)", self.t_amb_c, -60.0, 60.0)?;
        range("dni_w_m2", self.dni_w_m2, 0.0, 1500.0)?;
        range("dhi_w_m2", self.dhi_w_m2, 0.0, 1000.0)?;
        range("sun_altitude_deg", self.sun_altitude_deg, -90.0, 90.0)?;
        range("passengers", self.passengers, 0.0, capacity as f64)?;
        range("door_open_frac", self.door_open_frac, 0.0, 1.0)?;
        range("zeta_sh", self.zeta_sh, 0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_config_equals_new() {
        let base = BusModel::bundled();
        let mut thermal = base.config.clone();
        thermal.shell.k_body_w_per_m2k *= 1.01;
        let mut seat = base.config.clone();
        seat.passengers.placement_seed += 1;
        let mut off = base.config.clone();
        off.radiant_heaters.installed = false;
        for cfg in [thermal, seat, off] {
            let reused = base.with_config(cfg.clone()).unwrap();
            let fresh = BusModel::new(cfg).unwrap();
            assert_eq!(reused.spots, fresh.spots);
            assert_eq!(reused.panels, fresh.panels);
            assert_eq!(reused.config, fresh.config);
            assert_eq!(reused.door_coeff_w_per_k, fresh.door_coeff_w_per_k);
        }
    }
}
