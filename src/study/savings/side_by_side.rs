//! The side-by-side of the savings (issue 11) at the comparison window:
//! for the concepts without panels, the exact hourly optimum, the setpoint
//! table queried hour by hour, the derived single-input curve and each
//! baseline, each with its annual mean power and PPD, how far its hours
//! leave the window, and its power over the front at its own PPD; so an
//! operator sees how much of the saving a curve keeps and how much needs
//! the live daemon. [`SideBySide::rows`] puts the rows together from the
//! savings' hours.

use serde::Serialize;

use super::all_windows::{WindowPoint, excess_over_front_pct};
use super::curve::WindowHour;
use super::hourly::ScenarioHours;
use super::policies::{FamilyRef, Hour, PolicyStats, price};
use crate::baseline::BaselinesConfig;
use crate::solver::PmvWindow;
use crate::study::aggregate::MonthlyMean;
use crate::study::concepts::Family;
use crate::study::scenarios::StudyScenario;

/// One row of the side-by-side, one cell per family without panels.
#[derive(Debug, Clone, Serialize)]
pub struct SideRow {
    pub name: String,
    pub kind: &'static str,
    pub cells: Vec<SideCell>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SideCell {
    pub family: Family,
    pub mean_power_w: f64,
    pub mean_ppd_pct: f64,
    /// Share of hours with the PMV outside the comparison window (beyond
    /// 1e-6, the solver's tolerance), and outside it by more than 0.1.
    pub share_outside_window: f64,
    pub share_outside_window_by_0_1: f64,
    /// Sec. 4.3 mean of the PMV distance outside the window (0 inside).
    pub mean_pmv_outside_window: f64,
    /// Power over the family's front over every window at the row's own
    /// PPD (%).
    pub excess_over_front_pct: f64,
}

/// A PMV distance outside the window above this counts as outside (the
/// solver's tolerance at a limit).
const EDGE_TOL: f64 = 1e-6;

impl SideCell {
    /// One family's cell from its hours (`hours[k]` in `months[k]`; `None`
    /// where a solve failed) and its front over every window.
    pub fn of(
        family: Family,
        months: &[u32],
        hours: &[Option<Hour>],
        window: PmvWindow,
        front: &[WindowPoint],
    ) -> Self {
        let mut st = PolicyStats::default();
        let (mut any, mut far, mut dist) = <(MonthlyMean, MonthlyMean, MonthlyMean)>::default();
        for (&month, h) in months.iter().zip(hours) {
            let Some(h) = h else { continue };
            st.add(month, h);
            let d = (window.min - h.pmv).max(h.pmv - window.max).max(0.0);
            any.add(month, if d > EDGE_TOL { 1.0 } else { 0.0 });
            far.add(month, if d > 0.1 { 1.0 } else { 0.0 });
            dist.add(month, d);
        }
        let (p, ppd) = (st.p_tot_w.annual(), st.ppd_pct.annual());
        SideCell {
            family,
            mean_power_w: p,
            mean_ppd_pct: ppd,
            share_outside_window: any.annual(),
            share_outside_window_by_0_1: far.annual(),
            mean_pmv_outside_window: dist.annual(),
            excess_over_front_pct: excess_over_front_pct(front, p, ppd),
        }
    }
}

/// What the side-by-side rows are read from: the study's hours at the
/// comparison window under each policy.
pub(super) struct SideBySide<'a> {
    pub(super) scenarios: &'a [StudyScenario],
    pub(super) fams: &'a [FamilyRef],
    /// The families without panels (indices into `fams`), the rows' cells.
    pub(super) bare_fams: &'a [usize],
    pub(super) fronts: &'a [Vec<WindowPoint>],
    pub(super) window: PmvWindow,
    pub(super) window_hours: &'a [Option<WindowHour>],
    pub(super) hours: &'a [ScenarioHours],
    /// Per scenario, the derived curve's hour of each family in `bare_fams`.
    pub(super) curve_hours: &'a [Result<Vec<Hour>, String>],
}

impl SideBySide<'_> {
    /// The rows at window `window_name`: the exact optimum, the table (if
    /// `with_table`), the derived curve, and each baseline of `cfg`.
    pub(super) fn rows(&self, cfg: &BaselinesConfig, window_name: &str, with_table: bool) -> Vec<SideRow> {
        let months: Vec<u32> = self.scenarios.iter().map(|s| s.month).collect();
        let mut side = Vec::new();
        let mut row = |name: String, kind: &'static str, per: &dyn Fn(usize, &FamilyRef) -> Vec<Option<Hour>>| {
            let cells = self
                .bare_fams
                .iter()
                .enumerate()
                .map(|(k, &f)| {
                    SideCell::of(
                        self.fams[f].family,
                        &months,
                        &per(k, &self.fams[f]),
                        self.window,
                        &self.fronts[f],
                    )
                })
                .collect();
            side.push(SideRow { name, kind, cells });
        };
        row(
            format!("optimum, exact hourly solves, window {window_name}"),
            "optimum",
            &|_, f| {
                self.scenarios
                    .iter()
                    .zip(self.window_hours)
                    .map(|(s, w)| w.as_ref().map(|w| price(&w.optimum, &f.cop, s.scenario.t_amb_c)))
                    .collect()
            },
        );
        let fi = |f: &FamilyRef| self.fams.iter().position(|x| x.family == f.family).expect("family");
        if with_table {
            row(
                format!(
                    "setpoint table {}, window {window_name}",
                    cfg.comparison.table.display()
                ),
                "table",
                &|_, f| self.hours.iter().map(|h| h.table[fi(f)]).collect(),
            );
        }
        row(format!("derived curve, window {window_name}"), "curve", &|k, _| {
            self.curve_hours.iter().map(|h| h.as_ref().ok().map(|v| v[k])).collect()
        });
        for (bi, b) in cfg.baselines.iter().enumerate() {
            row(b.name.clone(), "baseline", &|_, f| {
                self.hours.iter().map(|h| h.baselines[bi][fi(f)]).collect()
            });
        }
        side
    }
}
