//! The bus configuration file (`config/bus.toml`): every parameter of the
//! paper's Sec. 2, the assumptions it leaves open, and their validation.
//!
//! Parsing is strict (`deny_unknown_fields`, no defaults), so a typo or a
//! forgotten key is an error naming the key and the file instead of a silent
//! default. After parsing, [`BusConfig::validate`] checks signs and ranges
//! and names the offending key.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// The default bus file, relative to the repository root.
pub const DEFAULT_BUS_FILE: &str = "config/bus.toml";

pub use crate::physics::config_error::ConfigError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Convection {
    pub h_rh_w_per_m2k: f64,
    pub h_si_w_per_m2k: f64,
    pub h_so_w_per_m2k: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shell {
    pub a_body_m2: f64,
    pub k_body_w_per_m2k: f64,
    pub a_roof_m2: f64,
    pub a_wall_m2: f64,
    pub alpha_paint: f64,
    pub zeta_roof: f64,
    pub zeta_win: f64,
    pub tau_win: f64,
    pub zeta_cab: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Doors {
    pub h_door_m: f64,
    pub w_door_tot_m: f64,
    pub c_d: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Air {
    pub rho_inf_kg_per_m3: f64,
    pub c_p_air_j_per_kgk: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Passengers {
    pub q_met_w: f64,
    pub met: f64,
    pub capacity: u32,
    pub cuboid_width_m: f64,
    pub cuboid_depth_m: f64,
    pub cuboid_height_m: f64,
    pub placement_seed: u64,
    pub placement_margin_m: f64,
    pub placement_min_spacing_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comfort {
    pub v_cab_m_per_s: f64,
    pub phi_cab_pct: f64,
    pub clo_floor: f64,
    /// Optional multiplier of the clothing insulation (after the floor);
    /// 1 when absent. The year-round study's sensitivity perturbs it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clo_scale: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cabin {
    pub length_m: f64,
    pub width_m: f64,
    pub height_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadiantHeaters {
    pub installed: bool,
    pub t_rh_target_c: f64,
    pub rows_y_center_m: Vec<f64>,
    pub panels_per_row: u32,
    pub panel_length_x_m: f64,
    pub panel_width_y_m: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shading {
    pub zeta_sh_by_month: [f64; 12],
    pub zeta_sh_default: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Heating {
    /// The reversible vapour-compression unit heats as a heat pump.
    Hp,
    /// PTC resistors, COP 1.
    Ptc,
}

/// Carnot-fraction COP curve: COP = eta · T_ref / (lift + approach), with
/// the lift T_cab − T∞ for heating and T∞ − T_cab for cooling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatPumpCurve {
    pub eta: f64,
    pub t_cond_ref_k: f64,
    pub approach_k: f64,
    pub cop_min: f64,
    pub cop_max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AirConditionerCurve {
    pub eta: f64,
    pub t_evap_ref_k: f64,
    pub approach_k: f64,
    pub cop_min: f64,
    pub cop_max: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hvac {
    pub heating: Heating,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_heat_max_w: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_cool_max_w: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_rh_max_w: Option<f64>,
    pub heat_pump: HeatPumpCurve,
    pub air_conditioner: AirConditionerCurve,
}

/// The whole bus file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    pub convection: Convection,
    pub shell: Shell,
    pub doors: Doors,
    pub air: Air,
    pub passengers: Passengers,
    pub comfort: Comfort,
    pub cabin: Cabin,
    pub radiant_heaters: RadiantHeaters,
    pub shading: Shading,
    pub hvac: Hvac,
    /// Heat capacities and the unit's controller for the dynamic bus;
    /// optional (the steady state does not use them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic: Option<crate::physics::dynamics::Dynamics>,
    /// Where and against which category local discomfort (EN ISO 7730
    /// clause 6) is reported; optional (without it, none is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_comfort: Option<crate::physics::local_comfort::LocalComfortConfig>,
    /// Humidity, fresh air, leakage, the coil and CO2
    /// ([`crate::physics::cabin_air_config`]); optional (without it, the
    /// paper's dry cabin with the doors its only air exchange).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cabin_air: Option<crate::physics::cabin_air_config::CabinAirConfig>,
}

/// Read a config file; the error names it and says, by `hint`, where its
/// path came from (e.g. "pass an existing file with --study"). A built-in
/// file (`embedded:/NAME`, see [`crate::defaults`]) is its built-in text.
pub fn read_file(path: &Path, hint: &'static str) -> Result<String, ConfigError> {
    if let Some(text) = crate::defaults::text(path) {
        return Ok(text.to_owned());
    }
    crate::bounded_io::read_text_capped(path, crate::bounded_io::caps::CONFIG_BYTES, "config").map_err(|source| {
        ConfigError::Read {
            path: path.to_owned(),
            source,
            hint,
        }
    })
}

/// Parse config-file text (strictly: the structs deny unknown keys); the
/// error names the file, and toml's message gives the line and column.
pub fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T, ConfigError> {
    toml::from_str(text).map_err(|e| ConfigError::Parse {
        path: path.to_owned(),
        message: e.to_string().trim_end().to_string(),
    })
}

impl BusConfig {
    /// Read, parse and validate a bus file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(&read_file(path, "pass an existing file with --bus")?, path)
    }

    /// Parse and validate bus-file text; `path` is only used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let cfg: BusConfig = parse_toml(text, path)?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The bundled default bus (`config/bus.toml`, compiled in).
    pub fn bundled() -> Self {
        Self::from_toml_str(include_str!("../../config/bus.toml"), Path::new(DEFAULT_BUS_FILE))
            .expect("the bundled config/bus.toml is valid (checked by tests)")
    }

    /// Range checks; the error names the first offending key.
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let c = Checker { path };
        self.check_positive(&c)?;
        self.check_non_negative(&c)?;
        self.check_fractions(&c)?;
        self.check_comfort(&c)?;
        self.check_passengers(&c)?;
        self.check_radiant_heaters(&c)?;
        self.check_hvac(&c)?;
        if let Some(l) = &self.local_comfort {
            l.validate(path, self.cabin.height_m)?;
        }
        if let Some(a) = &self.cabin_air {
            a.validate(path)?;
        }
        match &self.dynamic {
            Some(d) => d.validate(path),
            None => Ok(()),
        }
    }

    /// The quantities that must be finite and above 0 (coefficients,
    /// areas, sizes, the units' efficiencies and reference temperatures).
    fn check_positive(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        let positive = [
            ("convection.h_rh_w_per_m2k", c.convection.h_rh_w_per_m2k),
            ("convection.h_si_w_per_m2k", c.convection.h_si_w_per_m2k),
            ("convection.h_so_w_per_m2k", c.convection.h_so_w_per_m2k),
            ("shell.a_body_m2", c.shell.a_body_m2),
            ("shell.k_body_w_per_m2k", c.shell.k_body_w_per_m2k),
            ("doors.h_door_m", c.doors.h_door_m),
            ("air.rho_inf_kg_per_m3", c.air.rho_inf_kg_per_m3),
            ("air.c_p_air_j_per_kgk", c.air.c_p_air_j_per_kgk),
            ("passengers.met", c.passengers.met),
            ("passengers.cuboid_width_m", c.passengers.cuboid_width_m),
            ("passengers.cuboid_depth_m", c.passengers.cuboid_depth_m),
            ("passengers.cuboid_height_m", c.passengers.cuboid_height_m),
            ("cabin.length_m", c.cabin.length_m),
            ("cabin.width_m", c.cabin.width_m),
            ("cabin.height_m", c.cabin.height_m),
            ("hvac.heat_pump.eta", c.hvac.heat_pump.eta),
            ("hvac.heat_pump.t_cond_ref_k", c.hvac.heat_pump.t_cond_ref_k),
            ("hvac.heat_pump.approach_k", c.hvac.heat_pump.approach_k),
            ("hvac.heat_pump.cop_min", c.hvac.heat_pump.cop_min),
            ("hvac.air_conditioner.eta", c.hvac.air_conditioner.eta),
            ("hvac.air_conditioner.t_evap_ref_k", c.hvac.air_conditioner.t_evap_ref_k),
            ("hvac.air_conditioner.approach_k", c.hvac.air_conditioner.approach_k),
            ("hvac.air_conditioner.cop_min", c.hvac.air_conditioner.cop_min),
        ];
        for (key, v) in positive {
            if !v.is_finite() || v <= 0.0 {
                return Err(checker.bad(key, v, "must be a finite number greater than 0"));
            }
        }
        Ok(())
    }

    /// The areas and lengths (and the flow coefficient, heat and clothing
    /// floor) that must be finite and 0 or more.
    fn check_non_negative(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        let non_negative = [
            ("shell.a_roof_m2", c.shell.a_roof_m2),
            ("shell.a_wall_m2", c.shell.a_wall_m2),
            ("doors.w_door_tot_m", c.doors.w_door_tot_m),
            ("doors.c_d", c.doors.c_d),
            ("passengers.q_met_w", c.passengers.q_met_w),
            ("passengers.placement_margin_m", c.passengers.placement_margin_m),
            (
                "passengers.placement_min_spacing_m",
                c.passengers.placement_min_spacing_m,
            ),
            ("comfort.v_cab_m_per_s", c.comfort.v_cab_m_per_s),
            ("comfort.clo_floor", c.comfort.clo_floor),
            ("radiant_heaters.panel_length_x_m", c.radiant_heaters.panel_length_x_m),
            ("radiant_heaters.panel_width_y_m", c.radiant_heaters.panel_width_y_m),
        ];
        for (key, v) in non_negative {
            if !v.is_finite() || v < 0.0 {
                return Err(checker.bad(
                    key,
                    v,
                    "must be a finite number, 0 or more (an area or length can't be negative)",
                ));
            }
        }
        Ok(())
    }

    /// The absorptances, transmittances and shading factors, each a
    /// fraction in [0, 1] (the shading per month included).
    fn check_fractions(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        let mut fractions = vec![
            ("shell.alpha_paint", c.shell.alpha_paint),
            ("shell.zeta_roof", c.shell.zeta_roof),
            ("shell.zeta_win", c.shell.zeta_win),
            ("shell.tau_win", c.shell.tau_win),
            ("shell.zeta_cab", c.shell.zeta_cab),
            ("shading.zeta_sh_default", c.shading.zeta_sh_default),
        ];
        let month_keys: Vec<String> = (1..=12).map(|m| format!("shading.zeta_sh_by_month[{m}]")).collect();
        for (k, v) in month_keys.iter().zip(c.shading.zeta_sh_by_month) {
            fractions.push((k.as_str(), v));
        }
        for (key, v) in fractions {
            if !(0.0..=1.0).contains(&v) {
                return Err(checker.bad(key, v, "is a fraction and must lie in [0, 1]"));
            }
        }
        Ok(())
    }

    /// `[comfort]`: the clothing scale, if given, above 0, and the cabin's
    /// relative humidity in [0, 100] %.
    fn check_comfort(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        if let Some(v) = c.comfort.clo_scale
            && (!v.is_finite() || v <= 0.0)
        {
            return Err(checker.bad("comfort.clo_scale", v, "must be a finite number greater than 0"));
        }
        if !(0.0..=100.0).contains(&c.comfort.phi_cab_pct) {
            return Err(checker.bad(
                "comfort.phi_cab_pct",
                c.comfort.phi_cab_pct,
                "is a relative humidity and must lie in [0, 100] %",
            ));
        }
        Ok(())
    }

    /// `[passengers]`: room for at least one, and the passenger cuboid
    /// lower than the cabin.
    fn check_passengers(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        if c.passengers.capacity == 0 {
            return Err(checker.bad("passengers.capacity", 0.0, "must be at least 1"));
        }
        if c.passengers.cuboid_height_m >= c.cabin.height_m {
            return Err(checker.bad(
                "passengers.cuboid_height_m",
                c.passengers.cuboid_height_m,
                "must be lower than cabin.height_m",
            ));
        }
        Ok(())
    }

    /// `[radiant_heaters]`: a target temperature above absolute zero, and
    /// the panel rows inside the cabin's width and length.
    fn check_radiant_heaters(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        let rh = &c.radiant_heaters;
        if !rh.t_rh_target_c.is_finite() || rh.t_rh_target_c <= -273.15 {
            return Err(checker.bad(
                "radiant_heaters.t_rh_target_c",
                rh.t_rh_target_c,
                "must be a finite temperature above absolute zero",
            ));
        }
        for (i, y) in rh.rows_y_center_m.iter().enumerate() {
            let half = rh.panel_width_y_m / 2.0;
            if !y.is_finite() || *y - half < 0.0 || *y + half > c.cabin.width_m {
                return Err(checker.bad(
                    &format!("radiant_heaters.rows_y_center_m[{}]", i + 1),
                    *y,
                    "puts a panel row outside the cabin width",
                ));
            }
        }
        if rh.panels_per_row as f64 * rh.panel_length_x_m > c.cabin.length_m {
            return Err(checker.bad(
                "radiant_heaters.panels_per_row",
                rh.panels_per_row as f64,
                "panels of panel_length_x_m do not fit in cabin.length_m",
            ));
        }
        Ok(())
    }

    /// `[hvac]`: each unit's COP ceiling at least its floor, and the
    /// optional capacity limits finite and 0 or more.
    fn check_hvac(&self, checker: &Checker) -> Result<(), ConfigError> {
        let c = self;
        for (key, max, min) in [
            (
                "hvac.heat_pump.cop_max",
                c.hvac.heat_pump.cop_max,
                c.hvac.heat_pump.cop_min,
            ),
            (
                "hvac.air_conditioner.cop_max",
                c.hvac.air_conditioner.cop_max,
                c.hvac.air_conditioner.cop_min,
            ),
        ] {
            if !max.is_finite() || max < min {
                return Err(checker.bad(key, max, "must be finite and at least cop_min"));
            }
        }
        for (key, v) in [
            ("hvac.q_heat_max_w", c.hvac.q_heat_max_w),
            ("hvac.q_cool_max_w", c.hvac.q_cool_max_w),
            ("hvac.p_rh_max_w", c.hvac.p_rh_max_w),
        ] {
            if let Some(v) = v
                && (!v.is_finite() || v < 0.0)
            {
                return Err(checker.bad(key, v, "must be a finite power, 0 or more"));
            }
        }
        Ok(())
    }
}

/// The errors of [`BusConfig::validate`], naming the file at `path`.
struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    /// `key` holds `value`, which `problem`.
    fn bad(&self, key: &str, value: f64, problem: &str) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_owned(),
            key: key.to_string(),
            value: value.to_string(),
            problem: problem.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Edit;

    const BUNDLED: &str = include_str!("../../config/bus.toml");

    fn load(text: &str) -> Result<BusConfig, ConfigError> {
        BusConfig::from_toml_str(text, Path::new("test/bus.toml"))
    }

    #[test]
    fn bundled_file_loads_with_paper_values() {
        let c = load(BUNDLED).unwrap();
        assert_eq!(c.convection.h_rh_w_per_m2k, 2.1);
        assert_eq!(c.shell.a_body_m2, 199.0);
        assert_eq!(c.shell.k_body_w_per_m2k, 6.9);
        assert_eq!(c.doors.h_door_m, 1.95);
        assert_eq!(c.doors.w_door_tot_m, 4.4);
        assert_eq!(c.passengers.q_met_w, 125.0);
        assert_eq!(c.comfort.phi_cab_pct, 40.0);
    }

    #[test]
    fn unknown_key_is_named() {
        let text = BUNDLED.edit("c_d = 0.6", "c_d = 0.6\ncd_typo = 1.0");
        let e = load(&text).unwrap_err().to_string();
        assert!(e.contains("cd_typo") && e.contains("test/bus.toml"), "{e}");
    }

    #[test]
    fn missing_key_is_named() {
        let text = BUNDLED.edit("tau_win = 0.8", "");
        let e = load(&text).unwrap_err().to_string();
        assert!(e.contains("tau_win") && e.contains("test/bus.toml"), "{e}");
    }

    #[test]
    fn negative_area_is_named() {
        let text = BUNDLED.edit("a_roof_m2 = 48.6", "a_roof_m2 = -48.6");
        let e = load(&text).unwrap_err().to_string();
        assert!(e.contains("shell.a_roof_m2") && e.contains("test/bus.toml"), "{e}");
    }

    #[test]
    fn fraction_out_of_range_is_named() {
        let text = BUNDLED.edit("zeta_win = 0.35", "zeta_win = 1.35");
        let e = load(&text).unwrap_err().to_string();
        assert!(e.contains("shell.zeta_win"), "{e}");
        let text = BUNDLED.edit("[0.55, 0.50, 0.45", "[0.55, -0.50, 0.45");
        let e = load(&text).unwrap_err().to_string();
        assert!(e.contains("zeta_sh_by_month[2]"), "{e}");
    }
}
