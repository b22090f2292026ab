//! Depot preconditioning: while the bus is plugged in before pull-out, the
//! HVAC runs on grid power so that the cabin and its masses are where they
//! must be at departure and the battery spends less in service.
//!
//! The plan holds one cabin setpoint from its start until departure, with
//! the unit's electric power capped at the charger's limit, from a bus
//! soaked at the ambient temperature; then the service block
//! (`[service]` of config/depot.toml: passengers, doors at every stop, the
//! service setpoints) runs on the battery. It minimises
//! `J = E_battery + weight · E_grid` over the start time (to the minute)
//! and the setpoint (a grid of `[search]`), subject to the mean PMV at
//! departure lying in the comfort window. Infeasible plans (the window not
//! reached, or left on the warm side) are discarded; if none is feasible,
//! the plan that ends closest to the window is reported as such.
//!
//! Constant depot conditions make the search cheap: a bus soaked at the
//! start is in the same state τ minutes later whenever it starts, so one
//! depot run per setpoint, of the longest allowed duration, gives the
//! state at departure for every start time; only the service block is run
//! per candidate.
//!
//! Today's practice is computed beside the plan with the same model: the
//! unit at full power (capped) for a fixed time (eflips-depot's default),
//! and the service setpoint from an hour before departure below 15 °C
//! (Solaris).

use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::policy::{Curve, Fixed, Panels};
use super::reservoirs::{CAB, INT, N, RH, SI, SO, Temps5};
use super::run::{Constant, DynamicBus, Moment, RunOptions, Start, simulate};
use super::service::Stops;
use crate::baseline::SetpointCurve;
use crate::physics::config::{ConfigError, parse_toml, read_file};
use crate::physics::model::{KELVIN_OFFSET, Scenario};
use crate::solver::Branch;

/// config/depot.toml.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepotConfig {
    pub grid: GridSettings,
    pub service: ServiceSettings,
    pub search: SearchSettings,
    pub practice: PracticeSettings,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSettings {
    pub limit_kw: f64,
    pub weight: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceSettings {
    pub block_h: f64,
    pub passengers: f64,
    pub door_open_frac: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchSettings {
    pub setpoint_span_k: [f64; 2],
    pub setpoint_step_k: f64,
    pub start_step_min: u32,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PracticeSettings {
    pub fixed_power_kw: f64,
    pub fixed_minutes: f64,
    pub practice_minutes: f64,
    pub practice_below_c: f64,
}

impl DepotConfig {
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let path = path.as_ref();
        let text = read_file(path, "give a depot file with --depot, or copy config/depot.toml")?;
        Self::from_toml_str(&text, path)
    }

    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let c: DepotConfig = parse_toml(text, path)?;
        c.validate(path)?;
        Ok(c)
    }

    pub fn bundled() -> Self {
        Self::from_toml_str(
            include_str!("../../config/depot.toml"),
            Path::new("embedded:/depot.toml"),
        )
        .expect("the bundled depot file is valid")
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, value: f64, problem: &str| ConfigError::Invalid {
            path: path.to_owned(),
            key: key.into(),
            value: value.to_string(),
            problem: problem.into(),
        };
        let checks: [(&str, f64, bool, &str); 10] = [
            (
                "grid.limit_kw",
                self.grid.limit_kw,
                self.grid.limit_kw > 0.0,
                "must be > 0",
            ),
            ("grid.weight", self.grid.weight, self.grid.weight >= 0.0, "must be ≥ 0"),
            (
                "service.block_h",
                self.service.block_h,
                self.service.block_h > 0.0 && self.service.block_h <= 24.0,
                "must be in (0, 24]",
            ),
            (
                "service.passengers",
                self.service.passengers,
                self.service.passengers >= 0.0,
                "must be ≥ 0",
            ),
            (
                "service.door_open_frac",
                self.service.door_open_frac,
                (0.0..=1.0).contains(&self.service.door_open_frac),
                "must be in [0, 1]",
            ),
            (
                "search.setpoint_step_k",
                self.search.setpoint_step_k,
                self.search.setpoint_step_k > 0.0,
                "must be > 0",
            ),
            (
                "search.setpoint_span_k",
                self.search.setpoint_span_k[1] - self.search.setpoint_span_k[0],
                self.search.setpoint_span_k[0] <= self.search.setpoint_span_k[1]
                    && self.search.setpoint_span_k.iter().all(|v| v.abs() <= 20.0),
                "must be [low, high] with low ≤ high, each within ±20 K",
            ),
            (
                "search.start_step_min",
                f64::from(self.search.start_step_min),
                self.search.start_step_min >= 1,
                "must be ≥ 1",
            ),
            (
                "practice.fixed_power_kw",
                self.practice.fixed_power_kw,
                self.practice.fixed_power_kw > 0.0,
                "must be > 0",
            ),
            (
                "practice.fixed_minutes",
                self.practice.fixed_minutes.min(self.practice.practice_minutes),
                self.practice.fixed_minutes >= 0.0 && self.practice.practice_minutes >= 0.0,
                "practice.fixed_minutes and practice.practice_minutes must be ≥ 0",
            ),
        ];
        for (key, value, ok, problem) in checks {
            if !(ok && value.is_finite()) {
                return Err(bad(key, value, problem));
            }
        }
        Ok(())
    }
}

/// What the plan is asked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Request {
    /// Ambient temperature at the depot and in the block (°C).
    pub t_amb_c: f64,
    /// Irradiance, split as the table's grid splits it (depot and block).
    pub dni_w_m2: f64,
    pub dhi_w_m2: f64,
    pub sun_altitude_deg: f64,
    pub ghi_w_m2: f64,
    pub zeta_sh: f64,
    /// Minutes until departure: the latest the plan can start is now.
    pub departure_in_min: f64,
    /// The charger's limit for the HVAC (kW).
    pub grid_kw: f64,
    /// The service block's heating and cooling setpoints (°C).
    pub service_heat_c: f64,
    pub service_cool_c: f64,
}

/// One preheat (or precool) and what it gives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    pub start_before_departure_min: f64,
    /// Held at the depot (°C); `None` for a fixed-power practice.
    pub setpoint_c: Option<f64>,
    pub grid_kwh: f64,
    /// The HVAC's energy over the service block (kWh).
    pub battery_kwh: f64,
    /// Against no preconditioning (a bus soaked at departure).
    pub battery_kwh_saved: f64,
    pub pmv_at_departure: f64,
    pub t_cab_at_departure_c: f64,
    pub t_int_at_departure_c: f64,
    /// The highest electric power drawn at the depot (W).
    pub peak_grid_w: f64,
    /// J = battery + weight · grid (kWh).
    pub objective_kwh: f64,
    /// The PMV at departure lies in the comfort window.
    pub in_window: bool,
}

/// The plan, with today's practice beside it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plan {
    #[serde(flatten)]
    pub best: Outcome,
    /// The block's energy from a soaked bus (kWh).
    pub battery_kwh_without: f64,
    pub pmv_at_departure_without: f64,
    pub grid_weight: f64,
    pub grid_kw: f64,
    pub block_h: f64,
    /// Fixed power for a fixed time (eflips-depot's default); `None`
    /// when the block cools (a unit at full cooling power for a fixed time
    /// is not anyone's practice).
    pub practice_fixed_power: Option<Outcome>,
    /// The service setpoint from `practice_minutes` before departure
    /// (Solaris); `None` above `practice_below_c`.
    pub practice_setpoint_hour: Option<Outcome>,
    /// A preheat (the setpoint is a heating setpoint) or a precool (a
    /// cooling setpoint): whether the block from a soaked bus needs heat.
    pub heating: bool,
    /// Candidate plans evaluated (service blocks run).
    pub evaluations: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PreconditionError {
    #[error("departure in {0} min: the departure must be in the future (> 0 min) and within 24 h")]
    Departure(f64),
    #[error("--grid-kw {0}: give the charger's power for the HVAC in kW, > 0")]
    Grid(f64),
    #[error("{0}")]
    Sim(String),
}

/// The depot's state every minute of a run from a soaked bus under one
/// setpoint: the reservoirs and the grid energy so far.
struct DepotTrack {
    setpoint_c: Option<f64>,
    /// `states[m]`: after m minutes.
    states: Vec<Temps5>,
    grid_kwh: Vec<f64>,
    peak_w: Vec<f64>,
}

fn temps_of(s: &super::run::Sample) -> Temps5 {
    let mut x = Temps5::zeros();
    x[CAB] = s.t_cab_c + KELVIN_OFFSET;
    x[INT] = s.t_int_c + KELVIN_OFFSET;
    x[RH] = s.t_rh_c.unwrap_or(s.t_cab_c) + KELVIN_OFFSET;
    x[SI] = s.t_si_c + KELVIN_OFFSET;
    x[SO] = s.t_so_c + KELVIN_OFFSET;
    debug_assert_eq!(x.len(), N);
    x
}

struct Planner<'a> {
    bus: &'a DynamicBus<'a>,
    cfg: &'a DepotConfig,
    req: Request,
    depot: Scenario,
    service: Scenario,
}

impl<'a> Planner<'a> {
    fn depot_track(
        &self,
        setpoint_c: Option<f64>,
        minutes: usize,
        limit_w: f64,
    ) -> Result<DepotTrack, PreconditionError> {
        // Fixed power: a setpoint the unit cannot reach, so that it runs
        // at its (capped) capacity throughout.
        let t_c = setpoint_c.unwrap_or(if self.req.service_heat_c > self.req.t_amb_c {
            60.0
        } else {
            0.0
        });
        let mut policy = Fixed {
            t_cab_c: t_c,
            panels: Panels::Never,
        };
        let run = simulate(
            self.bus,
            &mut Constant(Moment {
                outdoor: Default::default(),
                scenario: self.depot,
                ghi_w_m2: self.req.ghi_w_m2,
            }),
            &mut policy,
            Start::Soaked,
            RunOptions {
                duration_s: minutes as f64 * 60.0,
                record_every: Some(1),
                max_electric_w: Some(limit_w),
                ..RunOptions::default()
            },
        )
        .map_err(|e| PreconditionError::Sim(e.to_string()))?;
        let soaked = Temps5::repeat(self.req.t_amb_c + KELVIN_OFFSET);
        let mut track = DepotTrack {
            setpoint_c,
            states: vec![soaked],
            grid_kwh: vec![0.0],
            peak_w: vec![0.0],
        };
        let (mut e_kwh, mut peak_w) = (0.0, 0.0f64);
        for (i, s) in run.samples.iter().enumerate() {
            e_kwh += s.p_tot_w / 3.6e6;
            peak_w = peak_w.max(s.p_tot_w);
            if (i + 1) % 60 == 0 {
                track.states.push(temps_of(s));
                track.grid_kwh.push(e_kwh);
                track.peak_w.push(peak_w);
            }
        }
        Ok(track)
    }

    /// The service block from `x` (kWh) and the PMV at departure.
    fn block(&self, x: Temps5) -> Result<(f64, f64), PreconditionError> {
        let mut policy = Curve {
            curve: SetpointCurve {
                rows: vec![[0.0, self.req.service_heat_c, self.req.service_cool_c]],
            },
            panels: Panels::Never,
        };
        let s = &self.cfg.service;
        let run = simulate(
            self.bus,
            &mut Stops {
                moment: Moment {
                    outdoor: Default::default(),
                    scenario: self.service,
                    ghi_w_m2: self.req.ghi_w_m2,
                },
                door_open_frac: s.door_open_frac,
            },
            &mut policy,
            Start::State(x),
            RunOptions {
                duration_s: s.block_h * 3600.0,
                ..RunOptions::default()
            },
        )
        .map_err(|e| PreconditionError::Sim(e.to_string()))?;
        let c = |k: f64| k - KELVIN_OFFSET;
        // The passengers who board at departure, in the cabin as it is.
        let comfort = Branch::new(self.bus.model, &self.service, false);
        let (pmv, _) = comfort.comfort_with_panels_at(c(x[CAB]), c(x[SI]), c(x[CAB]));
        Ok((run.summary.energy_kwh, pmv))
    }

    fn outcome(&self, track: &DepotTrack, minutes: usize, without_kwh: f64) -> Result<Outcome, PreconditionError> {
        let x = track.states[minutes];
        let (battery_kwh, pmv) = self.block(x)?;
        let w = self.bus.window;
        let grid_kwh = track.grid_kwh[minutes];
        Ok(Outcome {
            start_before_departure_min: minutes as f64,
            setpoint_c: track.setpoint_c,
            grid_kwh,
            battery_kwh,
            battery_kwh_saved: without_kwh - battery_kwh,
            pmv_at_departure: pmv,
            t_cab_at_departure_c: x[CAB] - KELVIN_OFFSET,
            t_int_at_departure_c: x[INT] - KELVIN_OFFSET,
            peak_grid_w: track.peak_w[minutes],
            objective_kwh: battery_kwh + self.cfg.grid.weight * grid_kwh,
            in_window: pmv >= w.min - 1e-9 && pmv <= w.max + 1e-9,
        })
    }
}

/// Which of two outcomes is better: feasible first, then the lower J;
/// among infeasible ones the one nearer the window.
pub fn better(a: &Outcome, b: &Outcome, window_min: f64, window_max: f64) -> bool {
    let dist = |o: &Outcome| {
        (window_min - o.pmv_at_departure)
            .max(o.pmv_at_departure - window_max)
            .max(0.0)
    };
    match (a.in_window, b.in_window) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => a.objective_kwh < b.objective_kwh,
        (false, false) => dist(a) < dist(b),
    }
}

fn planner<'a>(bus: &'a DynamicBus<'a>, cfg: &'a DepotConfig, req: &Request) -> Result<Planner<'a>, PreconditionError> {
    if !(req.departure_in_min.is_finite() && req.departure_in_min > 0.0 && req.departure_in_min <= 1440.0) {
        return Err(PreconditionError::Departure(req.departure_in_min));
    }
    if !(req.grid_kw.is_finite() && req.grid_kw > 0.0) {
        return Err(PreconditionError::Grid(req.grid_kw));
    }
    let depot = Scenario {
        t_amb_c: req.t_amb_c,
        dni_w_m2: req.dni_w_m2,
        dhi_w_m2: req.dhi_w_m2,
        sun_altitude_deg: req.sun_altitude_deg,
        passengers: 0.0,
        door_open_frac: 0.0,
        zeta_sh: req.zeta_sh,
    };
    let service = Scenario {
        passengers: cfg.service.passengers,
        door_open_frac: cfg.service.door_open_frac,
        ..depot
    };
    Ok(Planner {
        bus,
        cfg,
        req: *req,
        depot,
        service,
    })
}

/// One preheat: `setpoint_c` held (or full power, `None`) from
/// `start_min` before departure. What the plan's neighbours are checked
/// with.
pub fn evaluate(
    bus: &DynamicBus,
    cfg: &DepotConfig,
    req: &Request,
    start_min: usize,
    setpoint_c: Option<f64>,
) -> Result<Outcome, PreconditionError> {
    let planner = planner(bus, cfg, req)?;
    let soaked = Temps5::repeat(req.t_amb_c + KELVIN_OFFSET);
    let (without_kwh, _) = planner.block(soaked)?;
    let track = planner.depot_track(setpoint_c, start_min, req.grid_kw * 1000.0)?;
    planner.outcome(&track, start_min, without_kwh)
}

/// Plan the preconditioning for `req` on `bus` with `cfg`.
pub fn plan(bus: &DynamicBus, cfg: &DepotConfig, req: &Request) -> Result<Plan, PreconditionError> {
    let planner = planner(bus, cfg, req)?;
    let soaked = Temps5::repeat(req.t_amb_c + KELVIN_OFFSET);
    let (without_kwh, pmv_without) = planner.block(soaked)?;
    let max_min = req.departure_in_min.floor() as usize;
    let limit_w = req.grid_kw * 1000.0;
    // Heating or cooling: the preheat setpoints about the service's.
    let heating = planner.service_needs_heat(soaked);
    let base_c = if heating {
        req.service_heat_c
    } else {
        req.service_cool_c
    };
    let [lo_k, hi_k] = cfg.search.setpoint_span_k;
    let step = cfg.search.setpoint_step_k;
    let n = ((hi_k - lo_k) / step).round() as i64;
    // Warmer preheats for a heating block, cooler for a cooling one.
    let toward = if heating { 1.0 } else { -1.0 };
    let setpoint = |k: f64| base_c + toward * k;
    let (w_min, w_max) = (bus.window.min, bus.window.max);
    let mut best: Option<(f64, Outcome)> = None;
    let mut evaluations = 0;
    let mut try_all = |offsets: Vec<f64>, best: &mut Option<(f64, Outcome)>| -> Result<(), PreconditionError> {
        let found: Vec<Result<(f64, Outcome, usize), PreconditionError>> = offsets
            .par_iter()
            .map(|&k| {
                let track = planner.depot_track(Some(setpoint(k)), max_min, limit_w)?;
                let (o, n) = planner.best_start(&track, max_min, without_kwh)?;
                Ok((k, o, n))
            })
            .collect();
        for r in found {
            let (k, o, n) = r?;
            evaluations += n;
            if best.as_ref().is_none_or(|(_, b)| better(&o, b, w_min, w_max)) {
                *best = Some((k, o));
            }
        }
        Ok(())
    };
    // The span on its grid, then half a step either side of the best.
    // From the strongest preheat down: where no plan reaches the window
    // and several end equally near it (the unit at its capacity
    // throughout), the strongest is kept, not one below the service
    // setpoint that ends as near.
    try_all((0..=n).rev().map(|i| lo_k + i as f64 * step).collect(), &mut best)?;
    if let Some((k, _)) = best {
        let half: Vec<f64> = [k - 0.5 * step, k + 0.5 * step]
            .into_iter()
            .filter(|v| (lo_k..=hi_k).contains(v))
            .collect();
        try_all(half, &mut best)?;
    }
    let best = best.map(|(_, o)| o);
    let best = best.ok_or_else(|| PreconditionError::Sim("no setpoint to try".into()))?;
    // Today's practice.
    let p = &cfg.practice;
    let practice_fixed_power = if heating {
        let fixed_min = (p.fixed_minutes.round() as usize).min(max_min);
        let fixed_track = planner.depot_track(None, fixed_min, (p.fixed_power_kw * 1000.0).min(limit_w))?;
        Some(planner.outcome(&fixed_track, fixed_min, without_kwh)?)
    } else {
        None
    };
    let practice_setpoint_hour = if req.t_amb_c < p.practice_below_c {
        let m = (p.practice_minutes.round() as usize).min(max_min);
        let track = planner.depot_track(Some(base_c), m, limit_w)?;
        Some(planner.outcome(&track, m, without_kwh)?)
    } else {
        None
    };
    Ok(Plan {
        best,
        battery_kwh_without: without_kwh,
        pmv_at_departure_without: pmv_without,
        grid_weight: cfg.grid.weight,
        grid_kw: req.grid_kw,
        block_h: cfg.service.block_h,
        practice_fixed_power,
        practice_setpoint_hour,
        heating,
        evaluations: evaluations + 3,
    })
}

impl Planner<'_> {
    /// Whether the block heats (the soaked cabin is below the middle of
    /// the service band).
    fn service_needs_heat(&self, soaked: Temps5) -> bool {
        soaked[CAB] - KELVIN_OFFSET < 0.5 * (self.req.service_heat_c + self.req.service_cool_c)
    }

    /// The PMV at departure after each minute of the track: the
    /// passengers who board, in the cabin as it is.
    fn departure_pmv(&self, track: &DepotTrack) -> Vec<f64> {
        let comfort = Branch::new(self.bus.model, &self.service, false);
        let c = |k: f64| k - KELVIN_OFFSET;
        track
            .states
            .iter()
            .map(|x| comfort.comfort_with_panels_at(c(x[CAB]), c(x[SI]), c(x[CAB])).0)
            .collect()
    }

    /// The best start for one setpoint's track. Which starts reach the
    /// window at departure follows from the track alone; among them a
    /// coarse grid of `start_step_min`, then a pattern search to the
    /// minute (J is smooth in the start). If none reaches the window,
    /// the start that ends nearest to it.
    fn best_start(
        &self,
        track: &DepotTrack,
        max_min: usize,
        without_kwh: f64,
    ) -> Result<(Outcome, usize), PreconditionError> {
        let w = self.bus.window;
        let pmv = self.departure_pmv(track);
        let dist = |p: f64| (w.min - p).max(p - w.max).max(0.0);
        let feasible: Vec<usize> = (0..=max_min).filter(|&m| dist(pmv[m]) <= 1e-9).collect();
        if feasible.is_empty() {
            let m = (0..=max_min)
                .min_by(|&a, &b| dist(pmv[a]).total_cmp(&dist(pmv[b])).then(b.cmp(&a)))
                .unwrap_or(max_min);
            return Ok((self.outcome(track, m, without_kwh)?, 1));
        }
        let mut evals = 0;
        let mut cache: Vec<Option<Outcome>> = vec![None; feasible.len()];
        let mut at = |i: usize| -> Result<Outcome, PreconditionError> {
            if let Some(o) = cache[i] {
                return Ok(o);
            }
            let o = self.outcome(track, feasible[i], without_kwh)?;
            evals += 1;
            cache[i] = Some(o);
            Ok(o)
        };
        let step = self.cfg.search.start_step_min as usize;
        let mut coarse: Vec<usize> = (0..feasible.len()).step_by(step).collect();
        if coarse.last() != Some(&(feasible.len() - 1)) {
            coarse.push(feasible.len() - 1);
        }
        let mut cur = coarse[0];
        let mut best = at(cur)?;
        for &i in &coarse[1..] {
            let o = at(i)?;
            if o.objective_kwh < best.objective_kwh {
                (cur, best) = (i, o);
            }
        }
        let mut k = step.div_ceil(2);
        while k >= 1 {
            let mut moved = false;
            for cand in [cur.checked_sub(k), Some(cur + k).filter(|&i| i < feasible.len())]
                .into_iter()
                .flatten()
            {
                let o = at(cand)?;
                if o.objective_kwh < best.objective_kwh {
                    (cur, best) = (cand, o);
                    moved = true;
                }
            }
            if !moved {
                k /= 2;
            }
        }
        Ok((best, evals))
    }
}

#[cfg(test)]
#[path = "precondition_tests.rs"]
mod tests;
