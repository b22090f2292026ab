//! The bus file's `[local_comfort]` section and its validation: where the
//! radiant asymmetry of EN ISO 7730:2005 clause 6.5 is taken, the cabin
//! air's turbulence, and the category of Table A.1. The standard's
//! equations themselves are in [`crate::comfort::local`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::comfort::local::{LocalLimits, category_limits};
use crate::physics::config_error::ConfigError;

/// The bus file's optional `[local_comfort]` section: where the radiant
/// asymmetry is taken, the turbulence of the cabin air, and the category of
/// Table A.1 whose limits a solved state is held against. Without it no
/// local discomfort is reported. Every number's source is in
/// `config/bus.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalComfortConfig {
    /// Height above the floor of the plane element whose two half spaces
    /// give the radiant asymmetry (m).
    pub plane_height_m: f64,
    /// Turbulence intensity Tu of the cabin air at the passengers (%).
    pub turbulence_pct: f64,
    /// "A", "B" or "C" of EN ISO 7730:2005 Table A.1.
    pub category: String,
}

impl LocalComfortConfig {
    /// The height inside the cabin, Tu inside clause 6.2's 10–60 % (0 is
    /// allowed: laminar air), a known category; the error names the key.
    pub fn validate(&self, path: &Path, cabin_height_m: f64) -> Result<(), ConfigError> {
        let bad = |key: &str, value: String, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key: format!("local_comfort.{key}"),
            value,
            problem: problem.to_string(),
        };
        if !(self.plane_height_m.is_finite() && self.plane_height_m > 0.0 && self.plane_height_m < cabin_height_m) {
            return Err(bad(
                "plane_height_m",
                self.plane_height_m.to_string(),
                "must lie above the floor and below the ceiling (cabin.height_m)",
            ));
        }
        if !(0.0..=100.0).contains(&self.turbulence_pct) {
            return Err(bad(
                "turbulence_pct",
                self.turbulence_pct.to_string(),
                "is a percentage, 0 … 100",
            ));
        }
        if category_limits(&self.category).is_none() {
            return Err(bad(
                "category",
                format!("{:?}", self.category),
                "must be \"A\", \"B\" or \"C\" (EN ISO 7730:2005 Table A.1)",
            ));
        }
        Ok(())
    }
}

impl LocalComfortConfig {
    /// Table A.1's limits of the configured category (B where the name is
    /// unknown; [`LocalComfortConfig::validate`] refuses such a file).
    pub fn limits(&self) -> LocalLimits {
        category_limits(&self.category).unwrap_or_else(|| category_limits("B").expect("B exists"))
    }
}
