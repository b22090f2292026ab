//! The cabin-air study (issue 24, part 5): for every climate of
//! `config/climates.toml` (or every `--weather` file), the paper's dry
//! cabin against the humid, ventilated one, hour by hour over the year's
//! service hours, at PMV ±0.5 (EN ISO 7730 category B) with the bus file's
//! heating, its radiant panels where they pay, and its capacity limits:
//! - `dry`: the paper's model (PMV at the fixed `comfort.phi_cab_pct`, the
//!   doors the only air exchange);
//! - `fixed`: the cabin's water and CO2 balances at the weather hour's own
//!   humidity, with `fresh_air_m3_h_per_passenger` of outdoor air for
//!   every passenger (today's buses);
//! - `demand`: the same, the flow chosen with the setpoints at every hour
//!   ([`crate::solver::fresh_air`]): the least power that keeps CO2 within
//!   `co2_limit_ppm`, more air where it cools for free.
//!
//! Reported per climate and variant ([`VariantYear`]): the annual energy
//! as Sec. 4.3 averages it (monthly means, then the mean of the months,
//! times the year's service hours), its heating, cooling and latent parts,
//! the hours the bus cannot hold the window (a capacity limit), the
//! cabin's humidity (mean, hours below 20 % and above 70 % RH) and CO2
//! (mean, hours above the limit), and the mean fresh air. [`report`]
//! writes the tables, the summary and the figure.
//!
//! And the savings against today's controllers, recomputed: every
//! baseline curve of the baselines file ([`crate::baseline`]) held hour by
//! hour ([`crate::baseline::hold`]) on the dry bus and on the ventilated
//! one with the fixed fresh-air rate, as today's buses run ([`BaselinePair`]);
//! the optimum's saving is then `dry` against the dry baseline (the
//! paper's comparison) and `demand` against the fixed-air baseline.

pub mod report;

use std::path::Path;
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use super::StudyError;
use super::climates::climates_to_run;
use super::climates::config::ClimatesConfig;
use super::config::StudyConfig;
use super::scenarios::StudyScenario;
use crate::baseline::{self, Baseline, RadiantUse};
use crate::physics::cabin_air_config::{AirOverride, FreshAir, Humidity};
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::{self, Mode, PmvWindow, SolveOptions};

/// The cabin-air variants, in the order of every table.
pub const VARIANTS: [&str; 3] = ["dry", "fixed", "demand"];

/// Cabin humidity below this is dry air (%), and above [`RH_HUMID_PCT`]
/// humid: the design range of EN 16798-1:2019 Annex B, Table B.6, for
/// category III (20 … 70 %) [EN16798-1]. Counted in the report only; no
/// decision of the solvers depends on them.
pub const RH_DRY_PCT: f64 = 20.0;
pub const RH_HUMID_PCT: f64 = 70.0;

/// One variant's year in one climate.
#[derive(Debug, Clone, Default, Serialize)]
pub struct VariantYear {
    pub variant: String,
    /// Hours solved, and of them those the bus could not hold the window
    /// in (a capacity limit or a failed solve; counted, not priced).
    pub hours: u64,
    pub unmet_h: u64,
    /// Sec. 4.3 energy over the year's service hours (kWh per bus).
    pub energy_kwh: f64,
    pub heating_kwh: f64,
    pub cooling_kwh: f64,
    /// The coil's latent heat over the year (kWh of heat, not electric).
    pub latent_heat_kwh: f64,
    /// Per month (1–12 at 0–11): mean total electric power (W).
    pub monthly_mean_w: Vec<Option<f64>>,
    pub mean_ppd_pct: f64,
    pub mean_rh_cab_pct: f64,
    pub rh_below_20_h: u64,
    pub rh_above_70_h: u64,
    /// Mean CO2 (ppm) and hours above the limit; CO2 is `None` where no
    /// outdoor air enters at all (a doors-closed hour of the dry cabin).
    pub mean_co2_ppm: f64,
    pub co2_above_limit_h: u64,
    pub mean_fresh_air_m3_h: f64,
    /// Hours whose weather row gives no humidity (the bus file's
    /// `rh_amb_pct` taken instead).
    pub rh_defaulted_h: u64,
}

/// One baseline curve's year on the dry bus and on the ventilated one
/// with the fixed fresh-air rate.
#[derive(Debug, Clone, Serialize)]
pub struct BaselinePair {
    pub name: String,
    pub dry: VariantYear,
    pub fixed: VariantYear,
}

/// One climate's variants.
#[derive(Debug, Clone, Serialize)]
pub struct ClimateCabinAir {
    pub id: String,
    pub name: String,
    pub class: String,
    /// The year's service hours (the `--quick` subset scales to them).
    pub service_hours: u64,
    pub variants: Vec<VariantYear>,
    /// The baselines' years (empty without a baselines file).
    pub baselines: Vec<BaselinePair>,
    pub runtime_s: f64,
}

/// Everything the study computed.
#[derive(Debug, Clone, Serialize)]
pub struct CabinAirStudy {
    pub quick: bool,
    pub window: PmvWindow,
    pub co2_limit_ppm: f64,
    pub climates: Vec<ClimateCabinAir>,
    pub runtime_s: f64,
}

/// One hour as a variant solved it.
#[derive(Debug, Clone, Copy)]
struct HourOutcome {
    p_tot_w: f64,
    mode: Mode,
    q_latent_w: f64,
    ppd_pct: f64,
    rh_cab_pct: f64,
    co2_ppm: Option<f64>,
    fresh_air_m3_h: f64,
}

/// The three buses of the study from the bus file: its section's numbers,
/// its humidity and fresh-air modes set per variant.
fn variant_models(bus: &BusConfig, bus_file: &Path) -> Result<Vec<BusModel>, StudyError> {
    let Some(section) = bus.cabin_air.clone() else {
        return Err(StudyError::Model {
            path: bus_file.to_owned(),
            message: "study --cabin-air needs a [cabin_air] section; copy it from the built-in bus file \
                      (`hvac-setpoint defaults write`)"
                .into(),
        });
    };
    VARIANTS
        .iter()
        .map(|v| {
            let mut cfg = bus.clone();
            let (humidity, fresh_air) = match *v {
                "dry" => (Humidity::Fixed, FreshAir::None),
                "fixed" => (Humidity::Balance, FreshAir::Fixed),
                _ => (Humidity::Balance, FreshAir::Demand),
            };
            cfg.cabin_air = Some(section.with_modes(humidity, fresh_air));
            BusModel::new(cfg).map_err(|e| StudyError::Model {
                path: bus_file.to_owned(),
                message: e.to_string(),
            })
        })
        .collect()
}

fn hour(model: &BusModel, s: &StudyScenario, window: PmvWindow) -> Option<HourOutcome> {
    let air = AirOverride::weather(s.rh_amb_pct, s.p_amb_pa);
    let sol = solver::solve_with_air(model, &s.scenario, window, SolveOptions::default(), air).ok()?;
    let st = sol.best;
    let r = solver::cabin_air_with(model, &s.scenario, &st, &air)?;
    Some(HourOutcome {
        p_tot_w: st.p_tot_w,
        mode: st.mode,
        q_latent_w: r.q_latent_w,
        ppd_pct: st.ppd,
        rh_cab_pct: r.rh_cab_pct,
        co2_ppm: r.co2_ppm,
        fresh_air_m3_h: r.fresh_air_m3_h,
    })
}

/// One hour under a baseline curve: the cabin held at its setpoints
/// ([`baseline::hold`]), its panels while heating where the baseline uses
/// them and the bus has them; the cabin air at that state.
fn baseline_hour(model: &BusModel, s: &StudyScenario, b: &Baseline) -> Option<HourOutcome> {
    let air = AirOverride::weather(s.rh_amb_pct, s.p_amb_pa);
    let sv = solver::ScenarioSolver::with_air(model, &s.scenario, air).ok()?;
    let (heat_c, cool_c) = b.curve.setpoints_c(s.scenario.t_amb_c);
    let panels = b.radiant_panels == RadiantUse::WhenHeating && model.has_radiant_heaters();
    let st = baseline::hold(&sv, heat_c, cool_c, panels).ok()?;
    let r = solver::cabin_air_with(model, &s.scenario, &st, &air)?;
    Some(HourOutcome {
        p_tot_w: st.p_tot_w,
        mode: st.mode,
        q_latent_w: r.q_latent_w,
        ppd_pct: st.ppd,
        rh_cab_pct: r.rh_cab_pct,
        co2_ppm: r.co2_ppm,
        fresh_air_m3_h: r.fresh_air_m3_h,
    })
}

/// A variant's hours summed up (Sec. 4.3: monthly means first).
fn summarise(
    variant: &str,
    hours: &[(&StudyScenario, Option<HourOutcome>)],
    service_hours: u64,
    limit_ppm: f64,
) -> VariantYear {
    let mut y = VariantYear {
        variant: variant.into(),
        ..VariantYear::default()
    };
    let mut month_sum = [(0.0f64, 0u64); 12];
    let (mut heat_wh, mut cool_wh, mut latent_wh) = (0.0, 0.0, 0.0);
    let (mut ppd, mut rh, mut co2, mut n_co2, mut fresh) = (0.0, 0.0, 0.0, 0u64, 0.0);
    for (s, o) in hours {
        y.hours += 1;
        y.rh_defaulted_h += u64::from(s.rh_amb_pct.is_none());
        let Some(o) = o else {
            y.unmet_h += 1;
            continue;
        };
        let m = &mut month_sum[(s.month as usize).clamp(1, 12) - 1];
        m.0 += o.p_tot_w;
        m.1 += 1;
        // A passive hour's power is the panels' alone: heating.
        match o.mode {
            Mode::Cooling => cool_wh += o.p_tot_w,
            Mode::Heating | Mode::Passive => heat_wh += o.p_tot_w,
        }
        latent_wh += o.q_latent_w;
        ppd += o.ppd_pct;
        rh += o.rh_cab_pct;
        y.rh_below_20_h += u64::from(o.rh_cab_pct < RH_DRY_PCT);
        y.rh_above_70_h += u64::from(o.rh_cab_pct > RH_HUMID_PCT);
        match o.co2_ppm {
            Some(c) => {
                co2 += c;
                n_co2 += 1;
                y.co2_above_limit_h += u64::from(c > limit_ppm);
            }
            None => y.co2_above_limit_h += 1,
        }
        fresh += o.fresh_air_m3_h;
    }
    let solved = (y.hours - y.unmet_h).max(1) as f64;
    y.monthly_mean_w = month_sum
        .iter()
        .map(|&(sum, n)| (n > 0).then(|| sum / n as f64))
        .collect();
    let months: Vec<f64> = y.monthly_mean_w.iter().flatten().copied().collect();
    let mean_w = months.iter().sum::<f64>() / months.len().max(1) as f64;
    // Every hour solved stands for service_hours / hours of the year.
    let scale_h = service_hours as f64 / solved;
    y.energy_kwh = mean_w * service_hours as f64 / 1000.0;
    y.heating_kwh = heat_wh * scale_h / 1000.0;
    y.cooling_kwh = cool_wh * scale_h / 1000.0;
    y.latent_heat_kwh = latent_wh * scale_h / 1000.0;
    y.mean_ppd_pct = ppd / solved;
    y.mean_rh_cab_pct = rh / solved;
    y.mean_co2_ppm = co2 / n_co2.max(1) as f64;
    y.mean_fresh_air_m3_h = fresh / solved;
    y
}

/// Run the study: every climate (or `weather_files`), every variant.
pub fn run(
    climates_file: &Path,
    weather_files: &[std::path::PathBuf],
    quick: bool,
    study: &StudyConfig,
    bus: &BusConfig,
    bus_file: &Path,
    baselines: &[Baseline],
) -> Result<CabinAirStudy, StudyError> {
    let started = Instant::now();
    let cfg = ClimatesConfig::load(climates_file)?;
    let models = variant_models(bus, bus_file)?;
    let window = PmvWindow::DEFAULT;
    let limit_ppm = bus.cabin_air.as_ref().map_or(f64::NAN, |a| a.co2_limit_ppm);
    let specs = climates_to_run(&cfg, weather_files);
    let mut climates = Vec::with_capacity(specs.len());
    for spec in specs {
        let t0 = Instant::now();
        let (set, service_hours, ..) = super::climates::climate_scenarios(&spec, study, &models[0], quick)?;
        let variants = models
            .iter()
            .zip(VARIANTS)
            .map(|(m, v)| {
                let hours: Vec<_> = set.scenarios.par_iter().map(|s| (s, hour(m, s, window))).collect();
                summarise(v, &hours, service_hours, limit_ppm)
            })
            .collect();
        // The dry and the fixed-air bus (VARIANTS' first two).
        let baselines = baselines
            .iter()
            .map(|b| {
                let year = |m: &BusModel, v: &str| {
                    let hours: Vec<_> = set.scenarios.par_iter().map(|s| (s, baseline_hour(m, s, b))).collect();
                    summarise(v, &hours, service_hours, limit_ppm)
                };
                BaselinePair {
                    name: b.name.clone(),
                    dry: year(&models[0], "dry"),
                    fixed: year(&models[1], "fixed"),
                }
            })
            .collect();
        climates.push(ClimateCabinAir {
            id: spec.id.clone(),
            name: spec.name.clone(),
            class: spec.class.clone(),
            service_hours,
            variants,
            baselines,
            runtime_s: t0.elapsed().as_secs_f64(),
        });
    }
    Ok(CabinAirStudy {
        quick,
        window,
        co2_limit_ppm: limit_ppm,
        climates,
        runtime_s: started.elapsed().as_secs_f64(),
    })
}
