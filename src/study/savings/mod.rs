//! What the optimal setpoints save against the setpoint curves buses use
//! today (the paper's Sec. 6 outlook), on the study's year, for
//! every concept (PTC-AC, HP-AC, each ±RH):
//!
//! - per baseline and concept: annual mean power and PPD (Sec. 4.3 means),
//!   the shares of hours outside PMV ±0.5 and ±1, heating and cooling
//!   energy per month;
//! - the saving **at equal annual mean PPD**: the power of the concept's
//!   Pareto front at the baseline's PPD, interpolated linearly on the
//!   front's lower convex hull (what mixing two windows reaches; a front
//!   that is convex between its windows is overestimated, so the saving is
//!   on the safe side there); a baseline less
//!   comfortable than the front's least comfortable point is compared with
//!   that point (flagged `beyond_front`, again on the safe side). The front
//!   is the one over every PMV window [Ψ_min, Ψ_max] of the study's grid
//!   ([`self::all_windows`]; for +RH also the family's own symmetric
//!   windows, the panels off being one way to run them); the saving read
//!   off the front of Fig. 8 (symmetric windows only) is reported beside
//!   it;
//! - the saving **with no hour less comfortable**: in each hour the optimum
//!   within [−|PMV_baseline|, +|PMV_baseline|], so its PMV is never
//!   further from neutral, and its PPD never higher, than the baseline's;
//!   for a +RH family with that family's best panel configuration at the
//!   headline window;
//! - both in % and in kWh per bus and year: the difference of the Sec. 4.3
//!   mean powers times the service hours of the study's year;
//! - side by side at the comparison window (`config/baselines.toml`): the
//!   exact hourly optimum, the setpoint table queried hour by hour, the
//!   derived single-input curve ([`self::curve`]) and each baseline, with
//!   each one's excess power over the Pareto front at its own PPD.

//!
//! The parts: [`policies`] (a policy's hours priced and averaged),
//! [`hourly`] (every scenario under every baseline, the table and the
//! optima), [`all_windows`] (the Pareto front over every PMV window),
//! [`curve`] (a single-input curve derived from the optimal states),
//! [`side_by_side`] (optimum, table, curve and baselines at one window),
//! [`baseline_report`] and [`baseline_plots`] (the outputs). The curves
//! themselves and the controller that follows them are
//! [`crate::baseline`], shared with the daemon.

pub mod all_windows;
pub mod baseline_plots;
pub mod baseline_report;
pub mod curve;
pub mod hourly;
pub mod policies;
pub mod side_by_side;

use std::path::PathBuf;

use serde::Serialize;

use self::all_windows::{FamilyPoints, WindowPoint};
use self::curve::{DerivedCurve, WindowHour};
use self::hourly::{ScenarioHours, TableUse};
use self::policies::{FamilyRef, Hour, PolicyStats, PolicySummary};
use self::side_by_side::{SideBySide, SideRow};
use crate::baseline::{Baseline, BaselinesConfig};
use crate::solver::PmvWindow;
use crate::study::concepts::Family;
use crate::study::pareto::{self, ParetoPoint, saving_pct};
use crate::study::scenarios::StudyScenario;
use crate::study::{StudyError, StudyResults};
use crate::table::Table;
use crate::table::grid::AxisName;

/// The saving read off a family's Pareto front at a PPD.
#[derive(Debug, Clone, Serialize)]
pub struct EqualPpd {
    /// The front's power at the baseline's annual mean PPD (W), the front
    /// over every window.
    pub optimal_power_w: f64,
    pub saving_pct: f64,
    pub saving_kwh_per_bus_year: f64,
    /// The baseline is less comfortable than the front's end; compared
    /// with that end.
    pub beyond_front: bool,
    /// The cheapest single window of the grid that is on average at least
    /// as comfortable as the baseline (no mixing): its window, power and
    /// saving.
    pub single_window: Option<WindowPoint>,
    pub single_window_saving_pct: f64,
    /// The saving read off the front of Fig. 8 (symmetric windows only).
    pub symmetric_power_w: f64,
    pub symmetric_saving_pct: f64,
}

/// The saving with no hour less comfortable than the baseline's.
#[derive(Debug, Clone, Serialize)]
pub struct NoHourWorse {
    pub optimal_power_w: f64,
    pub optimal_ppd_pct: f64,
    pub saving_pct: f64,
    pub saving_kwh_per_bus_year: f64,
    /// Largest |PMV_opt| − |PMV_baseline| over the hours (≤ 0 up to the
    /// solver's tolerance).
    pub max_pmv_excess: f64,
}

/// One baseline on one concept family.
#[derive(Debug, Clone, Serialize)]
pub struct BaselineOnFamily {
    pub family: Family,
    /// The concept standing for the family (its panels for +RH).
    pub concept: String,
    #[serde(flatten)]
    pub baseline: PolicySummary,
    pub equal_ppd: EqualPpd,
    pub no_hour_worse: NoHourWorse,
}

#[derive(Debug, Clone, Serialize)]
pub struct BaselineResult {
    pub name: String,
    pub source: String,
    pub curve: Vec<[f64; 3]>,
    pub families: Vec<BaselineOnFamily>,
}

/// Everything the savings computed.
#[derive(Debug, Clone)]
pub struct BaselineStudy {
    pub file: PathBuf,
    pub config: BaselinesConfig,
    pub families: Vec<FamilyRef>,
    /// Every window of the grid for the families without panels, and the
    /// front over every window for each family (by rising PPD), in the
    /// order of `families`.
    pub window_points: FamilyPoints,
    pub fronts: Vec<Vec<WindowPoint>>,
    /// Service hours of the study's full year by month (all of them, also
    /// in a `--quick` run) and in total.
    pub hours_by_month: [u64; 12],
    pub service_hours: u64,
    pub baselines: Vec<BaselineResult>,
    pub window_name: String,
    pub window: PmvWindow,
    pub side_by_side: Vec<SideRow>,
    pub curve: DerivedCurve,
    /// Why the table is not in the side-by-side, if it is not.
    pub table_note: Option<String>,
    pub table_rh_on_hours: usize,
    /// Per scenario (in the study's order): the comparison window's states
    /// and the hours of every baseline (`hours[s].baselines[b][f]`).
    pub window_hours: Vec<Option<WindowHour>>,
    pub hours: Vec<ScenarioHours>,
    /// (scenario index, policy, error).
    pub failures: Vec<(usize, String, String)>,
}

/// Saving at equal PPD against a baseline of power `p_w` and PPD `ppd`:
/// off `front` (every window) and off the family's Fig. 8 front.
pub fn equal_ppd(
    front: &[WindowPoint],
    points: &[ParetoPoint],
    family: Family,
    p_w: f64,
    ppd: f64,
    service_hours: u64,
) -> EqualPpd {
    let (opt, beyond) = all_windows::front_power(&all_windows::hull(front), ppd);
    let (sym, _) = all_windows::front_power(&all_windows::lower_hull(&pareto::family_front(points, family)), ppd);
    // The front rises in PPD and falls in power: the last point no less
    // comfortable than the baseline is the cheapest such window.
    let single = front.iter().rfind(|p| p.mean_ppd_pct <= ppd).copied();
    EqualPpd {
        optimal_power_w: opt,
        saving_pct: saving_pct(p_w, opt),
        saving_kwh_per_bus_year: (p_w - opt) * service_hours as f64 / 1000.0,
        beyond_front: beyond,
        single_window: single,
        single_window_saving_pct: single.map_or(f64::NAN, |w| saving_pct(p_w, w.mean_power_w)),
        symmetric_power_w: sym,
        symmetric_saving_pct: saving_pct(p_w, sym),
    }
}

fn stats_of<'a>(hours: impl Iterator<Item = (u32, Option<&'a Hour>)>) -> PolicyStats {
    let mut st = PolicyStats::default();
    for (month, h) in hours {
        if let Some(h) = h {
            st.add(month, h);
        }
    }
    st
}

/// The concept standing for each family: the bare concepts, and for +RH
/// the family's cheapest panel configuration at the headline window.
fn families(r: &StudyResults) -> Vec<FamilyRef> {
    let hw = r.study.comfort.headline_half_width;
    Family::ALL
        .iter()
        .map(|&fam| {
            let ci = r
                .points
                .iter()
                .filter(|p| p.family == fam && p.half_width == hw && p.mean_power_w.is_finite())
                .min_by(|a, b| a.mean_power_w.total_cmp(&b.mean_power_w))
                .map(|p| p.concept)
                .unwrap_or_else(|| r.concepts.iter().position(|c| c.family == fam).expect("every family"));
            FamilyRef::new(&r.concepts, fam, ci)
        })
        .collect()
}

/// A baselines file with its comparison table loaded and its window found
/// (before the study's long run, so that a bad file fails at once).
pub struct Prepared {
    pub file: PathBuf,
    pub config: BaselinesConfig,
    pub table: Table,
    pub window_index: usize,
}

/// Load a baselines file and its comparison table.
pub fn prepare(file: PathBuf) -> Result<Prepared, StudyError> {
    let config = BaselinesConfig::load(&file)?;
    let bad = |problem: String| StudyError::Baselines {
        path: file.clone(),
        problem,
    };
    let table = Table::load(&config.comparison.table).map_err(|e| bad(format!("comparison.table: {e}")))?;
    let window_index = table
        .window_index(&config.comparison.window)
        .map_err(|e| bad(format!("comparison.window: {e}")))?;
    Ok(Prepared {
        file,
        config,
        table,
        window_index,
    })
}

/// Run the savings on a finished study `r` (concepts, points and headline
/// computed): every hour under every baseline, the table and the optima;
/// the derived curve and its hours; the fronts over every window; then
/// each baseline's savings and the side-by-side rows.
pub fn run(
    r: &StudyResults,
    prepared: Prepared,
    hours_by_month: [u64; 12],
    progress: bool,
) -> Result<BaselineStudy, StudyError> {
    let Prepared {
        file,
        config: cfg,
        table,
        window_index,
    } = prepared;
    let bad = |problem: String| StudyError::Baselines {
        path: file.clone(),
        problem,
    };
    let spec = &table.header.windows[window_index];
    let window = PmvWindow::new(spec.pmv_min, spec.pmv_max).map_err(|e| bad(e.to_string()))?;
    let breakpoints = curve_breakpoints(&table)
        .ok_or_else(|| bad("the comparison table has no t_amb_c axis for the curve's breakpoints".into()))?;
    let table_note = table_note(r, &cfg, &table);
    let fams = families(r);
    let bare = fams.iter().find(|f| f.family == Family::HpAc).expect("HP-AC").concept;
    let scenarios = &r.set.scenarios;
    let pb = crate::study::progress_bar(progress, scenarios.len() as u64 * 2);
    pb.set_message("baselines");
    let use_table = table_note.is_none().then_some(TableUse {
        table: &table,
        window: window_index,
    });
    let levels = r.half_widths.clone();
    let plan = hourly::HourlyPlan {
        concepts: &r.concepts,
        bare,
        families: &fams,
        baselines: &cfg.baselines,
        window,
        levels: &levels,
        table: use_table.as_ref(),
    };
    let hours = hourly::all_hours(plan, scenarios, |n| pb.inc(n));
    let window_hours: Vec<Option<WindowHour>> = hours.iter().map(|h| h.window.clone()).collect();
    pb.set_message("curve");
    let derived = curve::derive(
        &r.concepts[bare].model,
        scenarios,
        &window_hours,
        &spec.name,
        window,
        &breakpoints,
    )
    .map_err(|e| bad(format!("deriving the curve: {e}")))?;
    let bare_fams: Vec<usize> = (0..fams.len()).filter(|&f| !fams[f].radiant).collect();
    let bare_refs: Vec<FamilyRef> = bare_fams.iter().map(|&f| fams[f].clone()).collect();
    let curve_hours = hourly::curve_hours(&r.concepts[bare].model, &derived.curve(), &bare_refs, scenarios);
    pb.finish_and_clear();
    let failures = failures(scenarios, &hours, &curve_hours);
    let service_hours: u64 = hours_by_month.iter().sum();
    let level_hours: Vec<_> = hours.iter().map(|h| h.levels.clone()).collect();
    let (window_points, fronts) = all_windows::fronts(r, &fams, &level_hours, &levels);
    let baselines = cfg
        .baselines
        .iter()
        .enumerate()
        .map(|(bi, b)| baseline_result(r, b, bi, &fams, &fronts, &hours, &hours_by_month, service_hours))
        .collect();
    let side = SideBySide {
        scenarios,
        fams: &fams,
        bare_fams: &bare_fams,
        fronts: &fronts,
        window,
        window_hours: &window_hours,
        hours: &hours,
        curve_hours: &curve_hours,
    }
    .rows(&cfg, &spec.name, table_note.is_none());
    Ok(BaselineStudy {
        file,
        families: fams,
        window_points,
        fronts,
        hours_by_month,
        service_hours,
        baselines,
        window_name: spec.name.clone(),
        window,
        side_by_side: side,
        curve: derived,
        table_note,
        table_rh_on_hours: hours.iter().filter(|h| h.table_rh_on).count(),
        window_hours,
        hours,
        failures,
        config: cfg,
    })
}

/// The comparison table's ambient breakpoints, which the derived curve's
/// bins follow; `None` if it has no ambient axis.
fn curve_breakpoints(table: &Table) -> Option<Vec<f64>> {
    table
        .header
        .axes
        .iter()
        .find(|a| a.name == AxisName::TAmbC)
        .map(|a| a.breakpoints.clone())
}

/// Why the comparison table is left out (it was built for another bus than
/// the study's), or `None` when it is in.
fn table_note(r: &StudyResults, cfg: &BaselinesConfig, table: &Table) -> Option<String> {
    let embedded =
        crate::physics::config::BusConfig::from_toml_str(&table.header.bus_toml, std::path::Path::new("<table>"));
    match embedded {
        Ok(b) if b == r.bus => None,
        _ => Some(format!(
            "{} was built for another bus than {}; its setpoints are left out",
            cfg.comparison.table.display(),
            r.bus_file.display()
        )),
    }
}

/// The solves that failed, as (scenario index, policy, error): each
/// scenario's hourly ones, then the derived curve's.
fn failures(
    scenarios: &[StudyScenario],
    hours: &[ScenarioHours],
    curve_hours: &[Result<Vec<Hour>, String>],
) -> Vec<(usize, String, String)> {
    let mut failures: Vec<(usize, String, String)> = Vec::new();
    for (s, h) in scenarios.iter().zip(hours) {
        for (what, e) in &h.failures {
            failures.push((s.index, what.clone(), e.clone()));
        }
    }
    for (s, h) in scenarios.iter().zip(curve_hours) {
        if let Err(e) = h {
            failures.push((s.index, "derived curve".into(), e.clone()));
        }
    }
    failures
}

#[allow(clippy::too_many_arguments)]
fn baseline_result(
    r: &StudyResults,
    b: &Baseline,
    bi: usize,
    fams: &[FamilyRef],
    fronts: &[Vec<WindowPoint>],
    hours: &[ScenarioHours],
    hours_by_month: &[u64; 12],
    service_hours: u64,
) -> BaselineResult {
    let months = r.set.scenarios.iter().map(|s| s.month);
    let families = fams
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let base = stats_of(months.clone().zip(hours.iter().map(|h| h.baselines[bi][fi].as_ref())));
            let opt = stats_of(months.clone().zip(hours.iter().map(|h| h.no_worse[bi][fi].as_ref())));
            let summary = PolicySummary::of(&base, hours_by_month);
            let (p_b, p_o) = (base.p_tot_w.annual(), opt.p_tot_w.annual());
            let max_pmv_excess = hours
                .iter()
                .filter_map(|h| Some(h.no_worse[bi][fi]?.pmv.abs() - h.baselines[bi][fi]?.pmv.abs()))
                .fold(f64::NEG_INFINITY, f64::max);
            BaselineOnFamily {
                family: f.family,
                concept: f.label.clone(),
                equal_ppd: equal_ppd(
                    &fronts[fi],
                    &r.points,
                    f.family,
                    p_b,
                    summary.mean_ppd_pct,
                    service_hours,
                ),
                no_hour_worse: NoHourWorse {
                    optimal_power_w: p_o,
                    optimal_ppd_pct: opt.ppd_pct.annual(),
                    saving_pct: saving_pct(p_b, p_o),
                    saving_kwh_per_bus_year: (p_b - p_o) * service_hours as f64 / 1000.0,
                    max_pmv_excess,
                },
                baseline: summary,
            }
        })
        .collect();
    BaselineResult {
        name: b.name.clone(),
        source: b.source.clone(),
        curve: b.curve.rows.clone(),
        families,
    }
}
