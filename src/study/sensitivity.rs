//! One-at-a-time sensitivity of the annual mean power (paper Fig. 9): each
//! parameter of `config/bus.toml` (or group of keys moved together) is
//! multiplied by 1 + step and 1 − step, the bus model is rebuilt from the
//! changed configuration (`BusModel::new`), and every scenario is solved
//! again on HP-AC without radiant heaters at the headline PMV window.
//!
//! Reported per parameter and direction: the relative change of the
//! Sec. 4.3 annual mean power, and the 5th and 95th percentiles of the
//! per-scenario relative changes over the scenarios whose base state is
//! not passive (elsewhere the base power is 0 and a relative change is not
//! defined).

use std::path::Path;

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;

use super::aggregate::{annual_mean, percentile_sorted};
use super::config::{SCENARIO_KEYS, SensitivityParameter};
use super::scenarios::StudyScenario;
use crate::physics::config::{BusConfig, ConfigError, Heating};
use crate::physics::model::{BusModel, Scenario};
use crate::solver::{Mode, PmvWindow, RadiantChoice, ScenarioSolver};

/// Bus-file keys that may be absent (optional multipliers, 1 when absent).
pub const OPTIONAL_MULTIPLIERS: [&str; 1] = ["comfort.clo_scale"];

/// One row of Fig. 9.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SensitivityRow {
    pub parameter: String,
    pub keys: Vec<String>,
    pub design: bool,
    /// Relative change of the annual mean power (%) for +step and −step.
    pub up_pct: f64,
    pub down_pct: f64,
    /// 5th and 95th percentiles of the per-scenario relative changes (%).
    pub up_p5_pct: f64,
    pub up_p95_pct: f64,
    pub down_p5_pct: f64,
    pub down_p95_pct: f64,
}

impl SensitivityRow {
    /// The sort key: the larger of the two changes in magnitude.
    pub fn influence_pct(&self) -> f64 {
        self.up_pct.abs().max(self.down_pct.abs())
    }
}

/// The sensitivity study's result.
#[derive(Debug, Clone, Serialize)]
pub struct SensitivityResult {
    /// Sorted by influence, largest first.
    pub rows: Vec<SensitivityRow>,
    pub base_mean_power_w: f64,
    pub step_pct: f64,
    pub half_width: f64,
    pub solves: u64,
    pub failed_solves: u64,
    pub first_failure: Option<String>,
    pub max_abs_residual_w: f64,
}

fn lookup<'v>(root: &'v mut Value, key: &str) -> Option<&'v mut Value> {
    let mut v = root;
    for part in key.split('.') {
        v = v.as_object_mut()?.get_mut(part)?;
    }
    Some(v)
}

fn scale_value(v: &mut Value, factor: f64) -> bool {
    match v {
        Value::Number(n) if n.is_f64() => {
            *v = Value::from(n.as_f64().unwrap_or(f64::NAN) * factor);
            true
        }
        Value::Array(items) if !items.is_empty() => items.iter_mut().all(|x| scale_value(x, factor)),
        _ => false,
    }
}

/// `bus` with every `keys` entry multiplied by `factor`.
pub fn perturbed(bus: &BusConfig, keys: &[String], factor: f64) -> Result<BusConfig, String> {
    let mut v = serde_json::to_value(bus).map_err(|e| e.to_string())?;
    for key in keys {
        if SCENARIO_KEYS.contains(&key.as_str()) {
            continue;
        }
        if OPTIONAL_MULTIPLIERS.contains(&key.as_str()) {
            let (section, field) = key.split_once('.').expect("dotted key");
            let obj = v
                .get_mut(section)
                .and_then(Value::as_object_mut)
                .ok_or_else(|| format!("`{key}`: no [{section}] table in the bus file"))?;
            let old = obj.get(field).and_then(Value::as_f64).unwrap_or(1.0);
            obj.insert(field.to_string(), Value::from(old * factor));
            continue;
        }
        let leaf = lookup(&mut v, key).ok_or_else(|| format!("`{key}` is not a key of the bus file"))?;
        if !scale_value(leaf, factor) {
            return Err(format!(
                "`{key}` is not a real-valued parameter (or array of them) of the bus file"
            ));
        }
    }
    serde_json::from_value(v).map_err(|e| e.to_string())
}

/// Check that every sensitivity key names a real-valued bus parameter; the
/// error names the study file and the row.
pub fn check_keys(bus: &BusConfig, params: &[SensitivityParameter], study_path: &Path) -> Result<(), ConfigError> {
    for (i, p) in params.iter().enumerate() {
        if let Err(problem) = perturbed(bus, &p.keys, 1.0) {
            return Err(ConfigError::Invalid {
                path: study_path.to_owned(),
                key: format!("sensitivity.parameters[{}].keys", i + 1),
                value: format!("{:?}", p.keys),
                problem: format!("{problem}; use dotted keys of config/bus.toml, e.g. shell.k_body_w_per_m2k"),
            });
        }
    }
    Ok(())
}

fn scenario_with(sc: &Scenario, keys: &[String], factor: f64, capacity: usize) -> Scenario {
    let mut s = *sc;
    for key in keys {
        match key.as_str() {
            "scenario.door_open_frac" => s.door_open_frac = (s.door_open_frac * factor).min(1.0),
            "scenario.passengers" => s.passengers = (s.passengers * factor).min(capacity as f64),
            _ => {}
        }
    }
    s
}

/// HP-AC without panels for a bus configuration; the geometry of `base`
/// is reused where the configuration leaves it unchanged.
fn hp_ac_model(cfg: &BusConfig, base: Option<&BusModel>) -> Result<BusModel, String> {
    let mut c = cfg.clone();
    c.radiant_heaters.installed = false;
    c.hvac.heating = Heating::Hp;
    match base {
        Some(b) => b.with_config(c),
        None => BusModel::new(c),
    }
    .map_err(|e| e.to_string())
}

struct Run {
    p_tot_w: Vec<Option<f64>>,
    passive: Vec<bool>,
    failures: u64,
    first_failure: Option<String>,
    max_abs_residual_w: f64,
}

fn run_all(model: &BusModel, scenarios: &[StudyScenario], keys: &[String], factor: f64, window: PmvWindow) -> Run {
    let mut run = Run {
        p_tot_w: Vec::with_capacity(scenarios.len()),
        passive: Vec::with_capacity(scenarios.len()),
        failures: 0,
        first_failure: None,
        max_abs_residual_w: 0.0,
    };
    for s in scenarios {
        // The month's shading comes from the (perturbed) bus file.
        let mut sc = scenario_with(&s.scenario, keys, factor, model.capacity());
        sc.zeta_sh = model.zeta_sh(Some(s.month));
        let r = ScenarioSolver::new(model, &sc).and_then(|sv| sv.min_power(window, RadiantChoice::Off, true));
        match r {
            Ok(sol) => {
                let st = &sol.best;
                let resid = st.residuals_w.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                run.max_abs_residual_w = run.max_abs_residual_w.max(resid);
                run.p_tot_w.push(Some(st.p_tot_w));
                run.passive.push(st.mode == Mode::Passive);
            }
            Err(e) => {
                run.failures += 1;
                run.first_failure
                    .get_or_insert_with(|| format!("scenario {}: {e}", s.index));
                run.p_tot_w.push(None);
                run.passive.push(false);
            }
        }
    }
    run
}

/// Run the sensitivity study.
pub fn run(
    bus: &BusConfig,
    scenarios: &[StudyScenario],
    params: &[SensitivityParameter],
    step_pct: f64,
    half_width: f64,
    progress: &ProgressBar,
) -> Result<SensitivityResult, String> {
    let window = PmvWindow::new(-half_width, half_width).map_err(|e| e.to_string())?;
    let base_model = hp_ac_model(bus, None)?;
    let base = run_all(&base_model, scenarios, &[], 1.0, window);
    progress.inc(scenarios.len() as u64);
    let months: Vec<u32> = scenarios.iter().map(|s| s.month).collect();
    let annual = |p: &[Option<f64>]| annual_mean(months.iter().zip(p).filter_map(|(&m, v)| v.map(|v| (m, v))));
    let base_annual = annual(&base.p_tot_w);
    let step = step_pct / 100.0;
    let jobs: Vec<(usize, f64)> = (0..params.len())
        .flat_map(|i| [(i, 1.0 + step), (i, 1.0 - step)])
        .collect();
    let runs: Vec<Result<Run, String>> = jobs
        .par_iter()
        .map(|&(i, factor)| {
            let p = &params[i];
            let cfg = perturbed(bus, &p.keys, factor)?;
            cfg.validate(Path::new("config/bus.toml (perturbed)"))
                .map_err(|e| format!("{} × {factor}: {e}", p.name))?;
            let model = hp_ac_model(&cfg, Some(&base_model))?;
            let r = run_all(&model, scenarios, &p.keys, factor, window);
            progress.inc(scenarios.len() as u64);
            Ok(r)
        })
        .collect();
    let mut solves = scenarios.len() as u64;
    let mut failed = base.failures;
    let mut first_failure = base.first_failure.clone();
    let mut max_resid = base.max_abs_residual_w;
    let mut summaries = Vec::with_capacity(jobs.len());
    for r in runs {
        let r = r?;
        solves += scenarios.len() as u64;
        failed += r.failures;
        if first_failure.is_none() {
            first_failure = r.first_failure.clone();
        }
        max_resid = max_resid.max(r.max_abs_residual_w);
        let change = 100.0 * (annual(&r.p_tot_w) / base_annual - 1.0);
        let mut rel: Vec<f64> = base
            .p_tot_w
            .iter()
            .zip(&base.passive)
            .zip(&r.p_tot_w)
            .filter_map(|((b, &passive), p)| match (b, p) {
                (Some(b), Some(p)) if !passive && *b > 0.0 => Some(100.0 * (p / b - 1.0)),
                _ => None,
            })
            .collect();
        rel.sort_by(f64::total_cmp);
        summaries.push((change, percentile_sorted(&rel, 5.0), percentile_sorted(&rel, 95.0)));
    }
    let mut rows: Vec<SensitivityRow> = params
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (up, up5, up95) = summaries[2 * i];
            let (down, down5, down95) = summaries[2 * i + 1];
            SensitivityRow {
                parameter: p.name.clone(),
                keys: p.keys.clone(),
                design: p.design,
                up_pct: up,
                down_pct: down,
                up_p5_pct: up5,
                up_p95_pct: up95,
                down_p5_pct: down5,
                down_p95_pct: down95,
            }
        })
        .collect();
    rows.sort_by(|a, b| b.influence_pct().total_cmp(&a.influence_pct()));
    Ok(SensitivityResult {
        rows,
        base_mean_power_w: base_annual,
        step_pct,
        half_width,
        solves,
        failed_solves: failed,
        first_failure,
        max_abs_residual_w: max_resid,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn perturbs_scalars_arrays_and_the_clothing_multiplier() {
        let bus = BusConfig::bundled();
        let keys = |k: &[&str]| k.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let p = perturbed(
            &bus,
            &keys(&["shell.k_body_w_per_m2k", "shading.zeta_sh_by_month"]),
            1.01,
        )
        .unwrap();
        assert!((p.shell.k_body_w_per_m2k - 6.9 * 1.01).abs() < 1e-12);
        assert!((p.shading.zeta_sh_by_month[0] - 0.55 * 1.01).abs() < 1e-12);
        assert_eq!(p.shell.a_body_m2, bus.shell.a_body_m2);
        let c = perturbed(&bus, &keys(&["comfort.clo_scale"]), 0.99).unwrap();
        assert_eq!(c.comfort.clo_scale, Some(0.99));
        assert!(
            perturbed(&bus, &keys(&["shell.k_bdy"]), 1.01)
                .unwrap_err()
                .contains("shell.k_bdy")
        );
        assert!(perturbed(&bus, &keys(&["passengers.capacity"]), 1.01).is_err());
    }
}
