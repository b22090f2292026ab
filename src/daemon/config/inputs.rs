//! The daemon's `[inputs.*]` sections: where each of the model's four
//! inputs comes from (a CAN signal through the DBC, or a Zenoh key) and
//! how it is conditioned (plausible range, step limit, smoothing,
//! staleness, a default while it is missing). Part of `config`, which
//! re-exports these types and checks them against the DBC and each other.

use serde::Deserialize;

use crate::daemon::condition::ScalarSpec;
use crate::daemon::event::InputName;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    Can,
    Zenoh,
}

/// One model input as configured.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSpec {
    pub source: Source,
    #[serde(default)]
    pub message: Option<String>,
    #[serde(default)]
    pub signal: Option<String>,
    /// Irradiance only: the solar sensor's maximum (AMB2 SPN 2611).
    #[serde(default)]
    pub max_signal: Option<String>,
    /// Zenoh key expression of the input.
    #[serde(default)]
    pub key: Option<String>,
    pub required: bool,
    /// Value used while a non-required input is stale or missing.
    #[serde(default)]
    pub default: Option<f64>,
    pub stale_after_s: f64,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub max_step_per_s: Option<f64>,
    #[serde(default)]
    pub tau_s: Option<f64>,
    /// Doors only: raw values meaning "a door is open".
    #[serde(default)]
    pub open_values: Option<Vec<f64>>,
    /// Doors only: the sliding window of the open fraction.
    #[serde(default)]
    pub window_s: Option<f64>,
}

impl InputSpec {
    pub fn scalar_spec(&self) -> ScalarSpec {
        ScalarSpec {
            min: self.min.unwrap_or(f64::NEG_INFINITY),
            max: self.max.unwrap_or(f64::INFINITY),
            max_step_per_s: self.max_step_per_s.unwrap_or(f64::INFINITY),
            tau_s: self.tau_s.unwrap_or(0.0),
            stale_after_s: self.stale_after_s,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inputs {
    pub ambient: InputSpec,
    pub irradiance: InputSpec,
    pub passengers: InputSpec,
    pub doors: InputSpec,
}

impl Inputs {
    /// The spec of one input.
    pub fn get(&self, name: InputName) -> &InputSpec {
        match name {
            InputName::Ambient => &self.ambient,
            InputName::Irradiance => &self.irradiance,
            InputName::Passengers => &self.passengers,
            InputName::Doors => &self.doors,
        }
    }

    /// All four, in [`InputName::ALL`] order.
    pub fn all(&self) -> [(InputName, &InputSpec); 4] {
        InputName::ALL.map(|n| (n, self.get(n)))
    }
}
