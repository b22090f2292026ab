//! The status quo the optimal setpoints are measured against (paper Sec. 6:
//! "the reference temperature ... currently is still determined on a
//! heuristic basis"): setpoint curves of the ambient temperature alone, read
//! from `config/baselines.toml`, and the controller that follows them.
//!
//! A curve gives a heating and a cooling setpoint per ambient temperature,
//! `[t_amb_c, heating_setpoint_c, cooling_setpoint_c]` rows, linear between
//! rows and held beyond the first and the last: the format and the
//! semantics of the daemon's `[fallback] curve`, so one curve can be pasted
//! into either file. The gap between the two setpoints is the dead band.
//!
//! The [baseline controller](hold) holds the cabin air at its setpoint: it
//! heats to the heating setpoint when the passive cabin (Q_hvac = 0) would
//! be colder, cools to the cooling setpoint when it would be warmer, and is
//! idle in between. Its state is the balance of eq. (16) at that fixed
//! T_cab, from the same solver as the optimal states
//! ([`ScenarioSolver::at_t_cab`]), so power and PMV/PPD compare hour by hour.
//!
//! Loading is strict like the other config files: unknown or missing keys
//! and values out of range are errors naming the file and the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::physics::config::ConfigError;
use crate::solver::{ScenarioSolver, SolveError, State};

/// The default baselines file, relative to the working directory.
pub const DEFAULT_BASELINES_FILE: &str = "config/baselines.toml";

/// Setpoints the validation accepts (°C): anything a cabin controller could
/// be set to, with room for the "offset below ambient" rules.
const SETPOINT_RANGE_C: (f64, f64) = (0.0, 60.0);
/// Ambient temperatures a curve row may name (°C).
const AMBIENT_RANGE_C: (f64, f64) = (-60.0, 60.0);

/// A heating/cooling setpoint curve of the ambient temperature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SetpointCurve {
    /// `[t_amb_c, heating_setpoint_c, cooling_setpoint_c]`, strictly
    /// increasing in t_amb_c.
    pub rows: Vec<[f64; 3]>,
}

impl SetpointCurve {
    /// (heating, cooling) setpoints (°C) at an ambient temperature, linear
    /// between rows and held beyond them (as the daemon's fallback curve).
    pub fn setpoints_c(&self, t_amb_c: f64) -> (f64, f64) {
        let c = &self.rows;
        let i = c.partition_point(|r| r[0] <= t_amb_c);
        if i == 0 {
            return (c[0][1], c[0][2]);
        }
        if i == c.len() {
            return (c[i - 1][1], c[i - 1][2]);
        }
        let (a, b) = (c[i - 1], c[i]);
        let f = (t_amb_c - a[0]) / (b[0] - a[0]);
        (a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]))
    }

    /// Check the rows; `key` names the curve in messages.
    pub fn validate(&self, path: &Path, key: &str) -> Result<(), ConfigError> {
        let bad = |k: String, value: String, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key: k,
            value,
            problem: problem.to_string(),
        };
        if self.rows.is_empty() {
            return Err(bad(
                key.into(),
                "[]".into(),
                "needs at least one [t_amb_c, heating_c, cooling_c] row",
            ));
        }
        for (i, r) in self.rows.iter().enumerate() {
            let k = format!("{key}[{}]", i + 1);
            let row = format!("{r:?}");
            if !r.iter().all(|v| v.is_finite()) {
                return Err(bad(k, row, "values must be finite numbers"));
            }
            if r[0] < AMBIENT_RANGE_C.0 || r[0] > AMBIENT_RANGE_C.1 {
                return Err(bad(k, row, "t_amb_c must lie in −60…60 °C"));
            }
            for v in [r[1], r[2]] {
                if v < SETPOINT_RANGE_C.0 || v > SETPOINT_RANGE_C.1 {
                    return Err(bad(k, row, "setpoints must lie in 0…60 °C"));
                }
            }
            if r[1] > r[2] {
                return Err(bad(
                    k,
                    row,
                    "the heating setpoint must not exceed the cooling setpoint (the dead band is cooling − heating ≥ 0)",
                ));
            }
            if i > 0 && r[0] <= self.rows[i - 1][0] {
                return Err(bad(k, row, "rows need strictly increasing t_amb_c"));
            }
        }
        Ok(())
    }
}

/// Whether a baseline runs the radiant ceiling panels (on concepts that
/// have them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RadiantUse {
    /// Never (the panels of a +RH concept stay cold).
    Off,
    /// At their target temperature whenever the controller heats, the
    /// HVAC making up the rest; off in an hour where the panels alone would
    /// warm the cabin air above the heating setpoint.
    WhenHeating,
}

/// One baseline of the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Baseline {
    pub name: String,
    /// Where the curve comes from, and how reliable that is.
    pub source: String,
    pub radiant_panels: RadiantUse,
    pub curve: SetpointCurve,
}

/// What the study compares the curves and the optimal setpoints with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Comparison {
    /// The setpoint table (`lookup/*.table`) evaluated hour by hour.
    pub table: PathBuf,
    /// Its comfort window (by name) for the table, the derived curve and
    /// the exact optimum side by side.
    pub window: String,
}

/// The whole baselines file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselinesConfig {
    pub comparison: Comparison,
    #[serde(rename = "baseline")]
    pub baselines: Vec<Baseline>,
}

impl BaselinesConfig {
    /// Read, parse and validate a baselines file given with `--baselines`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        Self::load_named_by(path, "pass an existing file with --baselines, or --no-baselines")
    }

    /// [`Self::load`] for a path that came from elsewhere, which `hint`
    /// names (e.g. a key of the daemon config).
    pub fn load_named_by(path: impl AsRef<Path>, hint: &'static str) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        Self::from_toml_str(&crate::physics::config::read_file(path, hint)?, path)
    }

    /// Parse and validate baselines-file text; `path` is only used in
    /// messages.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let cfg: BaselinesConfig = crate::physics::config::parse_toml(text, path)?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    /// The bundled file (`config/baselines.toml`, compiled in).
    pub fn bundled() -> Self {
        Self::from_toml_str(
            include_str!("../config/baselines.toml"),
            Path::new(DEFAULT_BASELINES_FILE),
        )
        .expect("the bundled config/baselines.toml is valid (checked by tests)")
    }

    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |key: String, value: String, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key,
            value,
            problem: problem.to_string(),
        };
        if self.comparison.window.trim().is_empty() {
            return Err(bad(
                "comparison.window".into(),
                "\"\"".into(),
                "names a window of the table (see `hvac-setpoint table inspect`)",
            ));
        }
        if self.baselines.is_empty() {
            return Err(bad("baseline".into(), "[]".into(), "needs at least one [[baseline]]"));
        }
        for (i, b) in self.baselines.iter().enumerate() {
            let key = |k: &str| format!("baseline[{}].{k}", i + 1);
            if b.name.trim().is_empty() {
                return Err(bad(key("name"), "\"\"".into(), "must not be empty"));
            }
            if self.baselines[..i].iter().any(|o| o.name == b.name) {
                return Err(bad(key("name"), format!("{:?}", b.name), "is used by another baseline"));
            }
            if b.source.trim().is_empty() {
                return Err(bad(
                    key("source"),
                    "\"\"".into(),
                    "must say where the curve comes from (or that it is an assumption)",
                ));
            }
            b.curve.validate(path, &key("curve"))?;
        }
        Ok(())
    }
}

/// The baseline controller in one scenario: the cabin held at the curve's
/// heating setpoint when the passive cabin would be colder, at its cooling
/// setpoint when it would be warmer, passive in between. With
/// `panels = true` (a [`RadiantUse::WhenHeating`] baseline on a bus with
/// panels) the panels run while heating, unless they alone would overheat
/// the cabin air.
pub fn hold(
    solver: &ScenarioSolver,
    heating_setpoint_c: f64,
    cooling_setpoint_c: f64,
    panels: bool,
) -> Result<State, SolveError> {
    let passive = solver.passive(false)?;
    if passive.t_cab_c < heating_setpoint_c {
        let off = solver.at_t_cab(heating_setpoint_c, false)?;
        if panels {
            let on = solver.at_t_cab(heating_setpoint_c, true)?;
            if on.q_hvac_w >= 0.0 {
                return Ok(on);
            }
        }
        Ok(off)
    } else if passive.t_cab_c > cooling_setpoint_c {
        solver.at_t_cab(cooling_setpoint_c, false)
    } else {
        Ok(passive)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BUNDLED: &str = include_str!("../config/baselines.toml");

    fn load(text: &str) -> Result<BaselinesConfig, ConfigError> {
        BaselinesConfig::from_toml_str(text, Path::new("test/baselines.toml"))
    }

    #[test]
    fn bundled_file_loads_with_a_source_for_each_baseline() {
        let c = load(BUNDLED).unwrap();
        assert!(c.baselines.len() >= 5);
        for b in &c.baselines {
            assert!(b.source.len() > 20, "{}: {}", b.name, b.source);
        }
    }

    #[test]
    fn curve_is_linear_between_rows_and_held_beyond() {
        let c = SetpointCurve {
            rows: vec![[0.0, 18.0, 26.0], [10.0, 20.0, 26.0], [30.0, 22.0, 28.0]],
        };
        assert_eq!(c.setpoints_c(-40.0), (18.0, 26.0));
        assert_eq!(c.setpoints_c(5.0), (19.0, 26.0));
        assert_eq!(c.setpoints_c(20.0), (21.0, 27.0));
        assert_eq!(c.setpoints_c(45.0), (22.0, 28.0));
        assert_eq!(c.setpoints_c(10.0), (20.0, 26.0));
    }

    #[test]
    fn bad_files_name_the_key_and_file() {
        let cases = [
            (
                BUNDLED.replacen("radiant_panels = \"off\"", "radiant_panels = \"sometimes\"", 1),
                "sometimes",
            ),
            (
                BUNDLED.replacen("radiant_panels = \"off\"", "radiant_panels = \"off\"\nextra = 1", 1),
                "extra",
            ),
            (BUNDLED.replacen("window = \"B\"", "", 1), "window"),
        ];
        for (text, word) in cases {
            let e = load(&text).unwrap_err().to_string();
            assert!(e.contains(word) && e.contains("test/baselines.toml"), "{e}");
        }
        let user = "[comparison]\ntable = \"t\"\nwindow = \"B\"\n\
                    [[baseline]]\nname = \"mine\"\nsource = \"our depot's controller settings\"\n\
                    radiant_panels = \"off\"\n";
        for (curve, key, word) in [
            ("[]", "baseline[1].curve", "at least one"),
            ("[[0.0, 23.0, 22.0]]", "baseline[1].curve[1]", "dead band"),
            (
                "[[5.0, 20.0, 24.0], [5.0, 21.0, 25.0]]",
                "baseline[1].curve[2]",
                "increasing",
            ),
            ("[[5.0, 20.0, 90.0]]", "baseline[1].curve[1]", "0…60"),
        ] {
            let e = load(&format!("{user}curve = {curve}\n")).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(word), "{curve}: {e}");
        }
        let ok = load(&format!("{user}curve = [[-10.0, 19.0, 25.0], [30.0, 21.0, 26.0]]\n")).unwrap();
        assert_eq!(ok.baselines[0].curve.setpoints_c(10.0), (20.0, 25.5));
        let e = load(&format!(
            "{user}curve = [[0.0, 20.0, 24.0]]\n[[baseline]]\nname = \"mine\"\nsource = \"again, same name\"\n\
             radiant_panels = \"off\"\ncurve = [[0.0, 20.0, 24.0]]\n"
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("baseline[2].name"), "{e}");
    }
}
