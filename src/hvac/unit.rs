//! HVAC unit files (`config/hvac/*.toml`): one heating or cooling machine
//! (a PTC heater, a reversible heat pump of some refrigerant, an AC) with
//! its COP curve and its capacity in each mode it has. Every number of a
//! shipped file sits beside its source or is marked ASSUMPTION there.
//!
//! A COP curve is one of
//! - `form = "bus"`: the bus file's own curve (`[hvac.heat_pump]` for
//!   heating, `[hvac.air_conditioner]` for cooling), i.e. today's;
//! - `form = "resistive"`: COP 1 (heating only);
//! - `form = "anchored"`: the Carnot-fraction form of the bus file,
//!   COP = η·T_ref/(lift + approach) with the lift T_cab − T∞ (heating) or
//!   T∞ − T_cab (cooling), whose second-law efficiency η is fixed so that
//!   the curve passes through one measured point (`anchor_cop` at
//!   `anchor_t_amb_c`, `anchor_t_cab_c`).
//!
//! Loading is strict like the other configs: unknown or missing keys and
//! values out of range are errors naming the file and the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::capacity::Capacity;
use crate::physics::config::{AirConditionerCurve, BusConfig, ConfigError, HeatPumpCurve};

/// A COP curve as written in a unit file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "form", rename_all = "snake_case", deny_unknown_fields)]
pub enum CopSpec {
    /// The bus file's curve of the same mode.
    Bus,
    /// COP 1: electric resistance (heating only).
    Resistive,
    /// The Carnot-fraction form through one measured point.
    Anchored {
        anchor_cop: f64,
        anchor_t_amb_c: f64,
        anchor_t_cab_c: f64,
        /// T_cond,ref (heating) or T_evap,ref (cooling) of the form (K).
        t_ref_k: f64,
        approach_k: f64,
        cop_min: f64,
        cop_max: f64,
    },
}

/// One mode (heating or cooling) of a unit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeSpec {
    pub cop: CopSpec,
    #[serde(default = "unlimited")]
    pub capacity: Capacity,
}

fn unlimited() -> Capacity {
    Capacity::UNLIMITED
}

/// A unit file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitFile {
    /// A readable name, e.g. "R744 (CO₂) heat pump".
    pub name: String,
    /// The refrigerant, or "none" for a resistive heater.
    pub refrigerant: String,
    #[serde(default)]
    pub heating: Option<ModeSpec>,
    #[serde(default)]
    pub cooling: Option<ModeSpec>,
}

/// A unit's heating COP, resolved.
#[derive(Debug, Clone, PartialEq)]
pub enum HeatingCop {
    Resistive,
    HeatPump(HeatPumpCurve),
}

/// A unit file loaded, checked and resolved against a bus file.
#[derive(Debug, Clone, PartialEq)]
pub struct HvacUnit {
    pub path: PathBuf,
    /// The file's text verbatim (embedded in setpoint tables).
    pub text: String,
    pub file: UnitFile,
    pub heating: Option<(HeatingCop, Capacity)>,
    pub cooling: Option<(AirConditionerCurve, Capacity)>,
}

fn invalid(path: &Path, key: &str, value: String, problem: &str) -> ConfigError {
    ConfigError::Invalid {
        path: path.to_owned(),
        key: key.to_string(),
        value,
        problem: problem.to_string(),
    }
}

/// η of the Carnot-fraction form through (anchor_cop, lift): COP = η·T_ref/(lift + approach).
fn anchored_eta(
    path: &Path,
    key: &str,
    spec: &CopSpec,
    heating: bool,
) -> Result<(f64, f64, f64, f64, f64), ConfigError> {
    let CopSpec::Anchored {
        anchor_cop,
        anchor_t_amb_c,
        anchor_t_cab_c,
        t_ref_k,
        approach_k,
        cop_min,
        cop_max,
    } = *spec
    else {
        unreachable!("called for the anchored form only")
    };
    for (k, v) in [
        ("anchor_cop", anchor_cop),
        ("t_ref_k", t_ref_k),
        ("approach_k", approach_k),
        ("cop_min", cop_min),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(invalid(
                path,
                &format!("{key}.{k}"),
                v.to_string(),
                "must be a finite number greater than 0",
            ));
        }
    }
    for (k, v) in [("anchor_t_amb_c", anchor_t_amb_c), ("anchor_t_cab_c", anchor_t_cab_c)] {
        if !(v.is_finite() && (-60.0..=60.0).contains(&v)) {
            return Err(invalid(
                path,
                &format!("{key}.{k}"),
                v.to_string(),
                "must be a temperature in −60 … 60 °C",
            ));
        }
    }
    if !(cop_max.is_finite() && cop_max >= cop_min) {
        return Err(invalid(
            path,
            &format!("{key}.cop_max"),
            cop_max.to_string(),
            "must be finite and at least cop_min",
        ));
    }
    if !(cop_min..=cop_max).contains(&anchor_cop) {
        return Err(invalid(
            path,
            &format!("{key}.anchor_cop"),
            anchor_cop.to_string(),
            "must lie in cop_min … cop_max (the curve must pass through it)",
        ));
    }
    let lift = if heating {
        anchor_t_cab_c - anchor_t_amb_c
    } else {
        anchor_t_amb_c - anchor_t_cab_c
    };
    if lift + approach_k <= 0.0 {
        return Err(invalid(
            path,
            &format!("{key}.approach_k"),
            approach_k.to_string(),
            "the anchor's lift plus the approach must be positive",
        ));
    }
    Ok((
        anchor_cop * (lift + approach_k) / t_ref_k,
        t_ref_k,
        approach_k,
        cop_min,
        cop_max,
    ))
}

impl HvacUnit {
    /// Read, parse, check and resolve a unit file against `bus`.
    pub fn load(path: impl AsRef<Path>, bus: &BusConfig) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(
            &crate::physics::config::read_file(
                path,
                "pass an existing unit file (--unit, --backup, or a unit of the climates file)",
            )?,
            path,
            bus,
        )
    }

    /// [`Self::load`] from text; `path` is used in messages only.
    pub fn from_toml_str(text: &str, path: &Path, bus: &BusConfig) -> Result<Self, ConfigError> {
        let file: UnitFile = crate::physics::config::parse_toml(text, path)?;
        if file.heating.is_none() && file.cooling.is_none() {
            return Err(invalid(
                path,
                "heating",
                "absent".into(),
                "a unit needs [heating], [cooling] or both",
            ));
        }
        let heating = match &file.heating {
            None => None,
            Some(m) => {
                m.capacity
                    .validate()
                    .map_err(|p| invalid(path, "heating.capacity", String::new(), &p))?;
                let cop = match &m.cop {
                    CopSpec::Resistive => HeatingCop::Resistive,
                    CopSpec::Bus => HeatingCop::HeatPump(bus.hvac.heat_pump.clone()),
                    spec @ CopSpec::Anchored { .. } => {
                        let (eta, t_ref, approach, lo, hi) = anchored_eta(path, "heating.cop", spec, true)?;
                        HeatingCop::HeatPump(HeatPumpCurve {
                            eta,
                            t_cond_ref_k: t_ref,
                            approach_k: approach,
                            cop_min: lo,
                            cop_max: hi,
                        })
                    }
                };
                Some((cop, m.capacity.clone()))
            }
        };
        let cooling = match &file.cooling {
            None => None,
            Some(m) => {
                m.capacity
                    .validate()
                    .map_err(|p| invalid(path, "cooling.capacity", String::new(), &p))?;
                let curve = match &m.cop {
                    CopSpec::Resistive => {
                        return Err(invalid(
                            path,
                            "cooling.cop.form",
                            "\"resistive\"".into(),
                            "a resistance cannot cool; use \"bus\" or \"anchored\"",
                        ));
                    }
                    CopSpec::Bus => bus.hvac.air_conditioner.clone(),
                    spec @ CopSpec::Anchored { .. } => {
                        let (eta, t_ref, approach, lo, hi) = anchored_eta(path, "cooling.cop", spec, false)?;
                        AirConditionerCurve {
                            eta,
                            t_evap_ref_k: t_ref,
                            approach_k: approach,
                            cop_min: lo,
                            cop_max: hi,
                        }
                    }
                };
                Some((curve, m.capacity.clone()))
            }
        };
        Ok(HvacUnit {
            path: path.to_owned(),
            text: text.to_string(),
            file,
            heating,
            cooling,
        })
    }

    pub fn name(&self) -> &str {
        &self.file.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::config::Heating;
    use crate::physics::cop::CopModel;
    use crate::testing::Edit;

    const HP: &str = r#"
name = "test heat pump"
refrigerant = "R744"
[heating]
cop = { form = "anchored", anchor_cop = 2.4, anchor_t_amb_c = 0.0, anchor_t_cab_c = 20.0, t_ref_k = 308.15, approach_k = 30.0, cop_min = 1.0, cop_max = 5.0 }
[heating.capacity]
q_rated_w = 30000.0
fraction_by_t_amb_c = [[-20.0, 0.6], [0.0, 1.0]]
t_amb_min_c = -30.0
[cooling]
cop = { form = "bus" }
"#;

    fn load(text: &str) -> Result<HvacUnit, ConfigError> {
        HvacUnit::from_toml_str(text, Path::new("test/unit.toml"), &BusConfig::bundled())
    }

    #[test]
    fn anchored_curve_passes_through_its_anchor() {
        let u = load(HP).unwrap();
        let Some((HeatingCop::HeatPump(curve), cap)) = &u.heating else {
            panic!("a heat pump")
        };
        let bus = BusConfig::bundled();
        let m = CopModel {
            heating: Heating::Hp,
            heat_pump: curve.clone(),
            air_conditioner: u.cooling.as_ref().unwrap().0.clone(),
        };
        assert!((m.heating_cop(20.0) - 2.4).abs() < 1e-12);
        // Carnot form: at a lift of 45 K, 2.4 · 50 / 75.
        assert!((m.heating_cop(45.0) - 2.4 * 50.0 / 75.0).abs() < 1e-12);
        assert_eq!(m.air_conditioner, bus.hvac.air_conditioner);
        assert_eq!(cap.max_w(-10.0), 24_000.0);
    }

    #[test]
    fn errors_name_file_and_key() {
        let e = load(&HP.edit("anchor_cop = 2.4", "anchor_cop = 6.0"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("test/unit.toml") && e.contains("heating.cop.anchor_cop"),
            "{e}"
        );
        let e = load(&HP.edit("q_rated_w = 30000.0", "q_rated_w = -3.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("heating.capacity") && e.contains("q_rated_w"), "{e}");
        let e = load(&HP.edit("cop = { form = \"bus\" }", "cop = { form = \"resistive\" }"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cooling.cop.form"), "{e}");
        let e = load(&HP.edit("refrigerant = \"R744\"", "refrigerant = \"R744\"\ncolour = 1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("colour"), "{e}");
        let e = load(&HP.edit("form = \"bus\"", "form = \"magic\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("magic") || e.contains("variant"), "{e}");
    }
}
