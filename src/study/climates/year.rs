//! One climate's year and its results: the bus models and comfort
//! windows every hour is solved with, the hours solved and summed up
//! (`Tally`), and the concepts' figures read off the sums.

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use super::config::{ClimateSpec, ClimatesConfig, ResolvedSystem};
use super::evaluate::{self, HourResults, Stats};
use super::sizing::{Required, SizingCell};
use crate::hvac::HvacUnit;
use crate::physics::cabin_air_config::{FreshAir, Humidity};
use crate::physics::config::BusConfig;
use crate::physics::model::BusModel;
use crate::solver::{Mode, PmvWindow};
use crate::study::StudyError;
use crate::study::aggregate::MonthlyMean;
use crate::study::concepts::RadiantConfig;
use crate::study::scenarios::{Place, ScenarioSet, StudyScenario};
use crate::weather::Format;

/// A concept: a system variant with or without panels.
#[derive(Debug, Clone, Serialize)]
pub struct ConceptResult {
    pub label: String,
    /// Index into [`super::ClimateStudy::systems`].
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

impl ClimateResult {
    /// Annual energy (kWh per bus and year) of a Sec. 4.3 mean power.
    pub fn kwh_per_year(&self, mean_power_w: f64) -> f64 {
        mean_power_w * self.service_hours as f64 / 1000.0
    }
}

/// A climate's scenarios as `climate_scenarios` returns them: the set
/// (the `--quick` subset or all), the year's service hours, and the
/// weather file's format, site name and sun shift.
pub type ClimateScenarios = (ScenarioSet, u64, Format, Option<String>, i64);

/// The bus models the climates are solved with: the bus without the bus
/// file's capacity limits (`base`, which also builds the scenarios), the
/// same without panels (`bare`), and one per radiant configuration of the
/// sweep, with that configuration.
pub(super) struct Models {
    pub(super) base: BusModel,
    pub(super) bare: BusModel,
    pub(super) radiant: Vec<BusModel>,
    pub(super) radiant_cfg: Vec<RadiantConfig>,
    /// The ventilated bus: the cabin air's balances at each hour's weather.
    pub(super) ventilated: bool,
}

impl Models {
    /// The models for `bus` (named `bus_file` in errors) and the sweep of
    /// `cfg`; with `ventilated`, the bus with its `[cabin_air]` section's
    /// water and CO2 balances and the fixed fresh-air rate of today's
    /// buses.
    pub(super) fn new(
        bus: &BusConfig,
        bus_file: &Path,
        cfg: &ClimatesConfig,
        ventilated: bool,
    ) -> Result<Self, StudyError> {
        // The capacities live in the unit files: the bus file's optional limits
        // are not applied on top.
        let mut bus = bus.clone();
        if ventilated {
            let Some(section) = bus.cabin_air.as_ref() else {
                return Err(StudyError::Model {
                    path: bus_file.to_owned(),
                    message: "study --climates --ventilated needs a [cabin_air] section; copy it from the \
                              built-in bus file (`hvac-setpoint defaults write`)"
                        .into(),
                });
            };
            bus.cabin_air = Some(section.with_modes(Humidity::Balance, FreshAir::Fixed));
        }
        bus.hvac.q_heat_max_w = None;
        bus.hvac.q_cool_max_w = None;
        bus.hvac.p_rh_max_w = None;
        let model_err = |e: crate::physics::model::ModelError| StudyError::Model {
            path: bus_file.to_owned(),
            message: e.to_string(),
        };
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
        Ok(Models {
            base,
            bare,
            radiant,
            radiant_cfg,
            ventilated,
        })
    }
}

/// The comfort windows solved: the comparison's, then the sizing window
/// if it is not one of them.
pub(super) struct Windows {
    pub(super) half_widths: Vec<f64>,
    pub(super) windows: Vec<PmvWindow>,
    /// Index of the sizing window.
    pub(super) sizing: usize,
    /// How many of the windows, from the first, are the comparison's.
    pub(super) n_compare: usize,
}

impl Windows {
    /// The windows of `cfg`'s comparison and sizing.
    pub(super) fn new(cfg: &ClimatesConfig) -> Self {
        let mut half_widths = cfg.comparison.half_widths.clone();
        let sizing = match half_widths.iter().position(|&w| w == cfg.sizing.half_width) {
            Some(i) => i,
            None => {
                half_widths.push(cfg.sizing.half_width);
                half_widths.len() - 1
            }
        };
        let windows = half_widths
            .iter()
            .map(|&w| PmvWindow::new(-w, w).expect("validated half-widths"))
            .collect();
        Windows {
            half_widths,
            windows,
            sizing,
            n_compare: cfg.comparison.half_widths.len(),
        }
    }
}

/// What every climate is evaluated with.
pub(super) struct Evaluation<'a> {
    pub(super) cfg: &'a ClimatesConfig,
    pub(super) systems: &'a [ResolvedSystem],
    pub(super) models: &'a Models,
    pub(super) windows: &'a Windows,
    pub(super) sizing_template: &'a [SizingCell],
    pub(super) sizing_units: &'a [HvacUnit],
    pub(super) sizing_backup: &'a HvacUnit,
}

impl Evaluation<'_> {
    /// One climate: every hour solved and tallied, then each concept's
    /// figures; `sets_s` is the climate's share of building the scenarios.
    pub(super) fn climate(&self, spec: ClimateSpec, scenarios: ClimateScenarios, sets_s: f64) -> ClimateResult {
        let (set, service_hours, format, site, sun_shift_min) = scenarios;
        let t0 = Instant::now();
        let (models, windows, systems) = (self.models, self.windows, self.systems);
        let mut tally = Tally::new(self);
        let sizing_systems: Vec<_> = tally.sizing.iter().map(|c| c.system.clone()).collect();
        evaluate::for_each_hour(
            &set.scenarios,
            |s| {
                evaluate::hour(
                    &models.bare,
                    &models.radiant,
                    systems,
                    &windows.windows,
                    (&sizing_systems, windows.sizing),
                    s,
                    models.ventilated,
                )
            },
            |s, r: HourResults| tally.add(s, &r, windows),
        );
        let concepts = self.concepts(&tally);
        ClimateResult {
            format,
            site,
            place: set.place.clone(),
            scenarios: set.scenarios.len(),
            service_hours,
            mean_t_amb_c: tally.t_amb.annual(),
            min_t_amb_c: tally.t_min,
            max_t_amb_c: tally.t_max,
            hours_below_minus_15_c: tally.below,
            hours_above_30_c: tally.above,
            peak_heat_w: tally.peak_heat,
            peak_cool_w: tally.peak_cool,
            sun_shift_min,
            concepts,
            sizing: tally.sizing,
            required: tally.required,
            runtime_s: sets_s + t0.elapsed().as_secs_f64(),
            spec,
        }
    }

    /// Each system, without and (if the variants ask) with panels, at each
    /// comparison window; with panels, the radiant configuration with the
    /// fewest unmet hours, then the lowest annual power, at that window.
    fn concepts(&self, tally: &Tally) -> Vec<ConceptResult> {
        let nc = self.models.radiant.len();
        let mut concepts = Vec::new();
        for (k, sys) in self.systems.iter().enumerate() {
            for &with_rh in &self.cfg.variants.radiant {
                let by_window = (0..self.windows.n_compare)
                    .map(|w| {
                        if !with_rh {
                            return (None, tally.off[w][k].clone());
                        }
                        let best = (0..nc)
                            .min_by(|&a, &b| {
                                let (x, y) = (&tally.rh[w][a][k], &tally.rh[w][b][k]);
                                x.unmet_h()
                                    .cmp(&y.unmet_h())
                                    .then(x.p_tot_w.annual().total_cmp(&y.p_tot_w.annual()))
                            })
                            .expect("at least one radiant configuration (validated)");
                        (Some(self.models.radiant_cfg[best]), tally.rh[w][best][k].clone())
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
        concepts
    }
}

/// A climate's year, summed up hour by hour: the figures per window and
/// system without panels (`off`) and per window, radiant configuration
/// and system (`rh`); the sizing cells and the required capacities at the
/// sizing window; the ambient temperature's mean, extremes and hours
/// beyond −15 °C and 30 °C; and the peak heating and cooling heat with the
/// ambient temperature of its hour.
struct Tally {
    off: Vec<Vec<Stats>>,
    rh: Vec<Vec<Vec<Stats>>>,
    sizing: Vec<SizingCell>,
    required: Vec<Required>,
    t_amb: MonthlyMean,
    t_min: f64,
    t_max: f64,
    below: u64,
    above: u64,
    peak_heat: (f64, f64),
    peak_cool: (f64, f64),
}

impl Tally {
    /// Nothing summed yet, sized for `e`'s windows, radiant configurations,
    /// systems and sizing units.
    fn new(e: &Evaluation) -> Self {
        let nw = e.windows.windows.len();
        let nc = e.models.radiant.len();
        let ns = e.systems.len();
        let required = e
            .sizing_units
            .iter()
            .flat_map(|u| {
                let heat = u
                    .heating
                    .as_ref()
                    .map_or(crate::hvac::Capacity::UNLIMITED, |h| h.1.with_rated_w(1.0));
                let b = e.sizing_backup.heating.as_ref().map(|h| h.1.clone());
                [
                    Required::new(u.name(), &heat, None),
                    Required::new(u.name(), &heat, b.as_ref()),
                ]
            })
            .collect();
        Tally {
            off: vec![vec![Stats::default(); ns]; nw],
            rh: vec![vec![vec![Stats::default(); ns]; nc]; nw],
            sizing: e.sizing_template.to_vec(),
            required,
            t_amb: MonthlyMean::default(),
            t_min: f64::INFINITY,
            t_max: f64::NEG_INFINITY,
            below: 0,
            above: 0,
            peak_heat: (0.0, f64::NAN),
            peak_cool: (0.0, f64::NAN),
        }
    }

    /// Add hour `s`'s results `r`, solved at `windows`.
    fn add(&mut self, s: &StudyScenario, r: &HourResults, windows: &Windows) {
        let t = s.scenario.t_amb_c;
        self.t_amb.add(s.month, t);
        self.t_min = self.t_min.min(t);
        self.t_max = self.t_max.max(t);
        self.below += u64::from(t < -15.0);
        self.above += u64::from(t > 30.0);
        for (w, &window) in windows.windows.iter().enumerate() {
            for (k, o) in r.off[w].iter().enumerate() {
                match o {
                    Some(o) => self.off[w][k].add(s.month, o, window),
                    None => self.off[w][k].failed_h += 1,
                }
            }
            for (per_config, hours) in self.rh[w].iter_mut().zip(&r.rh[w]) {
                for (st, o) in per_config.iter_mut().zip(hours) {
                    match o {
                        Some(o) => st.add(s.month, o, window),
                        None => st.failed_h += 1,
                    }
                }
            }
        }
        let sizing_window = windows.windows[windows.sizing];
        for (cell, o) in self.sizing.iter_mut().zip(&r.sizing) {
            match o {
                Some(o) => cell.stats.add(s.month, o, sizing_window),
                None => cell.stats.failed_h += 1,
            }
        }
        if let Some(st) = &r.off_states[windows.sizing] {
            if st.mode == Mode::Heating {
                for req in &mut self.required {
                    req.add(st.q_hvac_w, t);
                }
            }
            if st.q_hvac_w > self.peak_heat.0 {
                self.peak_heat = (st.q_hvac_w, t);
            }
            if -st.q_hvac_w > self.peak_cool.0 {
                self.peak_cool = (-st.q_hvac_w, t);
            }
        }
    }
}
