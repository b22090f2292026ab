//! The daemon's configuration of the bus's standard interfaces (issue
//! 12): `[output.cm1]` (the J1939 CM1 cab temperature command it writes),
//! `[passenger_count]` (what a passenger count counts, and how boardings
//! and exitings are integrated), `[feedback]` (the cabin's measured
//! temperature, humidity and CO2, and the outdoor humidity). Every key has a serde default equal to the
//! shipped value, so that a `daemon.toml` from before still loads. Part of
//! `config`, which re-exports these types.

use serde::Deserialize;

use crate::daemon::condition::ScalarSpec;
use crate::daemon::config::inputs::{SignalHealthSpec, Source};
use crate::daemon::event::InputId;

/// `[output.cm1]`: the standard J1939 CM1 command (PGN 57344) a stock HVAC
/// controller reads, sent through the CAN writer at its own period.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cm1Config {
    pub enabled: bool,
    /// The DBC message (CabInteriorTempCommand, RequestedPercentFanSpeed).
    pub message: String,
    pub period_ms: u64,
    /// The daemon's address as files before `[j1939]` gave it (None: see
    /// `j1939.address`, which must agree where both are set).
    #[serde(default)]
    pub source_address: Option<u8>,
    /// The HVAC controller's J1939 address.
    pub destination_address: u8,
}

impl Default for Cm1Config {
    /// The shipped values (off: see config/daemon.toml).
    fn default() -> Self {
        Cm1Config {
            enabled: false,
            message: "CM1".into(),
            period_ms: 1000,
            source_address: None,
            destination_address: 0x19,
        }
    }
}

/// How an automatic passenger counting system's per-door counters count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DoorCounts {
    /// Each sample: the passengers since the door's previous sample.
    Increments,
    /// Each sample: running totals since the counter started.
    Totals,
}

/// `[passenger_count]`: what a passenger count counts, and how boardings
/// and exitings are integrated between absolute counts
/// (`daemon::pipeline::passenger_count`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassengerCountConfig {
    /// CAN: the SPN 3043 signal of `inputs.passengers.message` ("" for a
    /// counter that sends the absolute count on board only).
    pub type_signal: String,
    /// Zenoh per-door in/out counters ("" for none).
    pub door_counts_key: String,
    pub door_counts: DoorCounts,
    /// Each boarding or exiting counted adds this to the drift bound.
    pub drift_per_movement: f64,
    /// A drift bound beyond this (passengers) makes the status degraded.
    pub max_drift: f64,
}

impl Default for PassengerCountConfig {
    /// The shipped values.
    fn default() -> Self {
        PassengerCountConfig {
            type_signal: "PassengerCountType".into(),
            door_counts_key: crate::wire::Template::DOOR_COUNTS.as_str().into(),
            door_counts: DoorCounts::Increments,
            drift_per_movement: 0.02,
            max_drift: 10.0,
        }
    }
}

/// One cabin feedback signal (`[feedback.*]`): measured, conditioned like
/// an input, reported; never given to the table.
///
/// The keys it shares with [`crate::daemon::config::InputSpec`] are written out
/// again, not `#[serde(flatten)]`ed from a common struct: serde's
/// `flatten` does not work with `deny_unknown_fields`, and a misspelt key
/// must stay an error naming it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackSpec {
    pub enabled: bool,
    pub source: Source,
    #[serde(default)]
    pub message: Option<String>,
    #[serde(default)]
    pub signal: Option<String>,
    #[serde(default)]
    pub key: Option<String>,
    pub stale_after_s: f64,
    #[serde(default)]
    pub min: Option<f64>,
    #[serde(default)]
    pub max: Option<f64>,
    #[serde(default)]
    pub max_step_per_s: Option<f64>,
    #[serde(default)]
    pub tau_s: Option<f64>,
    /// The plausibility keys (see [`SignalHealthSpec`]).
    #[serde(default)]
    pub plausible: Option<[f64; 2]>,
    #[serde(default)]
    pub stuck_after_s: f64,
    #[serde(default)]
    pub preferred_source_address: Option<u8>,
}

impl FeedbackSpec {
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

    fn can(message: &str, signal: &str, min: f64, max: f64, max_step_per_s: f64, tau_s: f64) -> FeedbackSpec {
        FeedbackSpec {
            enabled: true,
            source: Source::Can,
            message: Some(message.into()),
            signal: Some(signal.into()),
            key: None,
            stale_after_s: 10.0,
            min: Some(min),
            max: Some(max),
            max_step_per_s: Some(max_step_per_s),
            tau_s: Some(tau_s),
            plausible: None,
            stuck_after_s: 0.0,
            preferred_source_address: None,
        }
    }
}

/// `[feedback]`: the cabin's measured temperature and humidity, and when
/// the cabin counts as not reaching its target (`daemon::pipeline::cab_feedback`);
/// and the air sensors a table with the cabin air uses: the cabin's CO2
/// (the fresh-air command's correction) and the outdoor air's humidity
/// (the table's `rh_amb_pct`), both off unless configured (J1939 defines
/// neither signal).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedbackConfig {
    /// More than this off the target (K) …
    pub margin_k: f64,
    /// … for longer than this (s): a status reason.
    pub after_s: f64,
    pub cabin_temperature: FeedbackSpec,
    pub cabin_humidity: FeedbackSpec,
    #[serde(default = "FeedbackSpec::cabin_co2")]
    pub cabin_co2: FeedbackSpec,
    #[serde(default = "FeedbackSpec::ambient_humidity")]
    pub ambient_humidity: FeedbackSpec,
    /// The CO2 correction's integral gain (m³/h of outdoor air per ppm
    /// over the limit per second; `daemon::pipeline::fresh_air`).
    #[serde(default = "FeedbackConfig::default_co2_integral")]
    pub co2_integral_m3_h_per_ppm_s: f64,
    /// The setpoints' correction for the cabin's measured humidity
    /// (`daemon::pipeline::humidity`).
    #[serde(default)]
    pub humidity_correction: HumidityCorrectionConfig,
}

/// `[feedback.humidity_correction]`: the setpoints moved by what keeps the
/// PMV where the cabin's measured humidity is not the table's
/// (`table::humidity`); its reasons in config/daemon.toml.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumidityCorrectionConfig {
    pub enabled: bool,
    /// The shift is held within ± this (K).
    pub max_shift_k: f64,
    /// The shift is worked out again at most this often (s).
    pub period_s: f64,
}

impl Default for HumidityCorrectionConfig {
    /// The shipped values.
    fn default() -> Self {
        HumidityCorrectionConfig {
            enabled: true,
            max_shift_k: 1.5,
            period_s: 10.0,
        }
    }
}

impl Default for FeedbackConfig {
    /// The shipped values.
    fn default() -> Self {
        FeedbackConfig {
            margin_k: 2.0,
            after_s: 900.0,
            // (The shipped values, reasons in config/daemon.toml.)
            cabin_temperature: FeedbackSpec {
                plausible: Some([-40.0, 70.0]),
                stuck_after_s: 3600.0,
                ..FeedbackSpec::can("AMB", "CabInteriorTemp", -40.0, 70.0, 3.0, 30.0)
            },
            cabin_humidity: FeedbackSpec {
                plausible: Some([0.0, 100.0]),
                stuck_after_s: 7200.0,
                ..FeedbackSpec::can("AAI", "RelativeHumidity", 0.0, 100.0, 20.0, 0.0)
            },
            cabin_co2: FeedbackSpec::cabin_co2(),
            ambient_humidity: FeedbackSpec::ambient_humidity(),
            co2_integral_m3_h_per_ppm_s: FeedbackConfig::default_co2_integral(),
            humidity_correction: HumidityCorrectionConfig::default(),
        }
    }
}

impl FeedbackSpec {
    /// `[feedback.cabin_co2]` as shipped: off; CABIN_AIR's CabinCO2 of
    /// config/bus.dbc (reasons in config/daemon.toml).
    pub fn cabin_co2() -> FeedbackSpec {
        FeedbackSpec {
            enabled: false,
            plausible: Some([300.0, 10000.0]),
            stuck_after_s: 7200.0,
            ..FeedbackSpec::can("CABIN_AIR", "CabinCO2", 0.0, 10000.0, 200.0, 30.0)
        }
    }

    /// `[feedback.ambient_humidity]` as shipped: off; CABIN_AIR's
    /// AmbientRelativeHumidity of config/bus.dbc.
    pub fn ambient_humidity() -> FeedbackSpec {
        FeedbackSpec {
            enabled: false,
            plausible: Some([0.0, 100.0]),
            stuck_after_s: 14400.0,
            ..FeedbackSpec::can("CABIN_AIR", "AmbientRelativeHumidity", 0.0, 100.0, 5.0, 60.0)
        }
    }
}

impl FeedbackConfig {
    fn default_co2_integral() -> f64 {
        0.005
    }

    /// All four, by their `[feedback.*]` name, in the order of [`Self::INPUTS`].
    pub fn all(&self) -> [(&'static str, &FeedbackSpec); 4] {
        [
            ("cabin_temperature", &self.cabin_temperature),
            ("cabin_humidity", &self.cabin_humidity),
            ("cabin_co2", &self.cabin_co2),
            ("ambient_humidity", &self.ambient_humidity),
        ]
    }

    /// The readings each of [`Self::all`] gives.
    pub const INPUTS: [InputId; 4] = [
        InputId::CabTemperature,
        InputId::CabHumidity,
        InputId::CabCo2,
        InputId::AmbHumidity,
    ];
}

/// The checks of `[output.cm1]`, `[passenger_count]` and `[feedback]`
/// (an error message naming the key; the caller adds the file).
pub(crate) fn validate(c: &Cm1Config, p: &PassengerCountConfig, f: &FeedbackConfig) -> Result<(), String> {
    if c.period_ms == 0 {
        return Err("output.cm1.period_ms must be at least 1".into());
    }
    if c.enabled && c.message.is_empty() {
        return Err("output.cm1.message: name the DBC message of the CM1 command".into());
    }
    for (k, v) in [
        ("passenger_count.drift_per_movement", p.drift_per_movement),
        ("passenger_count.max_drift", p.max_drift),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Err(format!("{k} = {v} must be 0 or more"));
        }
    }
    if p.door_counts_key.contains("$*") || p.door_counts_key.ends_with("**") {
        return Err(format!(
            "passenger_count.door_counts_key = {:?}: the door number is the key's last chunk: end it with /* or a door",
            p.door_counts_key
        ));
    }
    for (k, v) in [
        ("feedback.margin_k", f.margin_k),
        ("feedback.after_s", f.after_s),
        ("feedback.co2_integral_m3_h_per_ppm_s", f.co2_integral_m3_h_per_ppm_s),
        (
            "feedback.humidity_correction.max_shift_k",
            f.humidity_correction.max_shift_k,
        ),
    ] {
        if !v.is_finite() || v < 0.0 {
            return Err(format!("{k} = {v} must be 0 or more"));
        }
    }
    let period_s = f.humidity_correction.period_s;
    if !(period_s.is_finite() && period_s > 0.0) {
        return Err(format!(
            "feedback.humidity_correction.period_s = {period_s} must be more than 0"
        ));
    }
    for (name, s) in f.all() {
        let key = |k: &str| format!("feedback.{name}.{k}");
        if !s.enabled {
            continue;
        }
        s.health().validate(&format!("feedback.{name}"))?;
        match s.source {
            Source::Can
                if s.message.as_deref().is_none_or(str::is_empty) || s.signal.as_deref().is_none_or(str::is_empty) =>
            {
                return Err(format!(
                    "{}: a CAN feedback needs `message` and `signal`",
                    key("source")
                ));
            }
            Source::Zenoh if s.key.as_deref().is_none_or(str::is_empty) => {
                return Err(format!("{}: a Zenoh feedback needs `key`", key("source")));
            }
            _ => {}
        }
        if !s.stale_after_s.is_finite() || s.stale_after_s <= 0.0 {
            return Err(format!(
                "{} = {} must be positive",
                key("stale_after_s"),
                s.stale_after_s
            ));
        }
        if let (Some(lo), Some(hi)) = (s.min, s.max)
            && (lo > hi || lo.is_nan() || hi.is_nan())
        {
            return Err(format!("{}: min {lo} > max {hi}", key("min")));
        }
        for (k, v) in [("max_step_per_s", s.max_step_per_s), ("tau_s", s.tau_s)] {
            if let Some(v) = v
                && (!v.is_finite() || v < 0.0)
            {
                return Err(format!("{} = {v} must be 0 or more", key(k)));
            }
        }
    }
    Ok(())
}

/// Adds to `check` the keys of these sections a reload cannot apply.
pub(crate) fn restart_only_changes(
    (pa, fa): (&PassengerCountConfig, &FeedbackConfig),
    (pb, fb): (&PassengerCountConfig, &FeedbackConfig),
    check: &mut impl FnMut(String, bool),
) {
    // The Zenoh subscriptions of the passenger counters and of the
    // cabin feedback; their CAN signals and everything else of these
    // sections (and all of [output.cm1]) a reload applies.
    check(
        "passenger_count.door_counts_key".into(),
        pa.door_counts_key != pb.door_counts_key,
    );
    check("passenger_count.door_counts".into(), pa.door_counts != pb.door_counts);
    for ((name, x), (_, y)) in fa.all().into_iter().zip(fb.all()) {
        check(format!("feedback.{name}.source"), x.source != y.source);
        let zenoh = x.source == Source::Zenoh && y.source == Source::Zenoh;
        check(format!("feedback.{name}.enabled"), zenoh && x.enabled != y.enabled);
        check(format!("feedback.{name}.key"), zenoh && x.key != y.key);
    }
}
