//! The climate study's configuration (`config/climates.toml`): the
//! climates (weather file, time zone, summer time), the HVAC systems made
//! of the unit files of `config/hvac/`, the variants (± radiant panels,
//! ± backup heater), the comparison windows and the sizing sweep.
//!
//! Strict like the other configs: unknown or missing keys, a unit file that
//! does not exist or lacks the mode it is used for, and values out of range
//! are errors naming the file and the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::hvac::{HvacSystem, HvacUnit};
use crate::physics::config::{BusConfig, ConfigError};
use crate::study::config::DstRule;

/// The default climate-study file, relative to the repository root.
pub const DEFAULT_CLIMATES_FILE: &str = "config/climates.toml";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    pub half_widths: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Radiant {
    pub edge_scales: Vec<f64>,
    pub t_rh_c: Vec<f64>,
}

/// One system: unit file names (stems in `hvac_dir`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    pub name: String,
    pub heating: String,
    pub cooling: String,
    #[serde(default)]
    pub backup: Option<String>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variants {
    pub radiant: Vec<bool>,
    pub backup: Vec<bool>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sizing {
    pub half_width: f64,
    pub units: Vec<String>,
    pub backup: String,
    pub q_heat_rated_w: Vec<f64>,
}

/// One climate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClimateSpec {
    pub id: String,
    pub name: String,
    pub class: String,
    pub weather_file: PathBuf,
    pub dst: DstRule,
    #[serde(default)]
    pub utc_offset_h: Option<f64>,
    #[serde(default)]
    pub lat_deg: Option<f64>,
    #[serde(default)]
    pub lon_deg: Option<f64>,
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClimatesConfig {
    pub hvac_dir: PathBuf,
    pub comparison: Comparison,
    pub radiant: Radiant,
    #[serde(rename = "system")]
    pub systems: Vec<SystemSpec>,
    pub variants: Variants,
    pub sizing: Sizing,
    #[serde(rename = "climate")]
    pub climates: Vec<ClimateSpec>,
}

fn invalid(path: &Path, key: &str, value: String, problem: &str) -> ConfigError {
    ConfigError::Invalid {
        path: path.to_owned(),
        key: key.to_string(),
        value,
        problem: problem.to_string(),
    }
}

impl ClimatesConfig {
    /// Read, parse and validate. `hvac_dir` of the built-in file is the
    /// built-in set's (see [`crate::defaults::working_dir_path`]).
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let mut c = Self::from_toml_str(
            &crate::physics::config::read_file(path, "pass an existing file with --climates-file")?,
            path,
        )?;
        c.hvac_dir = crate::defaults::working_dir_path(path, &c.hvac_dir);
        Ok(c)
    }

    /// Parse and validate text; `path` is used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let c: ClimatesConfig = crate::physics::config::parse_toml(text, path)?;
        c.validate(path)?;
        Ok(c)
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let windows = |key: &str, v: &[f64]| -> Result<(), ConfigError> {
            if v.is_empty() {
                return Err(invalid(path, key, "[]".into(), "needs at least one PMV half-width"));
            }
            for (i, &w) in v.iter().enumerate() {
                if !(w.is_finite() && (0.0..=3.0).contains(&w)) {
                    return Err(invalid(
                        path,
                        &format!("{key}[{}]", i + 1),
                        w.to_string(),
                        "must lie in 0 … 3",
                    ));
                }
            }
            Ok(())
        };
        windows("comparison.half_widths", &self.comparison.half_widths)?;
        windows("sizing.half_width", &[self.sizing.half_width])?;
        for (i, &s) in self.radiant.edge_scales.iter().enumerate() {
            if !(s.is_finite() && s > 0.0) {
                return Err(invalid(
                    path,
                    &format!("radiant.edge_scales[{}]", i + 1),
                    s.to_string(),
                    "must be > 0",
                ));
            }
        }
        for (i, &t) in self.radiant.t_rh_c.iter().enumerate() {
            if !(t.is_finite() && (20.0..=150.0).contains(&t)) {
                return Err(invalid(
                    path,
                    &format!("radiant.t_rh_c[{}]", i + 1),
                    t.to_string(),
                    "must lie in 20 … 150 °C",
                ));
            }
        }
        if self.systems.is_empty() {
            return Err(invalid(
                path,
                "system",
                "none".into(),
                "declare at least one [[system]]",
            ));
        }
        for (i, s) in self.systems.iter().enumerate() {
            if s.name.is_empty() || self.systems[..i].iter().any(|o| o.name == s.name) {
                return Err(invalid(
                    path,
                    &format!("system[{}].name", i + 1),
                    format!("{:?}", s.name),
                    "must be non-empty and unique",
                ));
            }
        }
        for (key, v) in [
            ("variants.radiant", &self.variants.radiant),
            ("variants.backup", &self.variants.backup),
        ] {
            if v.is_empty() || v.iter().enumerate().any(|(i, b)| v[..i].contains(b)) {
                return Err(invalid(
                    path,
                    key,
                    format!("{v:?}"),
                    "needs true, false or both, each once",
                ));
            }
        }
        if self.sizing.units.is_empty() {
            return Err(invalid(path, "sizing.units", "[]".into(), "name at least one unit"));
        }
        for (i, &q) in self.sizing.q_heat_rated_w.iter().enumerate() {
            if !(q.is_finite() && q > 0.0) || (i > 0 && q <= self.sizing.q_heat_rated_w[i - 1]) {
                return Err(invalid(
                    path,
                    &format!("sizing.q_heat_rated_w[{}]", i + 1),
                    q.to_string(),
                    "capacities must be positive and increasing",
                ));
            }
        }
        if self.sizing.q_heat_rated_w.is_empty() {
            return Err(invalid(
                path,
                "sizing.q_heat_rated_w",
                "[]".into(),
                "give at least one capacity",
            ));
        }
        if self.climates.is_empty() {
            return Err(invalid(
                path,
                "climate",
                "none".into(),
                "declare at least one [[climate]]",
            ));
        }
        for (i, c) in self.climates.iter().enumerate() {
            let key = |k: &str| format!("climate[{}] ({}).{k}", i + 1, c.id);
            if c.id.is_empty() || self.climates[..i].iter().any(|o| o.id == c.id) {
                return Err(invalid(
                    path,
                    &key("id"),
                    format!("{:?}", c.id),
                    "must be non-empty and unique",
                ));
            }
            if let Some(h) = c.utc_offset_h
                && !(h.is_finite() && (-12.0..=14.0).contains(&h))
            {
                return Err(invalid(
                    path,
                    &key("utc_offset_h"),
                    h.to_string(),
                    "must be a UTC offset, −12 … 14 h",
                ));
            }
            if let Some(v) = c.lat_deg
                && !(v.is_finite() && (-90.0..=90.0).contains(&v))
            {
                return Err(invalid(path, &key("lat_deg"), v.to_string(), "must lie in −90 … 90°"));
            }
            if let Some(v) = c.lon_deg
                && !(v.is_finite() && (-180.0..=180.0).contains(&v))
            {
                return Err(invalid(path, &key("lon_deg"), v.to_string(), "must lie in −180 … 180°"));
            }
        }
        Ok(())
    }

    /// The unit file `<hvac_dir>/<name>.toml`.
    pub fn unit_path(&self, name: &str) -> PathBuf {
        self.hvac_dir.join(format!("{name}.toml"))
    }

    /// Load a unit file by name.
    pub fn unit(&self, name: &str, bus: &BusConfig) -> Result<HvacUnit, ConfigError> {
        HvacUnit::load(self.unit_path(name), bus)
    }

    /// Every system with its variants: (label, system spec index, backup
    /// on, resolved system). A system without a backup runs once.
    pub fn resolve_systems(&self, bus: &BusConfig, path: &Path) -> Result<Vec<ResolvedSystem>, ConfigError> {
        let mut out = Vec::new();
        for (i, s) in self.systems.iter().enumerate() {
            let heater = self.unit(&s.heating, bus)?;
            let cooler = self.unit(&s.cooling, bus)?;
            let backup = s.backup.as_deref().map(|b| self.unit(b, bus)).transpose()?;
            let options: Vec<bool> = if backup.is_some() {
                self.variants.backup.clone()
            } else {
                vec![false]
            };
            for with_backup in options {
                let system = HvacSystem::from_units(&heater, if with_backup { backup.as_ref() } else { None }, &cooler)
                    .map_err(|problem| {
                        invalid(
                            path,
                            &format!("system[{}] ({})", i + 1, s.name),
                            String::new(),
                            &problem,
                        )
                    })?;
                let label = if backup.is_some() && with_backup {
                    format!("{} + backup", s.name)
                } else {
                    s.name.clone()
                };
                out.push(ResolvedSystem {
                    label,
                    spec: i,
                    with_backup,
                    heater: heater.name().to_string(),
                    system,
                });
            }
        }
        Ok(out)
    }
}

/// A system variant ready to price states.
#[derive(Debug, Clone)]
pub struct ResolvedSystem {
    pub label: String,
    /// Index into `systems`.
    pub spec: usize,
    pub with_backup: bool,
    /// The heating unit's name.
    pub heater: String,
    pub system: HvacSystem,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Edit;

    const FILE: &str = include_str!("../../../config/climates.toml");

    fn err(edit: impl Fn(String) -> String) -> String {
        ClimatesConfig::from_toml_str(&edit(FILE.to_string()), Path::new("test/climates.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bundled_file_loads_and_bad_keys_are_named() {
        let c = ClimatesConfig::from_toml_str(FILE, Path::new("c.toml")).unwrap();
        assert!(c.climates.len() >= 6);
        let e = err(|t| t.edit("half_widths = [0.5, 1.0]", "half_widths = [0.5, 4.0]"));
        assert!(
            e.contains("comparison.half_widths[2]") && e.contains("test/climates.toml"),
            "{e}"
        );
        let e = err(|t| t.edit("id = \"chicago\"", "id = \"northway\""));
        assert!(e.contains("climate[4]") && e.contains("unique"), "{e}");
        let e = err(|t| t.edit("[sizing]", "[sizing]\ncolour = 1"));
        assert!(e.contains("colour"), "{e}");
        let e = err(|t| t.edit("dst = \"eu\"", "dst = \"cet\""));
        assert!(e.contains("cet"), "{e}");
    }
}
