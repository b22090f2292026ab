//! The HVAC concepts of the paper's Sec. 5.2 and their evaluation over all
//! scenarios and comfort windows: PTC-AC and HP-AC, each without and with
//! radiant ceiling heaters (RH) of every swept panel size and temperature.
//!
//! Every scenario is solved exactly (root finding, Sec. 3.2) for every
//! panel configuration and PMV window with a [`ScenarioSolver`], which
//! computes the passive states once per scenario and configuration and
//! reuses them for all windows; the panels-off branch is the same for every
//! panel configuration and solved once per scenario and window; the
//! panels' branch is pruned where the bus without them is passive or cools
//! (it cannot be cheaper there: `ScenarioSolver::min_power`). PTC-AC and HP-AC with
//! the same panels share the solve: the states do not depend on the heating
//! COP, so each concept prices both branches with its own COP and keeps the
//! cheaper ([`Outcome::choose`]). Scenarios run on all cores (rayon) in
//! fixed batches whose results are accumulated in scenario order, so every
//! sum, and every output file, is the same on every run.

use indicatif::ProgressBar;
use rayon::prelude::*;
use serde::Serialize;

use super::aggregate::MonthlyMean;
use super::scenarios::StudyScenario;
use crate::physics::config::Heating;
use crate::physics::cop::CopModel;
use crate::physics::model::{BusModel, ModelError};
use crate::solver::{Mode, PmvWindow, ScenarioSolver, Solution, SolveError, State};

/// The four concept families of Fig. 8.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Family {
    #[serde(rename = "PTC-AC")]
    PtcAc,
    #[serde(rename = "PTC-AC+RH")]
    PtcAcRh,
    #[serde(rename = "HP-AC")]
    HpAc,
    #[serde(rename = "HP-AC+RH")]
    HpAcRh,
}

impl Family {
    pub fn label(self) -> &'static str {
        match self {
            Family::PtcAc => "PTC-AC",
            Family::PtcAcRh => "PTC-AC+RH",
            Family::HpAc => "HP-AC",
            Family::HpAcRh => "HP-AC+RH",
        }
    }

    pub const ALL: [Family; 4] = [Family::PtcAc, Family::PtcAcRh, Family::HpAc, Family::HpAcRh];
}

/// A radiant-panel configuration of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RadiantConfig {
    /// Panel edge scale relative to the bus file's layout.
    pub edge_scale: f64,
    /// A_rh (m²).
    pub a_rh_m2: f64,
    /// T_rh,tgt (°C).
    pub t_rh_c: f64,
}

/// One concept: a heating technology and optional panels, with its model.
#[derive(Debug, Clone)]
pub struct Concept {
    pub family: Family,
    pub heating: Heating,
    pub radiant: Option<RadiantConfig>,
    pub model: BusModel,
}

impl Concept {
    /// A readable name, e.g. `PTC-AC+RH 9 m² 90 °C`.
    pub fn label(&self) -> String {
        match &self.radiant {
            None => self.family.label().to_string(),
            Some(r) => format!("{} {:.2} m² {:.0} °C", self.family.label(), r.a_rh_m2, r.t_rh_c),
        }
    }
}

/// Build the concepts: PTC-AC and HP-AC without panels, and each with every
/// (edge scale, temperature) pair of the sweep.
pub fn build_concepts(base: &BusModel, edge_scales: &[f64], t_rh_c: &[f64]) -> Result<Vec<Concept>, ModelError> {
    let bare = base.with_radiant_heaters(0.0, base.t_rh_target_c)?;
    let mut out = vec![
        Concept {
            family: Family::PtcAc,
            heating: Heating::Ptc,
            radiant: None,
            model: bare.with_heating(Heating::Ptc),
        },
        Concept {
            family: Family::HpAc,
            heating: Heating::Hp,
            radiant: None,
            model: bare.with_heating(Heating::Hp),
        },
    ];
    let mut with_panels = Vec::new();
    for &scale in edge_scales {
        for &t in t_rh_c {
            let m = base.with_radiant_heaters(scale, t)?;
            let rc = RadiantConfig {
                edge_scale: scale,
                a_rh_m2: m.a_rh_m2,
                t_rh_c: t,
            };
            with_panels.push((rc, m));
        }
    }
    for (family, heating) in [(Family::PtcAcRh, Heating::Ptc), (Family::HpAcRh, Heating::Hp)] {
        for (rc, m) in &with_panels {
            out.push(Concept {
                family,
                heating,
                radiant: Some(*rc),
                model: m.with_heating(heating),
            });
        }
    }
    Ok(out)
}

/// What one solve of one scenario returned, in a few numbers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Outcome {
    pub p_tot_w: f64,
    pub p_hvac_w: f64,
    pub p_rh_w: f64,
    pub q_hvac_w: f64,
    pub pmv: f64,
    pub ppd: f64,
    pub t_cab_c: f64,
    pub t_mr_c: f64,
    pub mode: Mode,
    pub rh_on: bool,
    /// Largest |row| of eq. (16) over every state the solve returned (W).
    pub max_abs_residual_w: f64,
    /// Heating COP of the chosen state (`None` unless heating).
    pub heating_cop: Option<f64>,
    /// Where both branches were solved and the bus without panels heats:
    /// the HVAC heat the panels save per watt of panel power,
    /// (Q_hvac,off − Q_hvac,on)/P_rh. The panels can pay only where this
    /// exceeds the heating COP.
    pub panel_heat_ratio: Option<f64>,
}

fn max_residual(s: &State) -> f64 {
    s.residuals_w.iter().fold(0.0f64, |m, r| m.max(r.abs()))
}

impl Outcome {
    /// The cheaper of a solve's two radiant branches for a concept whose
    /// COP model is `cop`: P_tot = |Q_hvac|/γ(T_cab − T∞) + P_rh for each
    /// branch state, the panels kept only where strictly cheaper (the
    /// solver's rule, Sec. 3.1). The states do not depend on the COP, so one
    /// solve serves PTC-AC and HP-AC with the same panels.
    pub fn choose(sol: &Solution, cop: &CopModel, t_amb_c: f64) -> Self {
        let p_hvac = |s: &State| cop.electric_power_w(s.q_hvac_w, s.t_cab_c - t_amb_c);
        let s = match (&sol.rh_off, &sol.rh_on) {
            (Some(off), Some(on)) => {
                if p_hvac(on) + on.p_rh_w < p_hvac(off) + off.p_rh_w {
                    on
                } else {
                    off
                }
            }
            (Some(only), None) | (None, Some(only)) => only,
            (None, None) => &sol.best,
        };
        let resid = [Some(&sol.best), sol.rh_off.as_ref(), sol.rh_on.as_ref()]
            .into_iter()
            .flatten()
            .map(max_residual)
            .fold(0.0f64, f64::max);
        let p_hvac_w = p_hvac(s);
        Outcome {
            p_tot_w: p_hvac_w + s.p_rh_w,
            p_hvac_w,
            p_rh_w: s.p_rh_w,
            q_hvac_w: s.q_hvac_w,
            pmv: s.pmv,
            ppd: s.ppd,
            t_cab_c: s.t_cab_c,
            t_mr_c: s.t_mr_c,
            mode: s.mode,
            rh_on: s.rh_on,
            max_abs_residual_w: resid,
            heating_cop: (s.mode == Mode::Heating).then(|| cop.heating_cop(s.t_cab_c - t_amb_c)),
            panel_heat_ratio: match (&sol.rh_off, &sol.rh_on) {
                (Some(off), Some(on)) if off.mode == Mode::Heating && on.p_rh_w > 0.0 => {
                    Some((off.q_hvac_w - on.q_hvac_w) / on.p_rh_w)
                }
                _ => None,
            },
        }
    }
}

/// Monthly sums of everything Figs. 7 and 8 need, for one concept and one
/// window.
#[derive(Debug, Clone)]
pub struct WindowStats {
    pub p_tot_w: MonthlyMean,
    pub p_hvac_w: MonthlyMean,
    pub p_rh_w: MonthlyMean,
    pub q_hvac_w: MonthlyMean,
    /// Heating heat max(Q_hvac, 0) and cooling heat max(−Q_hvac, 0) (W).
    pub q_heat_w: MonthlyMean,
    pub q_cool_w: MonthlyMean,
    /// Electric power spent heating and cooling (W).
    pub p_heat_w: MonthlyMean,
    pub p_cool_w: MonthlyMean,
    pub ppd_pct: MonthlyMean,
    /// Shares (0/1 per scenario) of heating, cooling, passive, panels on.
    pub heating: MonthlyMean,
    pub cooling: MonthlyMean,
    pub passive: MonthlyMean,
    pub rh_on: MonthlyMean,
    /// Outcomes added (one per scenario when no solve failed).
    pub solves: u64,
    pub max_abs_residual_w: f64,
    /// Lowest heating COP of a heating state (∞ if none heats).
    pub min_heating_cop: f64,
    /// Max and sum/count of [`Outcome::panel_heat_ratio`].
    pub panel_heat_ratio_max: f64,
    pub panel_heat_ratio_sum: f64,
    pub panel_heat_ratio_n: u64,
}

impl Default for WindowStats {
    fn default() -> Self {
        WindowStats {
            p_tot_w: MonthlyMean::default(),
            p_hvac_w: MonthlyMean::default(),
            p_rh_w: MonthlyMean::default(),
            q_hvac_w: MonthlyMean::default(),
            q_heat_w: MonthlyMean::default(),
            q_cool_w: MonthlyMean::default(),
            p_heat_w: MonthlyMean::default(),
            p_cool_w: MonthlyMean::default(),
            ppd_pct: MonthlyMean::default(),
            heating: MonthlyMean::default(),
            cooling: MonthlyMean::default(),
            passive: MonthlyMean::default(),
            rh_on: MonthlyMean::default(),
            solves: 0,
            max_abs_residual_w: 0.0,
            min_heating_cop: f64::INFINITY,
            panel_heat_ratio_max: f64::NEG_INFINITY,
            panel_heat_ratio_sum: 0.0,
            panel_heat_ratio_n: 0,
        }
    }
}

impl WindowStats {
    fn add(&mut self, month: u32, o: &Outcome) {
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        self.p_tot_w.add(month, o.p_tot_w);
        self.p_hvac_w.add(month, o.p_hvac_w);
        self.p_rh_w.add(month, o.p_rh_w);
        self.q_hvac_w.add(month, o.q_hvac_w);
        self.q_heat_w.add(month, o.q_hvac_w.max(0.0));
        self.q_cool_w.add(month, (-o.q_hvac_w).max(0.0));
        let heating = o.mode == Mode::Heating;
        let cooling = o.mode == Mode::Cooling;
        self.p_heat_w.add(month, if heating { o.p_hvac_w } else { 0.0 });
        self.p_cool_w.add(month, if cooling { o.p_hvac_w } else { 0.0 });
        self.ppd_pct.add(month, o.ppd);
        self.heating.add(month, flag(heating));
        self.cooling.add(month, flag(cooling));
        self.passive.add(month, flag(o.mode == Mode::Passive));
        self.rh_on.add(month, flag(o.rh_on));
        self.solves += 1;
        self.max_abs_residual_w = self.max_abs_residual_w.max(o.max_abs_residual_w);
        if let Some(c) = o.heating_cop {
            self.min_heating_cop = self.min_heating_cop.min(c);
        }
        if let Some(r) = o.panel_heat_ratio {
            self.panel_heat_ratio_max = self.panel_heat_ratio_max.max(r);
            self.panel_heat_ratio_sum += r;
            self.panel_heat_ratio_n += 1;
        }
    }
}

/// A solve that failed: which scenario, concept and window, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Failure {
    pub scenario_index: usize,
    pub concept: String,
    pub half_width: f64,
    pub error: String,
}

/// Per-scenario outcomes of one (concept, window) pair, in scenario order
/// (`None` where the solve failed).
pub type Detail = ((usize, usize), Vec<Option<Outcome>>);

/// Results of all concepts × windows over all scenarios.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `stats[concept][window]`.
    pub stats: Vec<Vec<WindowStats>>,
    /// Per-scenario outcomes of the kept (concept, window) pairs, in
    /// scenario order (`None` where the solve failed).
    pub detail: Vec<Detail>,
    pub failures: Vec<Failure>,
    /// Solver calls (one per scenario, panel configuration and window).
    pub solves: u64,
}

/// Scenarios per parallel batch (results are merged in order per batch).
const BATCH: usize = 256;

/// Solve every scenario for every concept and window. `keep` lists the
/// (concept, window) pairs whose per-scenario outcomes are returned.
///
/// Concepts with the same panels (or none) share one solve per scenario and
/// window: the steady states do not depend on the heating COP, only the
/// powers do, and [`Outcome::choose`] prices both branches for each
/// concept. This halves the cost of the radiant sweep without changing any
/// state.
pub fn evaluate(
    concepts: &[Concept],
    scenarios: &[StudyScenario],
    half_widths: &[f64],
    keep: &[(usize, usize)],
    progress: &ProgressBar,
) -> Evaluation {
    let windows: Vec<PmvWindow> = half_widths
        .iter()
        .map(|&w| PmvWindow::new(-w, w).expect("half-widths validated in 0…3"))
        .collect();
    let nw = windows.len();
    // Groups of concepts with the same panels; the first member's model
    // (geometry and panels) is solved.
    let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
    for (ci, c) in concepts.iter().enumerate() {
        match groups.iter_mut().find(|g| concepts[g.0].radiant == c.radiant) {
            Some(g) => g.1.push(ci),
            None => groups.push((ci, vec![ci])),
        }
    }
    let mut stats = vec![vec![WindowStats::default(); nw]; concepts.len()];
    let mut detail: Vec<Detail> = keep.iter().map(|&k| (k, Vec::new())).collect();
    let mut failures = Vec::new();
    let mut solves = 0;
    for batch in scenarios.chunks(BATCH) {
        let results: Vec<Vec<Result<Outcome, String>>> = batch
            .par_iter()
            .map(|s| {
                let mut row: Vec<Result<Outcome, String>> = vec![Err(String::new()); concepts.len() * nw];
                // The panels-off branch is the same for every group with
                // the same heating (see `ScenarioSolver::min_power_given_off`;
                // the states carry their COP's power): solved once per
                // heating, by the first such group's solver, in the order
                // each group's own solver would have run it.
                let mut offs: Vec<(Heating, Vec<Result<State, SolveError>>)> = Vec::new();
                for (solved, members) in &groups {
                    let heating = concepts[*solved].heating;
                    let solver = ScenarioSolver::new(&concepts[*solved].model, &s.scenario);
                    if let Ok(sv) = &solver
                        && !offs.iter().any(|o| o.0 == heating)
                    {
                        offs.push((heating, windows.iter().map(|w| sv.min_power_off(*w)).collect()));
                    }
                    let off = offs.iter().find(|o| o.0 == heating).map(|o| &o.1);
                    for (wi, w) in windows.iter().enumerate() {
                        let sol = match (&solver, off) {
                            (Ok(sv), Some(off)) => sv
                                .min_power_given_off(*w, off[wi].clone(), true)
                                .map_err(|e| e.to_string()),
                            (Err(e), _) => Err(e.to_string()),
                            (Ok(_), None) => unreachable!("a valid solver solved the off branch just above"),
                        };
                        for &ci in members {
                            row[ci * nw + wi] = sol
                                .as_ref()
                                .map(|sol| Outcome::choose(sol, &concepts[ci].model.cop, s.scenario.t_amb_c))
                                .map_err(Clone::clone);
                        }
                    }
                }
                progress.inc(concepts.len() as u64);
                row
            })
            .collect();
        solves += (batch.len() * groups.len() * nw) as u64;
        for (s, row) in batch.iter().zip(results) {
            for (k, r) in row.iter().enumerate() {
                let (ci, wi) = (k / nw, k % nw);
                match r {
                    Ok(o) => stats[ci][wi].add(s.month, o),
                    Err(e) => failures.push(Failure {
                        scenario_index: s.index,
                        concept: concepts[ci].label(),
                        half_width: half_widths[wi],
                        error: e.clone(),
                    }),
                }
            }
            for ((ci, wi), v) in detail.iter_mut() {
                v.push(row[*ci * nw + *wi].as_ref().ok().copied());
            }
        }
    }
    Evaluation {
        stats,
        detail,
        failures,
        solves,
    }
}

#[cfg(test)]
mod tests;
