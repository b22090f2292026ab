//! The daemon's `[inputs.*]` sections: where each of the model's four
//! inputs comes from (a CAN signal through the DBC, or a Zenoh key) and
//! how it is conditioned (range, plausibility band, step limit, stuck-at
//! time, smoothing, staleness, a default while it is missing, the
//! preferred CAN source address). Part of `config`, which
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
    /// The plausibility keys (see [`SignalHealthSpec`]).
    #[serde(default)]
    pub plausible: Option<[f64; 2]>,
    #[serde(default)]
    pub stuck_after_s: f64,
    #[serde(default)]
    pub preferred_source_address: Option<u8>,
}

/// The keys every conditioned signal (an input, a feedback signal) has for
/// its plausibility: the band, the stuck-at time, the preferred source.
/// All optional: without them the band is the range widened by its width
/// ([`ScalarSpec::default_band`]), stuck-at is off and the first source
/// with a valid value is used.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SignalHealthSpec {
    /// `[lowest, highest]` plausible value: outside, a sample is rejected.
    pub plausible: Option<[f64; 2]>,
    /// A raw value unchanged to the bit for longer than this while the bus
    /// is in service is flagged (s; 0: off).
    pub stuck_after_s: f64,
    /// The J1939 source address to take a CAN signal from when several
    /// nodes send its PGN (None: the first with a valid value).
    pub preferred_source_address: Option<u8>,
}

impl SignalHealthSpec {
    /// The spec of a scalar with these limits.
    pub fn scalar_spec(
        &self,
        min: Option<f64>,
        max: Option<f64>,
        max_step_per_s: Option<f64>,
        tau_s: Option<f64>,
        stale_after_s: f64,
    ) -> ScalarSpec {
        let (min, max) = (min.unwrap_or(f64::NEG_INFINITY), max.unwrap_or(f64::INFINITY));
        let (plausible_min, plausible_max) = match self.plausible {
            Some([lo, hi]) => (lo, hi),
            None => ScalarSpec::default_band(min, max),
        };
        ScalarSpec {
            min,
            max,
            plausible_min,
            plausible_max,
            max_step_per_s: max_step_per_s.unwrap_or(f64::INFINITY),
            tau_s: tau_s.unwrap_or(0.0),
            stale_after_s,
            stuck_after_s: self.stuck_after_s,
        }
    }

    /// Check the keys of the table `table` (e.g. `inputs.ambient`).
    pub fn validate(&self, table: &str) -> Result<(), String> {
        if let Some([lo, hi]) = self.plausible
            && (lo.is_nan() || hi.is_nan() || lo > hi)
        {
            return Err(format!(
                "{table}.plausible = [{lo}, {hi}]: give [lowest, highest] plausible value, lowest ≤ highest"
            ));
        }
        if !self.stuck_after_s.is_finite() || self.stuck_after_s < 0.0 {
            return Err(format!(
                "{table}.stuck_after_s = {} must be 0 (off) or a positive number of seconds",
                self.stuck_after_s
            ));
        }
        if let Some(a) = self.preferred_source_address
            && a > 253
        {
            return Err(format!(
                "{table}.preferred_source_address = {a}: a J1939 source address is 0..=253 (254 null, 255 global)"
            ));
        }
        Ok(())
    }
}

impl InputSpec {
    /// Its plausibility keys.
    pub fn health(&self) -> SignalHealthSpec {
        SignalHealthSpec {
            plausible: self.plausible,
            stuck_after_s: self.stuck_after_s,
            preferred_source_address: self.preferred_source_address,
        }
    }

    pub fn scalar_spec(&self) -> ScalarSpec {
        self.health()
            .scalar_spec(self.min, self.max, self.max_step_per_s, self.tau_s, self.stale_after_s)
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
