//! Every PMV window [Ψ_min, Ψ_max] of the study's grid, not only the
//! symmetric ones of Fig. 8, for the concepts without panels, and the
//! Pareto front over all of them: what the optimal setpoints of the
//! savings at equal annual mean PPD are read off.
//!
//! Why: an operator may pick any admissible PMV range (the paper's Sec. 6;
//! the table serves asymmetric windows, e.g. "operator", −0.9 … +0.5), and
//! heating and cooling buy comfort at different prices, so at a given
//! annual mean PPD an asymmetric window is often cheaper than the
//! symmetric one. The front of Fig. 8 alone is also reported.
//!
//! With Ψ_min = −a and Ψ_max = +b from the study's half-widths, an hour
//! heats to PMV = −a where its passive PMV is below −a, cools to +b where
//! it is above +b, and is passive otherwise (Sec. 3.2), so each window's
//! hours are assembled from one passive state and one state per level:
//! the window grid costs one solve per level and hour that needs it.

use serde::Serialize;

use super::policies::FamilyRef;
use crate::solver::{ScenarioSolver, SolveError, State};
use crate::study::StudyResults;
use crate::study::aggregate::MonthlyMean;
use crate::study::concepts::Family;
use crate::study::pareto::{front_indices, power_at_ppd};
use crate::study::scenarios::StudyScenario;

/// A state reduced to what the windows' means need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Level {
    pub q_hvac_w: f64,
    pub t_cab_c: f64,
    pub ppd: f64,
}

impl From<&State> for Level {
    fn from(s: &State) -> Self {
        Level {
            q_hvac_w: s.q_hvac_w,
            t_cab_c: s.t_cab_c,
            ppd: s.ppd,
        }
    }
}

/// One hour at every level: `heat[k]` is the state at PMV = −levels[k]
/// (`None` where the passive hour is not colder than that), `cool[k]` at
/// PMV = +levels[k].
#[derive(Debug, Clone)]
pub struct LevelHour {
    pub passive: Level,
    pub passive_pmv: f64,
    pub heat: Vec<Option<Level>>,
    pub cool: Vec<Option<Level>>,
}

/// The hour's states at every level (panels off); `solver` is the hour's
/// solver on the bus without panels.
pub fn level_hour(solver: &ScenarioSolver, levels: &[f64]) -> Result<LevelHour, SolveError> {
    let p = solver.passive(false)?;
    let mut heat = Vec::with_capacity(levels.len());
    let mut cool = Vec::with_capacity(levels.len());
    for &w in levels {
        heat.push(if p.pmv < -w {
            Some((&solver.at_pmv(-w, false)?).into())
        } else {
            None
        });
        cool.push(if p.pmv > w {
            Some((&solver.at_pmv(w, false)?).into())
        } else {
            None
        });
    }
    Ok(LevelHour {
        passive: (&p).into(),
        passive_pmv: p.pmv,
        heat,
        cool,
    })
}

/// One window's annual means.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowPoint {
    pub pmv_min: f64,
    pub pmv_max: f64,
    pub mean_power_w: f64,
    pub mean_ppd_pct: f64,
}

/// The Sec. 4.3 means of every window (−levels[i], +levels[j]) for a
/// family's COP; hours without states (`None`) are left out of all.
pub fn window_points(
    scenarios: &[StudyScenario],
    hours: &[Option<LevelHour>],
    levels: &[f64],
    family: &FamilyRef,
) -> Vec<WindowPoint> {
    let mut out = Vec::with_capacity(levels.len() * levels.len());
    for (i, &a) in levels.iter().enumerate() {
        for (j, &b) in levels.iter().enumerate() {
            let mut p = MonthlyMean::default();
            let mut d = MonthlyMean::default();
            for (s, h) in scenarios.iter().zip(hours) {
                let Some(h) = h else { continue };
                let l = h.heat[i].or(h.cool[j]).unwrap_or(h.passive);
                p.add(
                    s.month,
                    family.cop.electric_power_w(l.q_hvac_w, l.t_cab_c - s.scenario.t_amb_c),
                );
                d.add(s.month, l.ppd);
            }
            out.push(WindowPoint {
                pmv_min: -a,
                pmv_max: b,
                mean_power_w: p.annual(),
                mean_ppd_pct: d.annual(),
            });
        }
    }
    out
}

/// The lower convex hull of (PPD, power) points sorted by rising PPD: the
/// power reachable at each PPD by mixing two windows (running one in a
/// share θ of the hours, the other in the rest, gives θ·P_A + (1−θ)·P_B
/// and the same for the PPD, the Sec. 4.3 means being linear). Linear
/// interpolation on it never rises when points are added, unlike on the
/// staircase of non-dominated points.
pub fn lower_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut h: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for &p in points {
        while h.len() >= 2 {
            let (a, b) = (h[h.len() - 2], h[h.len() - 1]);
            // Drop b if it lies on or above the chord a–p.
            if (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0) <= 0.0 {
                h.pop();
            } else {
                break;
            }
        }
        h.push(p);
    }
    h
}

/// The non-dominated points, by rising PPD.
pub fn front(points: &[WindowPoint]) -> Vec<WindowPoint> {
    let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p.mean_ppd_pct, p.mean_power_w)).collect();
    front_indices(&pairs).into_iter().map(|i| points[i]).collect()
}

/// Power on a front (by rising PPD) at `ppd`: interpolated, or the end
/// point beyond it (`true`).
pub fn front_power(front: &[(f64, f64)], ppd: f64) -> (f64, bool) {
    match power_at_ppd(front, ppd) {
        Some(p) => (p, false),
        None if front.last().is_some_and(|l| ppd > l.0) => (front.last().map_or(f64::NAN, |l| l.1), true),
        None => (front.first().map_or(f64::NAN, |f| f.1), true),
    }
}

/// A front as the lower convex hull of its points, the (PPD, power) pairs
/// the savings interpolate on ([`lower_hull`]).
pub fn hull(front: &[WindowPoint]) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = front.iter().map(|p| (p.mean_ppd_pct, p.mean_power_w)).collect();
    lower_hull(&pts)
}

/// Power over a front at the same PPD (%); NaN beyond the front.
pub fn excess_over_front_pct(front: &[WindowPoint], p_w: f64, ppd: f64) -> f64 {
    power_at_ppd(&hull(front), ppd).map_or(f64::NAN, |f| 100.0 * (p_w / f - 1.0))
}

/// Window points by family.
pub type FamilyPoints = Vec<(Family, Vec<WindowPoint>)>;

/// The front over every window for each family: the grid of windows on
/// the bus without panels, and for +RH also the family's own points.
pub fn fronts(
    r: &StudyResults,
    fams: &[FamilyRef],
    level_hours: &[Option<LevelHour>],
    levels: &[f64],
) -> (FamilyPoints, Vec<Vec<WindowPoint>>) {
    let grid: FamilyPoints = fams
        .iter()
        .filter(|f| !f.radiant)
        .map(|f| (f.family, window_points(&r.set.scenarios, level_hours, levels, f)))
        .collect();
    let fronts = fams
        .iter()
        .map(|f| {
            let base = match f.family {
                Family::PtcAc | Family::PtcAcRh => Family::PtcAc,
                Family::HpAc | Family::HpAcRh => Family::HpAc,
            };
            let mut pts: Vec<WindowPoint> = grid
                .iter()
                .filter(|g| g.0 == base)
                .flat_map(|g| g.1.iter().copied())
                .collect();
            if f.radiant {
                pts.extend(r.points.iter().filter(|p| p.family == f.family).map(|p| WindowPoint {
                    pmv_min: -p.half_width,
                    pmv_max: p.half_width,
                    mean_power_w: p.mean_power_w,
                    mean_ppd_pct: p.mean_ppd_pct,
                }));
            }
            front(&pts)
        })
        .collect();
    (grid, fronts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::model::{BusModel, Scenario};

    #[test]
    fn hull_drops_points_above_the_chord() {
        let pts = [(5.0, 10.0), (6.0, 9.5), (7.0, 7.0), (8.0, 6.5), (10.0, 3.0)];
        // (6, 9.5) lies above the chord (5, 10)–(7, 7); (8, 6.5) above (7, 7)–(10, 3).
        assert_eq!(lower_hull(&pts), vec![(5.0, 10.0), (7.0, 7.0), (10.0, 3.0)]);
        assert_eq!(lower_hull(&pts[..1]), vec![(5.0, 10.0)]);
    }

    #[test]
    fn a_window_assembles_like_the_solver() {
        let m = BusModel::bundled().with_radiant_heaters(0.0, 70.0).unwrap();
        let levels = [0.0, 0.3, 1.0];
        for t in [-5.0, 12.0, 30.0] {
            let sc = Scenario {
                t_amb_c: t,
                dni_w_m2: if t > 20.0 { 600.0 } else { 0.0 },
                dhi_w_m2: 100.0,
                sun_altitude_deg: 40.0,
                passengers: 30.0,
                door_open_frac: 0.1,
                zeta_sh: 0.4,
            };
            let sv = ScenarioSolver::new(&m, &sc).unwrap();
            let h = level_hour(&sv, &levels).unwrap();
            for (i, &a) in levels.iter().enumerate() {
                for (j, &b) in levels.iter().enumerate() {
                    let w = crate::solver::PmvWindow::new(-a, b).unwrap();
                    let direct = sv.min_power(w, crate::solver::RadiantChoice::Off, true).unwrap().best;
                    let l = h.heat[i].or(h.cool[j]).unwrap_or(h.passive);
                    assert!((l.q_hvac_w - direct.q_hvac_w).abs() < 1e-6, "T {t} [-{a}, {b}]");
                    assert!((l.ppd - direct.ppd).abs() < 1e-9);
                }
            }
        }
    }
}
