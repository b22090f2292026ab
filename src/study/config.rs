//! The study configuration file (`config/study.toml`): where and when the
//! bus runs, the passenger and door models, the comfort windows, the
//! radiant-heater sweep, the sensitivity parameters and the `--quick`
//! subset. Every assumption is in that file with its source.
//!
//! Parsing is strict like `config/bus.toml` (`deny_unknown_fields`, no
//! defaults); [`StudyConfig::validate`] checks ranges and names the key and
//! the file in its errors.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::physics::config::ConfigError;

/// The default study file, relative to the repository root.
pub const DEFAULT_STUDY_FILE: &str = "config/study.toml";

/// Summer-time rule of the local civil time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DstRule {
    /// EU: UTC offset + 1 h from 01:00 UTC on the last Sunday of March to
    /// 01:00 UTC on the last Sunday of October.
    Eu,
    /// US: + 1 h from 02:00 local on the second Sunday of March to 02:00
    /// local (summer time) on the first Sunday of November.
    Us,
    /// No summer time.
    None,
}

impl DstRule {
    pub fn as_str(self) -> &'static str {
        match self {
            DstRule::Eu => "EU",
            DstRule::Us => "US",
            DstRule::None => "no",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Location {
    pub weather_file: PathBuf,
    pub lat_deg: f64,
    pub lon_deg: f64,
    pub utc_offset_h: f64,
    pub dst: DstRule,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Operation {
    pub first_hour_local: u32,
    pub end_hour_local: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PassengerModel {
    pub seed: u64,
    pub tercile_low: f64,
    pub tercile_high: f64,
    pub weekday: Vec<f64>,
    pub saturday: Vec<f64>,
    pub sunday: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoorModel {
    pub stops_per_hour: f64,
    pub min_open_s_per_stop: f64,
    pub anchor_door_open_frac: f64,
    pub anchor_passengers: f64,
    pub max_door_open_frac: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ComfortWindows {
    pub half_widths: Vec<f64>,
    pub headline_half_width: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadiantSweep {
    pub edge_scales: Vec<f64>,
    pub t_rh_c: Vec<f64>,
}

/// One row of the sensitivity study: bus-file keys multiplied together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivityParameter {
    pub name: String,
    pub keys: Vec<String>,
    pub design: bool,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensitivity {
    pub step_pct: f64,
    pub parameters: Vec<SensitivityParameter>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quick {
    pub scenario_stride: usize,
    pub half_widths: Vec<f64>,
    pub edge_scales: Vec<f64>,
    pub t_rh_c: Vec<f64>,
}

/// The whole study file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyConfig {
    pub location: Location,
    pub operation: Operation,
    pub passengers: PassengerModel,
    pub doors: DoorModel,
    pub comfort: ComfortWindows,
    pub radiant_sweep: RadiantSweep,
    pub sensitivity: Sensitivity,
    pub quick: Quick,
}

/// Keys that `scenario.*` sensitivity rows may name.
pub const SCENARIO_KEYS: [&str; 2] = ["scenario.door_open_frac", "scenario.passengers"];

impl StudyConfig {
    /// Read, parse and validate a study file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(
            &crate::physics::config::read_file(path, "pass an existing file with --study")?,
            path,
        )
    }

    /// Parse and validate study-file text; `path` is only used in messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let cfg: StudyConfig = crate::physics::config::parse_toml(text, path)?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The bundled study file (`config/study.toml`, compiled in).
    pub fn bundled() -> Self {
        Self::from_toml_str(include_str!("../../config/study.toml"), Path::new(DEFAULT_STUDY_FILE))
            .expect("the bundled config/study.toml is valid (checked by tests)")
    }

    /// Range checks; the error names the first offending key. Sensitivity
    /// keys are checked against the bus file by
    /// [`crate::study::sensitivity::check_keys`].
    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let c = Checker { path };
        self.check_location(&c)?;
        self.check_operation(&c)?;
        self.check_passengers(&c)?;
        self.check_doors(&c)?;
        self.check_comfort_windows(&c)?;
        self.check_radiant_sweeps(&c)?;
        self.check_sensitivity(&c)?;
        self.check_quick(&c)
    }

    /// `[location]`: latitude, longitude and UTC offset in range.
    fn check_location(&self, c: &Checker) -> Result<(), ConfigError> {
        let l = &self.location;
        c.num("location.lat_deg", l.lat_deg, -90.0, 90.0, "must lie in −90…90°")?;
        c.num(
            "location.lon_deg",
            l.lon_deg,
            -180.0,
            180.0,
            "must lie in −180…180° (east positive)",
        )?;
        c.num(
            "location.utc_offset_h",
            l.utc_offset_h,
            -12.0,
            14.0,
            "must be a UTC offset in hours, −12…14",
        )
    }

    /// `[operation]`: the service hours are a non-empty part of the day.
    fn check_operation(&self, c: &Checker) -> Result<(), ConfigError> {
        let o = &self.operation;
        if o.first_hour_local >= o.end_hour_local || o.end_hour_local > 24 {
            return Err(c.bad(
                "operation.end_hour_local",
                o.end_hour_local.to_string(),
                "service hours need 0 ≤ first_hour_local < end_hour_local ≤ 24",
            ));
        }
        Ok(())
    }

    /// `[passengers]`: the terciles in order, and each day's profile 24
    /// values ≥ 0, above 0 in the service hours.
    fn check_passengers(&self, c: &Checker) -> Result<(), ConfigError> {
        let (o, p) = (&self.operation, &self.passengers);
        c.num(
            "passengers.tercile_low",
            p.tercile_low,
            1e-9,
            f64::MAX,
            "must be a positive number of passengers",
        )?;
        if !(p.tercile_high.is_finite() && p.tercile_high > p.tercile_low) {
            return Err(c.bad(
                "passengers.tercile_high",
                p.tercile_high.to_string(),
                "must be finite and larger than tercile_low",
            ));
        }
        for (name, profile) in [
            ("passengers.weekday", &p.weekday),
            ("passengers.saturday", &p.saturday),
            ("passengers.sunday", &p.sunday),
        ] {
            if profile.len() != 24 {
                return Err(c.bad(
                    name,
                    format!("{} values", profile.len()),
                    "needs 24 values, one per local hour 0…23",
                ));
            }
            for (h, &v) in profile.iter().enumerate() {
                let key = format!("{name}[{h}]");
                let in_service = (o.first_hour_local..o.end_hour_local).contains(&(h as u32));
                if !v.is_finite() || v < 0.0 {
                    return Err(c.bad(&key, v.to_string(), "must be a finite number ≥ 0"));
                }
                if in_service && v <= 0.0 {
                    return Err(c.bad(
                        &key,
                        v.to_string(),
                        "is a service hour and needs a relative occupancy > 0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// `[doors]`: stops, opening times and fractions in range, the anchor
    /// fraction between the empty bus's and the maximum.
    fn check_doors(&self, c: &Checker) -> Result<(), ConfigError> {
        let d = &self.doors;
        c.num(
            "doors.stops_per_hour",
            d.stops_per_hour,
            0.0,
            3600.0,
            "must lie in 0…3600",
        )?;
        c.num(
            "doors.min_open_s_per_stop",
            d.min_open_s_per_stop,
            0.0,
            3600.0,
            "must be a time in s, ≥ 0",
        )?;
        c.num(
            "doors.anchor_passengers",
            d.anchor_passengers,
            1e-9,
            f64::MAX,
            "must be a positive number of passengers",
        )?;
        c.num(
            "doors.max_door_open_frac",
            d.max_door_open_frac,
            0.0,
            1.0,
            "is a fraction and must lie in [0, 1]",
        )?;
        let zeta0 = d.stops_per_hour * d.min_open_s_per_stop / 3600.0;
        if !(d.anchor_door_open_frac.is_finite()
            && d.anchor_door_open_frac >= zeta0
            && d.anchor_door_open_frac <= d.max_door_open_frac)
        {
            return Err(c.bad(
                "doors.anchor_door_open_frac",
                d.anchor_door_open_frac.to_string(),
                &format!(
                    "must lie between the empty-bus fraction stops_per_hour·min_open_s_per_stop/3600 = {zeta0:.4} \
                     and max_door_open_frac"
                ),
            ));
        }
        Ok(())
    }

    /// `[comfort]` and `[quick]` PMV windows: the half-widths in range, and
    /// the headline half-width one of each list.
    fn check_comfort_windows(&self, c: &Checker) -> Result<(), ConfigError> {
        c.half_widths("comfort.half_widths", &self.comfort.half_widths)?;
        c.half_widths("quick.half_widths", &self.quick.half_widths)?;
        c.num(
            "comfort.headline_half_width",
            self.comfort.headline_half_width,
            0.0,
            3.0,
            "is a PMV half-width and must lie in 0…3",
        )?;
        for (key, list) in [
            ("comfort.half_widths", &self.comfort.half_widths),
            ("quick.half_widths", &self.quick.half_widths),
        ] {
            if !list.contains(&self.comfort.headline_half_width) {
                return Err(c.bad(
                    key,
                    format!("{list:?}"),
                    &format!(
                        "must contain comfort.headline_half_width = {}",
                        self.comfort.headline_half_width
                    ),
                ));
            }
        }
        Ok(())
    }

    /// `[radiant_sweep]` and `[quick]` panel sweeps: positive edge scales,
    /// panel temperatures in range.
    fn check_radiant_sweeps(&self, c: &Checker) -> Result<(), ConfigError> {
        for (key, scales, temps) in [
            (
                "radiant_sweep",
                &self.radiant_sweep.edge_scales,
                &self.radiant_sweep.t_rh_c,
            ),
            ("quick", &self.quick.edge_scales, &self.quick.t_rh_c),
        ] {
            for (i, &s) in scales.iter().enumerate() {
                c.num(
                    &format!("{key}.edge_scales[{}]", i + 1),
                    s,
                    1e-9,
                    100.0,
                    "must be a positive edge scale",
                )?;
            }
            for (i, &t) in temps.iter().enumerate() {
                c.num(
                    &format!("{key}.t_rh_c[{}]", i + 1),
                    t,
                    0.0,
                    400.0,
                    "must be a panel temperature in °C, 0…400",
                )?;
            }
        }
        Ok(())
    }

    /// `[sensitivity]`: the step in range, and every parameter with at
    /// least one key.
    fn check_sensitivity(&self, c: &Checker) -> Result<(), ConfigError> {
        let s = &self.sensitivity;
        c.num(
            "sensitivity.step_pct",
            s.step_pct,
            1e-9,
            50.0,
            "must be a step in percent, > 0 and ≤ 50",
        )?;
        for (i, p) in s.parameters.iter().enumerate() {
            if p.keys.is_empty() {
                return Err(c.bad(
                    &format!("sensitivity.parameters[{}].keys", i + 1),
                    "[]".into(),
                    "needs at least one key",
                ));
            }
        }
        Ok(())
    }

    /// `[quick]`: a scenario stride of at least 1.
    fn check_quick(&self, c: &Checker) -> Result<(), ConfigError> {
        if self.quick.scenario_stride == 0 {
            return Err(c.bad("quick.scenario_stride", "0".into(), "must be at least 1"));
        }
        Ok(())
    }
}

/// The errors of [`StudyConfig::validate`], naming the file at `path`.
struct Checker<'a> {
    path: &'a Path,
}

impl Checker<'_> {
    /// `key` holds `value`, which `problem`.
    fn bad(&self, key: &str, value: String, problem: &str) -> ConfigError {
        ConfigError::Invalid {
            path: self.path.to_owned(),
            key: key.to_string(),
            value,
            problem: problem.to_string(),
        }
    }

    /// `v` must be finite and in `lo..=hi`.
    fn num(&self, key: &str, v: f64, lo: f64, hi: f64, problem: &str) -> Result<(), ConfigError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(())
        } else {
            Err(self.bad(key, v.to_string(), problem))
        }
    }

    /// A list of PMV half-widths: at least one, each in 0…3.
    fn half_widths(&self, key: &str, v: &[f64]) -> Result<(), ConfigError> {
        if v.is_empty() {
            return Err(self.bad(key, "[]".into(), "needs at least one PMV half-width"));
        }
        for (i, &w) in v.iter().enumerate() {
            self.num(
                &format!("{key}[{}]", i + 1),
                w,
                0.0,
                3.0,
                "is a PMV half-width and must lie in 0…3",
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::Edit;

    const BUNDLED: &str = include_str!("../../config/study.toml");

    fn load(text: &str) -> Result<StudyConfig, ConfigError> {
        StudyConfig::from_toml_str(text, Path::new("test/study.toml"))
    }

    #[test]
    fn bundled_file_loads() {
        let c = load(BUNDLED).unwrap();
        assert_eq!(c.passengers.tercile_low, 9.0);
        assert!(c.comfort.half_widths.len() >= 20);
        assert_eq!(c.radiant_sweep.t_rh_c.iter().cloned().fold(0.0, f64::max), 90.0);
    }

    #[test]
    fn unknown_and_missing_keys_are_named() {
        let e = load(&BUNDLED.edit("seed = 2023", "seed = 2023\nsede = 1"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("sede") && e.contains("test/study.toml"), "{e}");
        let e = load(&BUNDLED.edit("stops_per_hour = 37.5", ""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("stops_per_hour") && e.contains("test/study.toml"), "{e}");
    }

    #[test]
    fn bad_values_are_named() {
        let e = load(&BUNDLED.edit("tercile_high = 19.0", "tercile_high = 5.0"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("passengers.tercile_high"), "{e}");
        let e = load(&BUNDLED.edit(
            "weekday = [0.0, 0.0, 0.0, 0.0, 0.0, 0.66",
            "weekday = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("passengers.weekday[5]"), "{e}");
        let e = load(&BUNDLED.edit("dst = \"eu\"", "dst = \"cet\""))
            .unwrap_err()
            .to_string();
        assert!(e.contains("dst") || e.contains("cet"), "{e}");
    }
}
