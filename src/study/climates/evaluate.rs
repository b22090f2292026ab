//! One climate's year under every concept of the climate study: each
//! service hour solved once per radiant branch and comfort window (the
//! states do not depend on the HVAC unit), then priced for every system
//! variant with its capacities ([`HvacSystem::price`]). Where a system
//! cannot deliver the heat the window needs, the state the bus reaches at
//! full capacity is solved ([`ScenarioSolver::at_q_hvac`]) and the hour is
//! counted as unmet with its PMV; that is a result, not a failure.
//!
//! The radiant branch is chosen per hour as the solver chooses it (Sec.
//! 3.1), with capacity: a branch that holds the window beats one that does
//! not; of two that hold it the cheaper wins (ties keep the panels off); of
//! two that do not, the one nearer the window. With unlimited capacity and
//! the bus file's COP this is exactly the study's [`super::super::concepts`]
//! pricing (a test checks it hour by hour).
//!
//! On the ventilated bus (`study --climates --ventilated`) each hour is
//! solved with its own outdoor humidity and pressure, and the unit prices
//! its coil's whole load, latent heat included, as the solver does. A
//! capacity limit is checked against that whole load; where it is short,
//! the state at full capacity is solved with the sensible heat the coil
//! has left beside the needed state's latent heat.
//!
//! Scenarios run on all cores in fixed batches, accumulated in scenario
//! order, so the results are the same on every run.

use rayon::prelude::*;

use super::config::ResolvedSystem;
use crate::hvac::{Delivery, HvacSystem};
use crate::physics::cabin_air_config::AirOverride;
use crate::physics::model::BusModel;
use crate::solver::{Mode, PmvWindow, RadiantChoice, ScenarioSolver, SolveError, State};
use crate::study::aggregate::MonthlyMean;
use crate::study::scenarios::StudyScenario;

/// One hour of one concept.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HourOutcome {
    /// HVAC (main unit and backup) plus panel power (W).
    pub p_tot_w: f64,
    /// Electric power of the backup heater (W).
    pub p_backup_w: f64,
    pub pmv: f64,
    pub ppd: f64,
    /// The window was held.
    pub met: bool,
    /// Heating (or passive) rather than cooling.
    pub heating: bool,
    pub rh_on: bool,
}

/// Accumulated over the year, for one concept and window.
#[derive(Debug, Clone, Default)]
pub struct Stats {
    pub p_tot_w: MonthlyMean,
    pub p_backup_w: MonthlyMean,
    pub ppd_pct: MonthlyMean,
    pub hours: u64,
    pub unmet_heating_h: u64,
    pub unmet_cooling_h: u64,
    /// The PMV of the unmet hour farthest outside the window.
    pub worst_pmv: Option<f64>,
    worst_outside: f64,
    pub rh_on_h: u64,
    /// Hours whose solve failed (left out of the means).
    pub failed_h: u64,
}

impl Stats {
    pub fn add(&mut self, month: u32, o: &HourOutcome, window: PmvWindow) {
        self.p_tot_w.add(month, o.p_tot_w);
        self.p_backup_w.add(month, o.p_backup_w);
        self.ppd_pct.add(month, o.ppd);
        self.hours += 1;
        self.rh_on_h += u64::from(o.rh_on);
        if !o.met {
            if o.heating {
                self.unmet_heating_h += 1;
            } else {
                self.unmet_cooling_h += 1;
            }
            let d = outside(o.pmv, window);
            if self.worst_pmv.is_none() || d > self.worst_outside {
                self.worst_outside = d;
                self.worst_pmv = Some(o.pmv);
            }
        }
    }

    pub fn unmet_h(&self) -> u64 {
        self.unmet_heating_h + self.unmet_cooling_h
    }
}

/// How far a PMV lies outside the window (0 inside).
pub fn outside(pmv: f64, w: PmvWindow) -> f64 {
    (w.min - pmv).max(pmv - w.max).max(0.0)
}

/// A branch's state priced for a system; `None` for a failed solve.
fn price_branch(
    solver: &ScenarioSolver,
    st: &State,
    rh_on: bool,
    sys: &HvacSystem,
    t_amb_c: f64,
) -> Result<HourOutcome, SolveError> {
    let outcome = |s: &State, p_hvac_w: f64, p_backup_w: f64, met: bool| HourOutcome {
        p_tot_w: p_hvac_w + s.p_rh_w,
        p_backup_w,
        pmv: s.pmv,
        ppd: s.ppd,
        met,
        heating: s.mode != Mode::Cooling,
        rh_on,
    };
    // The unit prices its coil's whole load: the sensible heat and, with
    // the water balance, the latent heat condensed out of the air.
    match sys.price(st.q_hvac_w - st.q_coil_latent_w, st.t_cab_c - t_amb_c, t_amb_c) {
        Delivery::Held(p) => Ok(outcome(st, p.p_hvac_w, p.q_backup_w, true)),
        Delivery::Short { q_max_w } => {
            let at_max = if q_max_w == 0.0 {
                solver.passive(rh_on)?
            } else {
                // The coil at its capacity: sensible heat less the latent.
                solver.at_q_hvac(q_max_w + st.q_coil_latent_w, st, rh_on)?
            };
            let p = sys.price_at_capacity(
                at_max.q_hvac_w - at_max.q_coil_latent_w,
                at_max.t_cab_c - t_amb_c,
                t_amb_c,
            );
            let mut o = outcome(&at_max, p.p_hvac_w, p.q_backup_w, false);
            // The mode is the one the window asked for.
            o.heating = st.mode != Mode::Cooling;
            Ok(o)
        }
    }
}

/// Whether `b` beats `a` (the module comment's rule); ties keep `a`.
fn better(a: &HourOutcome, b: &HourOutcome, w: PmvWindow) -> bool {
    match (a.met, b.met) {
        (true, true) => b.p_tot_w < a.p_tot_w,
        (false, true) => true,
        (true, false) => false,
        (false, false) => {
            let (da, db) = (outside(a.pmv, w), outside(b.pmv, w));
            db < da - 1e-9 || ((db - da).abs() <= 1e-9 && b.p_tot_w < a.p_tot_w)
        }
    }
}

/// What one hour gives for every (system, radiant choice) and window.
/// `off[w][s]` without panels; `rh[w][c][s]` with the panels of radiant
/// model `c` available (the better branch).
pub struct HourResults {
    pub off: Vec<Vec<Option<HourOutcome>>>,
    pub rh: Vec<Vec<Vec<Option<HourOutcome>>>>,
    /// The off-branch state at each window (for the required capacity).
    pub off_states: Vec<Option<State>>,
    /// The sizing sweep's systems, without panels, at the sizing window.
    pub sizing: Vec<Option<HourOutcome>>,
}

/// Solve and price one hour: every system of the comparison at every
/// window, and the sizing systems at window `sizing_window`. With
/// `weather_air`, the cabin air's inputs are the hour's own outdoor
/// humidity and pressure (the ventilated bus); otherwise the bus file's.
pub fn hour(
    bare: &BusModel,
    radiant: &[BusModel],
    systems: &[ResolvedSystem],
    windows: &[PmvWindow],
    sizing: (&[HvacSystem], usize),
    s: &StudyScenario,
    weather_air: bool,
) -> HourResults {
    let t_amb = s.scenario.t_amb_c;
    let air = if weather_air {
        AirOverride::weather(s.rh_amb_pct, s.p_amb_pa)
    } else {
        AirOverride::default()
    };
    let off_solver = ScenarioSolver::with_air(bare, &s.scenario, air);
    let rh_solvers: Vec<_> = radiant
        .iter()
        .map(|m| ScenarioSolver::with_air(m, &s.scenario, air))
        .collect();
    let mut res = HourResults {
        off: Vec::with_capacity(windows.len()),
        rh: Vec::with_capacity(windows.len()),
        off_states: Vec::with_capacity(windows.len()),
        sizing: Vec::new(),
    };
    for &w in windows {
        let off_state = off_solver
            .as_ref()
            .ok()
            .and_then(|sv| sv.min_power(w, RadiantChoice::Off, false).ok())
            .map(|sol| sol.best);
        let off: Vec<Option<HourOutcome>> = systems
            .iter()
            .map(|sys| {
                let (sv, st) = (off_solver.as_ref().ok()?, off_state.as_ref()?);
                price_branch(sv, st, false, &sys.system, t_amb).ok()
            })
            .collect();
        let passive_off = matches!(&off_state, Some(st) if st.p_tot_w == 0.0);
        let rh = rh_solvers
            .iter()
            .map(|sv| {
                // The panels cannot beat a passive bus (they always draw
                // power), as in the study's pruning.
                let on_state = match (sv, passive_off) {
                    (Ok(sv), false) => sv.min_power(w, RadiantChoice::On, false).ok().map(|sol| sol.best),
                    _ => None,
                };
                systems
                    .iter()
                    .zip(&off)
                    .map(|(sys, o)| {
                        let on = match (sv, &on_state) {
                            (Ok(sv), Some(st)) => price_branch(sv, st, true, &sys.system, t_amb).ok(),
                            _ => None,
                        };
                        match (o, on) {
                            (Some(a), Some(b)) => Some(if better(a, &b, w) { b } else { *a }),
                            (Some(a), None) => Some(*a),
                            (None, b) => b,
                        }
                    })
                    .collect()
            })
            .collect();
        res.off.push(off);
        res.rh.push(rh);
        res.off_states.push(off_state);
    }
    let (sizing_systems, wi) = sizing;
    res.sizing = sizing_systems
        .iter()
        .map(|sys| {
            let (sv, st) = (off_solver.as_ref().ok()?, res.off_states.get(wi)?.as_ref()?);
            price_branch(sv, st, false, sys, t_amb).ok()
        })
        .collect();
    res
}

/// Scenarios per parallel batch.
pub const BATCH: usize = 256;

/// Run `f` on every scenario on all cores, in fixed batches, and hand the
/// results to `sink` in scenario order.
pub fn for_each_hour<T: Send>(
    scenarios: &[StudyScenario],
    f: impl Fn(&StudyScenario) -> T + Sync,
    mut sink: impl FnMut(&StudyScenario, T),
) {
    for batch in scenarios.chunks(BATCH) {
        let out: Vec<T> = batch.par_iter().map(&f).collect();
        for (s, r) in batch.iter().zip(out) {
            sink(s, r);
        }
    }
}
