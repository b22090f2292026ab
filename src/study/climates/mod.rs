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

pub mod config;
pub mod evaluate;
pub mod plots;
pub mod report;
pub mod sizing;
pub mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use self::config::{ClimateSpec, ClimatesConfig, ResolvedSystem};
use self::evaluate::{HourResults, Stats};
use self::sizing::{Required, SizingCell};
use super::StudyError;
use super::clock::LocalClock;
use super::concepts::RadiantConfig;
use super::config::{DstRule, StudyConfig};
use super::scenarios::{self, Place, ScenarioSet};
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::{Mode, PmvWindow};
use crate::weather::{self, Format};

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
}

/// A concept: a system variant with or without panels.
#[derive(Debug, Clone, Serialize)]
pub struct ConceptResult {
    pub label: String,
    /// Index into [`ClimateStudy::systems`].
    pub system: usize,
    pub radiant: bool,
    /// Per comparison window: the panel configuration used (+RH) and the
    /// year's figures.
    #[serde(skip)]
    pub by_window: Vec<(Option<RadiantConfig>, Stats)>,
}

/// One climate's results.
#[derive(Debug, Clone)]
pub struct ClimateResult {
    pub spec: ClimateSpec,
    pub format: Format,
    pub site: Option<String>,
    pub place: Place,
    /// Scenarios solved (the `--quick` subset or all) and service hours of
    /// the full year.
    pub scenarios: usize,
    pub service_hours: u64,
    /// Sec. 4.3 mean, minimum and maximum T∞ over the service hours.
    pub mean_t_amb_c: f64,
    pub min_t_amb_c: f64,
    pub max_t_amb_c: f64,
    /// Service hours below −15 °C and above 30 °C.
    pub hours_below_minus_15_c: u64,
    pub hours_above_30_c: u64,
    /// The largest heating and cooling heat an hour needs at the sizing
    /// window (W), and the ambient temperature of that hour.
    pub peak_heat_w: (f64, f64),
    pub peak_cool_w: (f64, f64),
    /// Where the weather file's sun instant was moved to close eq. (7)
    /// (minutes, `weather::align_sun`).
    pub sun_shift_min: i64,
    pub concepts: Vec<ConceptResult>,
    pub sizing: Vec<SizingCell>,
    pub required: Vec<Required>,
    /// Wall-clock time of this climate (its evaluation and its share of
    /// building the climates' scenarios, which run side by side).
    pub runtime_s: f64,
}

/// Everything the climate study computed.
#[derive(Debug, Clone)]
pub struct ClimateStudy {
    pub file: PathBuf,
    pub config: ClimatesConfig,
    pub quick: bool,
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
fn climates_to_run(cfg: &ClimatesConfig, weather_files: &[PathBuf]) -> Vec<ClimateSpec> {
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
    let sizing_template = sizing::cells(&sizing_units, &sizing_backup, &cfg.sizing.q_heat_rated_w)
        .map_err(|m| err(&opts.climates_file, m))?;
    // The capacities live in the unit files: the bus file's optional limits
    // are not applied on top.
    let mut bus = bus.clone();
    bus.hvac.q_heat_max_w = None;
    bus.hvac.q_cool_max_w = None;
    bus.hvac.p_rh_max_w = None;
    let model_err = |e: crate::physics::model::ModelError| err(bus_file, e.to_string());
    let base = BusModel::new(bus).map_err(model_err)?;
    let bare = base.with_radiant_heaters(0.0, base.t_rh_target_c).map_err(model_err)?;
    let mut radiant = Vec::new();
    let mut radiant_cfg = Vec::new();
    for &scale in &cfg.radiant.edge_scales {
        for &t in &cfg.radiant.t_rh_c {
            let m = base.with_radiant_heaters(scale, t).map_err(model_err)?;
            radiant_cfg.push(RadiantConfig {
                edge_scale: scale,
                a_rh_m2: m.a_rh_m2,
                t_rh_c: t,
            });
            radiant.push(m);
        }
    }
    // Windows solved: the comparison's, and the sizing window.
    let mut half_widths = cfg.comparison.half_widths.clone();
    let sizing_wi = match half_widths.iter().position(|&w| w == cfg.sizing.half_width) {
        Some(i) => i,
        None => {
            half_widths.push(cfg.sizing.half_width);
            half_widths.len() - 1
        }
    };
    let windows: Vec<PmvWindow> = half_widths
        .iter()
        .map(|&w| PmvWindow::new(-w, w).expect("validated half-widths"))
        .collect();
    let n_compare = cfg.comparison.half_widths.len();
    // Every climate's scenarios first, the climates side by side on the
    // cores (the passenger fit of a year is serial).
    let t_sets = Instant::now();
    let specs = climates_to_run(&cfg, &opts.weather_files);
    let sets: Vec<_> = specs
        .par_iter()
        .map(|spec| climate_scenarios(spec, study, &base, opts.quick))
        .collect::<Result<_, _>>()?;
    let sets_s = t_sets.elapsed().as_secs_f64() / specs.len().max(1) as f64;
    let mut climates = Vec::new();
    for (spec, (set, service_hours, format, site, sun_shift_min)) in specs.into_iter().zip(sets) {
        let t0 = Instant::now();
        let nw = windows.len();
        let nc = radiant.len();
        let ns = systems.len();
        let mut off_stats = vec![vec![Stats::default(); ns]; nw];
        let mut rh_stats = vec![vec![vec![Stats::default(); ns]; nc]; nw];
        let mut sizing = sizing_template.clone();
        let sizing_systems: Vec<_> = sizing.iter().map(|c| c.system.clone()).collect();
        let mut required: Vec<Required> = sizing_units
            .iter()
            .flat_map(|u| {
                let heat = u
                    .heating
                    .as_ref()
                    .map_or(crate::hvac::Capacity::UNLIMITED, |h| h.1.with_rated_w(1.0));
                let b = sizing_backup.heating.as_ref().map(|h| h.1.clone());
                [
                    Required::new(u.name(), &heat, None),
                    Required::new(u.name(), &heat, b.as_ref()),
                ]
            })
            .collect();
        let mut t_stats = crate::study::aggregate::MonthlyMean::default();
        let (mut t_min, mut t_max) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut below, mut above) = (0u64, 0u64);
        let (mut peak_heat, mut peak_cool) = ((0.0f64, f64::NAN), (0.0f64, f64::NAN));
        evaluate::for_each_hour(
            &set.scenarios,
            |s| evaluate::hour(&bare, &radiant, &systems, &windows, (&sizing_systems, sizing_wi), s),
            |s, r: HourResults| {
                let t = s.scenario.t_amb_c;
                t_stats.add(s.month, t);
                t_min = t_min.min(t);
                t_max = t_max.max(t);
                below += u64::from(t < -15.0);
                above += u64::from(t > 30.0);
                for w in 0..nw {
                    for (k, o) in r.off[w].iter().enumerate() {
                        match o {
                            Some(o) => off_stats[w][k].add(s.month, o, windows[w]),
                            None => off_stats[w][k].failed_h += 1,
                        }
                    }
                    for (per_config, hours) in rh_stats[w].iter_mut().zip(&r.rh[w]) {
                        for (st, o) in per_config.iter_mut().zip(hours) {
                            match o {
                                Some(o) => st.add(s.month, o, windows[w]),
                                None => st.failed_h += 1,
                            }
                        }
                    }
                }
                for (cell, o) in sizing.iter_mut().zip(&r.sizing) {
                    match o {
                        Some(o) => cell.stats.add(s.month, o, windows[sizing_wi]),
                        None => cell.stats.failed_h += 1,
                    }
                }
                if let Some(st) = &r.off_states[sizing_wi] {
                    if st.mode == Mode::Heating {
                        for req in &mut required {
                            req.add(st.q_hvac_w, t);
                        }
                    }
                    if st.q_hvac_w > peak_heat.0 {
                        peak_heat = (st.q_hvac_w, t);
                    }
                    if -st.q_hvac_w > peak_cool.0 {
                        peak_cool = (-st.q_hvac_w, t);
                    }
                }
            },
        );
        let mut concepts = Vec::new();
        for (k, sys) in systems.iter().enumerate() {
            for &with_rh in &cfg.variants.radiant {
                let by_window = (0..n_compare)
                    .map(|w| {
                        if !with_rh {
                            return (None, off_stats[w][k].clone());
                        }
                        let best = (0..nc)
                            .min_by(|&a, &b| {
                                let (x, y) = (&rh_stats[w][a][k], &rh_stats[w][b][k]);
                                x.unmet_h()
                                    .cmp(&y.unmet_h())
                                    .then(x.p_tot_w.annual().total_cmp(&y.p_tot_w.annual()))
                            })
                            .expect("at least one radiant configuration (validated)");
                        (Some(radiant_cfg[best]), rh_stats[w][best][k].clone())
                    })
                    .collect();
                concepts.push(ConceptResult {
                    label: if with_rh {
                        format!("{} + RH", sys.label)
                    } else {
                        sys.label.clone()
                    },
                    system: k,
                    radiant: with_rh,
                    by_window,
                });
            }
        }
        climates.push(ClimateResult {
            format,
            site,
            place: set.place.clone(),
            scenarios: set.scenarios.len(),
            service_hours,
            mean_t_amb_c: t_stats.annual(),
            min_t_amb_c: t_min,
            max_t_amb_c: t_max,
            hours_below_minus_15_c: below,
            hours_above_30_c: above,
            peak_heat_w: peak_heat,
            peak_cool_w: peak_cool,
            sun_shift_min,
            concepts,
            sizing,
            required,
            runtime_s: sets_s + t0.elapsed().as_secs_f64(),
            spec,
        });
    }
    Ok(ClimateStudy {
        file: opts.climates_file.clone(),
        config: cfg,
        quick: opts.quick,
        systems,
        half_widths: half_widths[..n_compare].to_vec(),
        climates,
        units,
        runtime_s: started.elapsed().as_secs_f64(),
    })
}

/// A climate's scenario set (quick subset or all), its service hours, and
/// the weather file's format, site name and sun shift.
fn climate_scenarios(
    spec: &ClimateSpec,
    study: &StudyConfig,
    base: &BusModel,
    quick: bool,
) -> Result<(ScenarioSet, u64, Format, Option<String>, i64), StudyError> {
    let w = weather::load(&spec.weather_file)?;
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

impl ClimateResult {
    /// Annual energy (kWh per bus and year) of a Sec. 4.3 mean power.
    pub fn kwh_per_year(&self, mean_power_w: f64) -> f64 {
        mean_power_w * self.service_hours as f64 / 1000.0
    }
}
