//! The year-round study of the paper's Secs. 4–5 (`hvac-setpoint study`):
//! a weather year turned into operating scenarios, each solved for every
//! HVAC concept and comfort window, averaged as in Sec. 4.3, and written
//! out as the data and pictures of Figs. 3, 7, 8 and 9 with a summary that
//! sets the headline numbers beside the paper's claims.
//!
//! - [`config`]: `config/study.toml`, every assumption with its source.
//! - [`clock`], [`passengers`], [`scenarios`]: the scenarios, from a
//!   weather year of [`crate::weather`].
//! - [`concepts`]: PTC-AC, HP-AC, each with the radiant sweep; solving.
//! - [`aggregate`]: monthly means, then the mean of the months.
//! - [`pareto`]: power against PPD, fronts, savings at equal comfort.
//! - [`sensitivity`]: one-at-a-time ±1 % of every bus parameter.
//! - [`headline`]: the headline numbers and the paper's claims.
//! - [`plots`], [`report`]: SVG figures, CSV files, summary.md/json;
//!   [`plot_style`]: the presentation all the study's figures share.
//! - [`savings`]: what the optimal setpoints save against today's setpoint
//!   curves ([`crate::baseline`]): every scenario under every baseline,
//!   the table and the optima, the Pareto front over every PMV window, a
//!   single-input curve derived from the optimal states, side by side at
//!   one window, with their report and figures.
//! - Other climates, other heat pumps, capacity limits:
//!   [`climates`] (every climate × concept with unmet hours, the tipping
//!   points, the sizing sweep), run with `--climates`.

pub mod aggregate;
pub mod cabin_air;
pub mod climates;
pub mod clock;
pub mod concepts;
pub mod config;
pub mod headline;
pub mod pareto;
pub mod passengers;
pub mod plot_style;
pub mod plots;
pub mod report;
pub mod savings;
pub mod scenarios;
pub mod sensitivity;

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use thiserror::Error;

use self::clock::LocalClock;
use self::concepts::{Concept, Evaluation};
use self::config::{DstRule, StudyConfig};
use self::headline::Headline;
use self::pareto::ParetoPoint;
use self::scenarios::{Place, ScenarioSet};
use self::sensitivity::SensitivityResult;
use crate::physics::config::{BusConfig, ConfigError};
use crate::physics::model::BusModel;
use crate::weather;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Weather(#[from] weather::WeatherError),
    #[error(transparent)]
    Scenarios(#[from] scenarios::ScenarioSetError),
    #[error("{path}: {message}")]
    Model { path: PathBuf, message: String },
    #[error(
        "{0}: the weather file names no place (a PVGIS file without `Latitude`/`Longitude (decimal degrees)` \
         header lines); give --lat and --lon"
    )]
    NoPlace(PathBuf),
    #[error("sensitivity study: {0}")]
    Sensitivity(String),
    #[error("cannot write {path}: {source}; check that --out names a writable directory")]
    Write { path: PathBuf, source: std::io::Error },
    #[error("plot {name}: {message}")]
    Plot { name: String, message: String },
    #[error("{path}: {problem}")]
    Baselines { path: PathBuf, problem: String },
}

/// What to run.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub study_file: PathBuf,
    pub bus_file: PathBuf,
    /// Replaces the study file's weather file.
    pub weather_file: Option<PathBuf>,
    pub lat_deg: Option<f64>,
    pub lon_deg: Option<f64>,
    pub utc_offset_h: Option<f64>,
    pub dst: Option<DstRule>,
    /// The documented subset of `[quick]`.
    pub quick: bool,
    /// Build the scenarios only (no solving).
    pub scenarios_only: bool,
    /// The baselines file for the savings against today's setpoint
    /// curves; `None` leaves the savings out.
    pub baselines_file: Option<PathBuf>,
    /// The climate study (issue 14) after the main study; `None` leaves
    /// it out.
    pub climates: Option<climates::ClimateOptions>,
    pub progress: bool,
    /// Use a weather file that is not a whole year (8,760 or 8,784
    /// rows) as it is; otherwise it is refused.
    pub partial_year: bool,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            study_file: config::DEFAULT_STUDY_FILE.into(),
            bus_file: crate::physics::config::DEFAULT_BUS_FILE.into(),
            weather_file: None,
            lat_deg: None,
            lon_deg: None,
            utc_offset_h: None,
            dst: None,
            quick: false,
            scenarios_only: false,
            baselines_file: Some(crate::baseline::DEFAULT_BASELINES_FILE.into()),
            climates: None,
            progress: false,
            partial_year: false,
        }
    }
}

/// Everything the study computed.
#[derive(Debug, Clone)]
pub struct StudyResults {
    pub quick: bool,
    pub study: StudyConfig,
    pub study_file: PathBuf,
    pub bus: BusConfig,
    pub bus_file: PathBuf,
    /// The scenarios solved (the `--quick` subset or all).
    pub set: ScenarioSet,
    /// Scenarios of the full set.
    pub full_scenarios: usize,
    pub half_widths: Vec<f64>,
    pub concepts: Vec<Concept>,
    /// Empty with `scenarios_only`.
    pub evaluation: Option<Evaluation>,
    pub points: Vec<ParetoPoint>,
    pub headline: Option<Headline>,
    pub sensitivity: Option<SensitivityResult>,
    /// The savings against today's setpoint curves (with a baselines file).
    pub baselines: Option<savings::BaselineStudy>,
    /// The climate study (with [`StudyOptions::climates`]).
    pub climates: Option<climates::ClimateStudy>,
    /// Service hours of the full year by calendar month.
    pub full_hours_by_month: [u64; 12],
    pub runtime_s: f64,
    pub timings: Timings,
}

/// Wall-clock time of the study's phases (s).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Loading the inputs and building the scenarios.
    pub scenarios_s: f64,
    /// Every concept × window (the radiant sweep dominates).
    pub concepts_s: f64,
    pub sensitivity_s: f64,
    /// Baselines, table, derived curve and savings.
    pub baselines_s: f64,
}

/// Load the inputs and build the scenario set (full and as run), with the
/// full set's size and its hours by calendar month.
pub fn scenarios(
    opts: &StudyOptions,
    study: &StudyConfig,
    model: &BusModel,
) -> Result<(ScenarioSet, usize, [u64; 12]), StudyError> {
    let loc = &study.location;
    let weather_file = opts.weather_file.clone().unwrap_or_else(|| loc.weather_file.clone());
    let w = weather::load(&weather_file)?;
    if !opts.partial_year {
        w.check_year(
            &weather_file,
            "Complete the file, or pass --partial-year to use its rows as they are",
        )?;
    }
    let (lat, lon) = if opts.weather_file.is_some() {
        match (opts.lat_deg.or(w.lat_deg), opts.lon_deg.or(w.lon_deg)) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(StudyError::NoPlace(weather_file)),
        }
    } else {
        (opts.lat_deg.unwrap_or(loc.lat_deg), opts.lon_deg.unwrap_or(loc.lon_deg))
    };
    // A file with its own time zone (TMY2, TMY3, EPW) is read in it, with
    // no summer time unless one is asked for; a UTC file (PVGIS) takes the
    // study file's clock.
    let (utc_offset_h, dst) = match (opts.weather_file.is_some(), w.utc_offset_h) {
        (true, Some(tz)) => (opts.utc_offset_h.unwrap_or(tz), opts.dst.unwrap_or(DstRule::None)),
        _ => (
            opts.utc_offset_h.unwrap_or(loc.utc_offset_h),
            opts.dst.unwrap_or(loc.dst),
        ),
    };
    let place = Place {
        lat_deg: lat,
        lon_deg: lon,
        clock: LocalClock { utc_offset_h, dst },
        weather_file,
    };
    let full = scenarios::build(&w, &place, study, model)?;
    let n = full.scenarios.len();
    let mut by_month = [0u64; 12];
    for s in &full.scenarios {
        by_month[(s.month as usize).clamp(1, 12) - 1] += 1;
    }
    Ok((
        if opts.quick {
            full.subset(study.quick.scenario_stride)
        } else {
            full
        },
        n,
        by_month,
    ))
}

pub(crate) fn progress_bar(enabled: bool, total: u64) -> ProgressBar {
    if !enabled {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{elapsed_precise}] {wide_bar} {percent:>3}% (eta {eta})")
            .expect("valid template"),
    );
    pb
}

/// Run the study (everything but writing the outputs).
pub fn run(opts: &StudyOptions) -> Result<StudyResults, StudyError> {
    let started = Instant::now();
    let study = StudyConfig::load(&opts.study_file)?;
    let bus = BusConfig::load(&opts.bus_file)?;
    sensitivity::check_keys(&bus, &study.sensitivity.parameters, &opts.study_file)?;
    let baselines_cfg = match &opts.baselines_file {
        Some(p) if !opts.scenarios_only => Some(savings::prepare(p.clone())?),
        _ => None,
    };
    let model_err = |e: crate::physics::model::ModelError| StudyError::Model {
        path: opts.bus_file.clone(),
        message: e.to_string(),
    };
    let base = BusModel::new(bus.clone()).map_err(model_err)?;
    let (set, full_scenarios, full_hours_by_month) = scenarios(opts, &study, &base)?;
    let (half_widths, scales, temps) = if opts.quick {
        (&study.quick.half_widths, &study.quick.edge_scales, &study.quick.t_rh_c)
    } else {
        (
            &study.comfort.half_widths,
            &study.radiant_sweep.edge_scales,
            &study.radiant_sweep.t_rh_c,
        )
    };
    let half_widths = half_widths.clone();
    let mut results = StudyResults {
        quick: opts.quick,
        study: study.clone(),
        study_file: opts.study_file.clone(),
        bus: bus.clone(),
        bus_file: opts.bus_file.clone(),
        set,
        full_scenarios,
        half_widths: half_widths.clone(),
        concepts: Vec::new(),
        evaluation: None,
        points: Vec::new(),
        headline: None,
        sensitivity: None,
        baselines: None,
        climates: None,
        full_hours_by_month,
        runtime_s: 0.0,
        timings: Timings::default(),
    };
    results.timings.scenarios_s = started.elapsed().as_secs_f64();
    if opts.scenarios_only {
        results.runtime_s = started.elapsed().as_secs_f64();
        return Ok(results);
    }
    let concepts = concepts::build_concepts(&base, scales, temps).map_err(model_err)?;
    let n = results.set.scenarios.len() as u64;
    let params = &study.sensitivity.parameters;
    let total = n * concepts.len() as u64 + n * (1 + 2 * params.len() as u64);
    let pb = progress_bar(opts.progress, total);
    pb.set_message("concepts");
    let hw = study.comfort.headline_half_width;
    let wi = half_widths
        .iter()
        .position(|&w| w == hw)
        .expect("validated: headline window is in the list");
    let t0 = Instant::now();
    let eval = concepts::evaluate(
        &concepts,
        &results.set.scenarios,
        &half_widths,
        &[(0, wi), (1, wi)],
        &pb,
    );
    results.timings.concepts_s = t0.elapsed().as_secs_f64();
    pb.set_message("sensitivity");
    let t0 = Instant::now();
    let sens = sensitivity::run(
        &bus,
        &results.set.scenarios,
        params,
        study.sensitivity.step_pct,
        hw,
        &pb,
    )
    .map_err(StudyError::Sensitivity)?;
    results.timings.sensitivity_s = t0.elapsed().as_secs_f64();
    pb.finish_and_clear();
    let mut points = Vec::with_capacity(concepts.len() * half_widths.len());
    for (ci, c) in concepts.iter().enumerate() {
        for (k, &w) in half_widths.iter().enumerate() {
            let st = &eval.stats[ci][k];
            points.push(ParetoPoint {
                family: c.family,
                concept: ci,
                label: c.label(),
                a_rh_m2: c.radiant.map(|r| r.a_rh_m2),
                t_rh_c: c.radiant.map(|r| r.t_rh_c),
                half_width: w,
                mean_power_w: st.p_tot_w.annual(),
                mean_ppd_pct: st.ppd_pct.annual(),
                on_front: false,
            });
        }
    }
    pareto::mark_fronts(&mut points);
    let head = headline::compute(
        &results.set,
        &concepts,
        &eval,
        &points,
        &half_widths,
        hw,
        (sens.solves, sens.failed_solves, sens.max_abs_residual_w),
    );
    results.concepts = concepts;
    results.evaluation = Some(eval);
    results.points = points;
    results.headline = Some(head);
    results.sensitivity = Some(sens);
    if let Some(prepared) = baselines_cfg {
        let t0 = Instant::now();
        let b = savings::run(&results, prepared, full_hours_by_month, opts.progress)?;
        results.baselines = Some(b);
        results.timings.baselines_s = t0.elapsed().as_secs_f64();
    }
    if let Some(c) = &opts.climates {
        results.climates = Some(climates::run(c, &study, &bus, &opts.bus_file)?);
    }
    results.runtime_s = started.elapsed().as_secs_f64();
    Ok(results)
}

/// Run the study and write every output into `out_dir`; returns the results
/// (with `runtime_s` covering the run, not the writing).
pub fn run_and_write(opts: &StudyOptions, out_dir: &Path) -> Result<StudyResults, StudyError> {
    let results = run(opts)?;
    report::write_all(&results, out_dir)?;
    Ok(results)
}
