//! The climate study (issue 14; the paper's outlook, Sec. 6): the same bus
//! in other climates with other HVAC units and real capacity limits.
//!
//! For every climate of `config/climates.toml` (or every `--weather` file)
//! the weather year becomes the study's scenarios (its own place, time zone
//! and summer time; the service hours, passengers and doors of
//! `config/study.toml`), and every hour is solved once per radiant branch
//! and comfort window, then priced for every concept: each HVAC system
//! (PTC-AC, today's heat pump, R744, R134a, R1234yf) with and without its
//! PTC backup, with and without radiant panels ([`evaluate`]). Reported per
//! climate and concept: the Sec. 4.3 annual mean power and energy, PPD,
//! the unmet hours and their worst PMV; the tipping points (which concept
//! wins where, by how much); and the sizing sweep of each heat pump's
//! heating capacity with the exact smallest capacity that holds the window
//! ([`sizing`]). [`report`], [`summary`] and [`plots`] write the tables,
//! the summary's sections and the figures.
//!
//! - [`config`]: `config/climates.toml` and the unit files it names.
//! - `year`: one climate's year, its hours solved and summed up, and its
//!   results ([`ClimateResult`], one [`ConceptResult`] per concept).

pub mod config;
pub mod evaluate;
pub mod plots;
pub mod report;
pub mod sizing;
pub mod summary;
mod year;

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;

pub use self::year::{ClimateResult, ClimateScenarios, ConceptResult};

use self::config::{ClimateSpec, ClimatesConfig, ResolvedSystem};
use self::year::{Evaluation, Models, Windows};
use super::StudyError;
use super::clock::LocalClock;
use super::config::{DstRule, StudyConfig};
use super::scenarios::{self, Place};
use crate::hvac::HvacUnit;
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::weather;

/// What to run.
#[derive(Debug, Clone)]
pub struct ClimateOptions {
    pub climates_file: PathBuf,
    /// Weather files to run instead of the file's climates (each described
    /// by its own header; a file that is one of the configured climates
    /// keeps that climate's name and summer-time rule).
    pub weather_files: Vec<PathBuf>,
    /// Every `[quick] scenario_stride`-th hour only.
    pub quick: bool,
    /// The ventilated bus: the `[cabin_air]` section's water and CO2
    /// balances at each hour's outdoor humidity and pressure, with the
    /// fixed fresh-air rate (the paper's dry cabin otherwise).
    pub ventilated: bool,
}

/// Everything the climate study computed.
#[derive(Debug, Clone)]
pub struct ClimateStudy {
    pub file: PathBuf,
    pub config: ClimatesConfig,
    pub quick: bool,
    /// Solved on the ventilated bus ([`ClimateOptions::ventilated`]).
    pub ventilated: bool,
    pub systems: Vec<ResolvedSystem>,
    /// The comparison windows' half-widths.
    pub half_widths: Vec<f64>,
    pub climates: Vec<ClimateResult>,
    /// Every unit file the systems and the sizing use, by name.
    pub units: Vec<(String, crate::hvac::HvacUnit)>,
    pub runtime_s: f64,
}

fn err(path: &Path, message: impl Into<String>) -> StudyError {
    StudyError::Model {
        path: path.to_owned(),
        message: message.into(),
    }
}

/// The climates to run: the file's, or one per `--weather` file.
pub(crate) fn climates_to_run(cfg: &ClimatesConfig, weather_files: &[PathBuf]) -> Vec<ClimateSpec> {
    if weather_files.is_empty() {
        return cfg.climates.clone();
    }
    weather_files
        .iter()
        .map(|f| {
            cfg.climates
                .iter()
                .find(|c| c.weather_file == *f)
                .cloned()
                .unwrap_or_else(|| {
                    let stem = f
                        .file_stem()
                        .map_or("weather".into(), |s| s.to_string_lossy().to_string());
                    ClimateSpec {
                        id: stem.clone(),
                        name: stem,
                        class: "(given with --weather)".into(),
                        weather_file: f.clone(),
                        dst: DstRule::None,
                        utc_offset_h: None,
                        lat_deg: None,
                        lon_deg: None,
                    }
                })
        })
        .collect()
}

/// Run the climate study.
pub fn run(
    opts: &ClimateOptions,
    study: &StudyConfig,
    bus: &BusConfig,
    bus_file: &Path,
) -> Result<ClimateStudy, StudyError> {
    let started = Instant::now();
    let cfg = ClimatesConfig::load(&opts.climates_file)?;
    let systems = cfg.resolve_systems(bus, &opts.climates_file)?;
    let sizing_units: Vec<_> = cfg
        .sizing
        .units
        .iter()
        .map(|u| cfg.unit(u, bus))
        .collect::<Result<_, _>>()?;
    let sizing_backup = cfg.unit(&cfg.sizing.backup, bus)?;
    let units = units_used(&cfg, bus)?;
    let sizing_template = sizing::cells(&sizing_units, &sizing_backup, &cfg.sizing.q_heat_rated_w)
        .map_err(|m| err(&opts.climates_file, m))?;
    let models = Models::new(bus, bus_file, &cfg, opts.ventilated)?;
    let windows = Windows::new(&cfg);
    // Every climate's scenarios first, the climates side by side on the
    // cores (the passenger fit of a year is serial).
    let t_sets = Instant::now();
    let specs = climates_to_run(&cfg, &opts.weather_files);
    let sets: Vec<_> = specs
        .par_iter()
        .map(|spec| climate_scenarios(spec, study, &models.base, opts.quick))
        .collect::<Result<_, _>>()?;
    let sets_s = t_sets.elapsed().as_secs_f64() / specs.len().max(1) as f64;
    let evaluation = Evaluation {
        cfg: &cfg,
        systems: &systems,
        models: &models,
        windows: &windows,
        sizing_template: &sizing_template,
        sizing_units: &sizing_units,
        sizing_backup: &sizing_backup,
    };
    let climates: Vec<ClimateResult> = specs
        .into_iter()
        .zip(sets)
        .map(|(spec, set)| evaluation.climate(spec, set, sets_s))
        .collect();
    Ok(ClimateStudy {
        file: opts.climates_file.clone(),
        config: cfg,
        quick: opts.quick,
        ventilated: opts.ventilated,
        systems,
        half_widths: windows.half_widths[..windows.n_compare].to_vec(),
        climates,
        units,
        runtime_s: started.elapsed().as_secs_f64(),
    })
}

/// Every unit file the systems and then the sizing use, by name, each
/// loaded once, in the order they are first named.
fn units_used(cfg: &ClimatesConfig, bus: &BusConfig) -> Result<Vec<(String, HvacUnit)>, StudyError> {
    let mut units = Vec::new();
    for s in &cfg.systems {
        for name in [Some(&s.heating), Some(&s.cooling), s.backup.as_ref()]
            .into_iter()
            .flatten()
        {
            if !units.iter().any(|(n, _): &(String, _)| n == name) {
                units.push((name.clone(), cfg.unit(name, bus)?));
            }
        }
    }
    for name in cfg.sizing.units.iter().chain(std::iter::once(&cfg.sizing.backup)) {
        if !units.iter().any(|(n, _)| n == name) {
            units.push((name.clone(), cfg.unit(name, bus)?));
        }
    }
    Ok(units)
}

/// A climate's scenario set (quick subset or all), its service hours, and
/// the weather file's format, site name and sun shift.
pub fn climate_scenarios(
    spec: &ClimateSpec,
    study: &StudyConfig,
    base: &BusModel,
    quick: bool,
) -> Result<ClimateScenarios, StudyError> {
    let w = weather::load(&spec.weather_file)?;
    w.check_year(
        &spec.weather_file,
        "A climate of the study is a whole year: complete the file or give the climate another",
    )?;
    let (lat, lon) = match (spec.lat_deg.or(w.lat_deg), spec.lon_deg.or(w.lon_deg)) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(StudyError::NoPlace(spec.weather_file.clone())),
    };
    let utc_offset_h = spec.utc_offset_h.or(w.utc_offset_h).ok_or_else(|| {
        err(
            &spec.weather_file,
            format!(
                "the file's times are UTC and climate {:?} gives no utc_offset_h for its local time",
                spec.id
            ),
        )
    })?;
    let place = Place {
        lat_deg: lat,
        lon_deg: lon,
        clock: LocalClock {
            utc_offset_h,
            dst: spec.dst,
        },
        weather_file: spec.weather_file.clone(),
    };
    let full = scenarios::build(&w, &place, study, base)?;
    let n = full.scenarios.len() as u64;
    Ok((
        if quick {
            full.subset(study.quick.scenario_stride)
        } else {
            full
        },
        n,
        w.format,
        w.site,
        w.sun_shift_min,
    ))
}
