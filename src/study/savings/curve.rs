//! A setpoint curve for controllers that take only a curve, T_set =
//! f(T_amb), derived from the year's hourly optimal states (the paper's
//! Sec. 6 outlook: "extract the pairs of cabin and ambient temperature
//! values from the corresponding simulation results ... to construct a
//! reference temperature profile"). `hvac-setpoint curve` and the study's
//! side-by-side use it.
//!
//! For a comfort window [Ψ_min, Ψ_max] every hour of the year has a
//! passive state and two optimal setpoints: the cabin temperature at PMV =
//! Ψ_min (the heating setpoint) and at PMV = Ψ_max (the cooling setpoint,
//! eq. 25). The hours are put into bins by ambient temperature, one per
//! breakpoint (the nearest), and each bin gets one heating and one cooling
//! setpoint:
//!
//! - the heating setpoint is the lowest h for which the hours the optimum
//!   heats (passive PMV below Ψ_min) reach, on average, PMV ≥ Ψ_min when
//!   the cabin is held at h (an hour whose passive cabin is warmer than h
//!   keeps its passive PMV);
//! - the cooling setpoint is the highest c for which the hours the optimum
//!   cools reach, on average, PMV ≤ Ψ_max;
//! - a bin without heating (cooling) hours gets the lowest heating
//!   (highest cooling) setpoint of its hours, which heats (cools) none of
//!   them.
//!
//! At a fixed cabin temperature the heat does not depend on the COP, and
//! the electric energy rises with the heating setpoint and falls with the
//! cooling setpoint for any COP, so these are the least-energy setpoints
//! that keep the window's comfort on average over each bin, for PTC and
//! heat pump alike. Heating setpoints are rounded up and cooling setpoints
//! down to 0.01 K, so the rounded curve still meets the averages. Where a
//! bin's heating setpoint would exceed its cooling setpoint (never in the
//! bundled year), the cooling setpoint is raised to it and the bin is
//! flagged. Between breakpoints the curve is linear, beyond them held,
//! as the daemon's `[fallback] curve` applies it.

use std::fmt::Write as _;

use rayon::prelude::*;
use serde::Serialize;

use crate::baseline::SetpointCurve;
use crate::physics::model::BusModel;
use crate::solver::{PmvWindow, ScenarioSolver, SolveError, State};
use crate::study::scenarios::StudyScenario;

/// One hour of the year at the comfort window.
#[derive(Debug, Clone)]
pub struct WindowHour {
    pub passive: State,
    /// The cabin temperature at PMV = Ψ_min and at PMV = Ψ_max (°C).
    pub heating_setpoint_c: f64,
    pub cooling_setpoint_c: f64,
    /// The minimum-power state within the window (panels off).
    pub optimum: State,
}

/// The hour's states at `window` with the panels off; `solver` is the
/// hour's solver on the bus without panels.
pub fn window_hour(solver: &ScenarioSolver, window: PmvWindow) -> Result<WindowHour, SolveError> {
    let passive = solver.passive(false)?;
    let heat = solver.at_pmv(window.min, false)?;
    let cool = solver.at_pmv(window.max, false)?;
    let optimum = if passive.pmv < window.min {
        heat
    } else if passive.pmv > window.max {
        cool
    } else {
        passive
    };
    Ok(WindowHour {
        passive,
        heating_setpoint_c: heat.t_cab_c,
        cooling_setpoint_c: cool.t_cab_c,
        optimum,
    })
}

/// One ambient bin of the derived curve.
#[derive(Debug, Clone, Serialize)]
pub struct CurveBin {
    pub t_amb_c: f64,
    pub hours: usize,
    /// Hours the optimum heats / cools.
    pub heating_hours: usize,
    pub cooling_hours: usize,
    pub heating_setpoint_c: f64,
    pub cooling_setpoint_c: f64,
    /// The heating setpoint exceeded the cooling setpoint; the cooling
    /// setpoint was raised to it.
    pub clash: bool,
}

/// A derived curve and how it was obtained.
#[derive(Debug, Clone, Serialize)]
pub struct DerivedCurve {
    pub window_name: String,
    pub pmv_min: f64,
    pub pmv_max: f64,
    pub bins: Vec<CurveBin>,
    /// Hours without states (failed solves), left out.
    pub skipped_hours: usize,
}

impl DerivedCurve {
    /// The curve as the daemon applies it (bins with hours only).
    pub fn curve(&self) -> SetpointCurve {
        SetpointCurve {
            rows: self
                .bins
                .iter()
                .map(|b| [b.t_amb_c, b.heating_setpoint_c, b.cooling_setpoint_c])
                .collect(),
        }
    }

    /// `t_amb_c,heating_setpoint_c,cooling_setpoint_c`, one row per bin.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t_amb_c,heating_setpoint_c,cooling_setpoint_c\n");
        for b in &self.bins {
            let _ = writeln!(
                s,
                "{},{:.2},{:.2}",
                b.t_amb_c, b.heating_setpoint_c, b.cooling_setpoint_c
            );
        }
        s
    }

    /// A complete `[fallback]` table for the daemon's config: this curve,
    /// with `grace_s` and `unknown_ambient` kept from the daemon config the
    /// caller read (they are safety choices, not fitted). `provenance`
    /// lines become comments.
    pub fn to_fallback_toml(&self, provenance: &[String], grace_s: f64, unknown_ambient: [f64; 2]) -> String {
        let mut s = String::new();
        for line in provenance {
            let _ = writeln!(s, "# {line}");
        }
        let rows: Vec<String> = self
            .bins
            .iter()
            .map(|b| {
                format!(
                    "[{:.1}, {:.2}, {:.2}]",
                    b.t_amb_c, b.heating_setpoint_c, b.cooling_setpoint_c
                )
            })
            .collect();
        let _ = writeln!(s, "[fallback]");
        let _ = writeln!(s, "grace_s = {grace_s:?}");
        let _ = writeln!(s, "curve = [{}]", rows.join(", "));
        let _ = writeln!(
            s,
            "unknown_ambient = [{:?}, {:?}]",
            unknown_ambient[0], unknown_ambient[1]
        );
        s
    }
}

/// Index of the breakpoint nearest to `t` (ties to the lower).
fn nearest(breakpoints: &[f64], t: f64) -> usize {
    let i = breakpoints.partition_point(|&b| b < t);
    if i == 0 {
        0
    } else if i == breakpoints.len() || t - breakpoints[i - 1] <= breakpoints[i] - t {
        i - 1
    } else {
        i
    }
}

/// Bisection tolerance on a setpoint (K), well below the 0.01 K rounding.
const TOL_K: f64 = 1e-4;

/// Smallest x in [lo, hi] with `ok(x)`, for `ok` false below and true
/// above some point, given `ok(hi)`.
fn lowest(mut lo: f64, mut hi: f64, ok: impl Fn(f64) -> Result<bool, SolveError>) -> Result<f64, SolveError> {
    if ok(lo)? {
        return Ok(lo);
    }
    while hi - lo > TOL_K {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

/// Mean PMV of the hours `idx` with the cabin held at `t_c` where the
/// passive cabin is colder (`heat`) or warmer (`!heat`) than `t_c`.
fn mean_pmv(
    solvers: &[ScenarioSolver],
    hours: &[&WindowHour],
    idx: &[usize],
    t_c: f64,
    heat: bool,
) -> Result<f64, SolveError> {
    let mut sum = 0.0;
    for &i in idx {
        let p = &hours[i].passive;
        let held = if heat { p.t_cab_c < t_c } else { p.t_cab_c > t_c };
        sum += if held {
            solvers[i].at_t_cab(t_c, false)?.pmv
        } else {
            p.pmv
        };
    }
    Ok(sum / idx.len() as f64)
}

/// Derive the curve for `window` from the hours' states (`hours[k]` for
/// `scenarios[k]`, `None` where a solve failed) on the bus without panels
/// `model`, with one bin per ambient breakpoint that has hours.
pub fn derive(
    model: &BusModel,
    scenarios: &[StudyScenario],
    hours: &[Option<WindowHour>],
    window_name: &str,
    window: PmvWindow,
    breakpoints: &[f64],
) -> Result<DerivedCurve, SolveError> {
    assert!(!breakpoints.is_empty(), "at least one breakpoint");
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); breakpoints.len()];
    for (k, (s, h)) in scenarios.iter().zip(hours).enumerate() {
        if h.is_some() {
            members[nearest(breakpoints, s.scenario.t_amb_c)].push(k);
        }
    }
    let skipped_hours = hours.iter().filter(|h| h.is_none()).count();
    let bins: Vec<Result<Option<CurveBin>, SolveError>> = members
        .par_iter()
        .enumerate()
        .map(|(b, ks)| {
            if ks.is_empty() {
                return Ok(None);
            }
            let hs: Vec<&WindowHour> = ks.iter().map(|&k| hours[k].as_ref().expect("filtered")).collect();
            let solvers = ks
                .iter()
                .map(|&k| ScenarioSolver::new(model, &scenarios[k].scenario))
                .collect::<Result<Vec<_>, _>>()?;
            let heat_idx: Vec<usize> = (0..hs.len()).filter(|&i| hs[i].passive.pmv < window.min).collect();
            let cool_idx: Vec<usize> = (0..hs.len()).filter(|&i| hs[i].passive.pmv > window.max).collect();
            let min_h = hs.iter().map(|h| h.heating_setpoint_c).fold(f64::INFINITY, f64::min);
            let max_c = hs
                .iter()
                .map(|h| h.cooling_setpoint_c)
                .fold(f64::NEG_INFINITY, f64::max);
            let heating = if heat_idx.is_empty() {
                min_h
            } else {
                let hi = heat_idx.iter().map(|&i| hs[i].heating_setpoint_c).fold(min_h, f64::max);
                lowest(min_h, hi, |t| {
                    Ok(mean_pmv(&solvers, &hs, &heat_idx, t, true)? >= window.min)
                })?
            };
            let cooling = if cool_idx.is_empty() {
                max_c
            } else {
                let lo = cool_idx.iter().map(|&i| hs[i].cooling_setpoint_c).fold(max_c, f64::min);
                // Highest c with mean PMV ≤ Ψ_max: the lowest −c that is ok.
                -lowest(-max_c, -lo, |m| {
                    Ok(mean_pmv(&solvers, &hs, &cool_idx, -m, false)? <= window.max)
                })?
            };
            let heating = (heating * 100.0 - 1e-9).ceil() / 100.0;
            let cooling = (cooling * 100.0 + 1e-9).floor() / 100.0;
            let clash = heating > cooling;
            Ok(Some(CurveBin {
                t_amb_c: breakpoints[b],
                hours: hs.len(),
                heating_hours: heat_idx.len(),
                cooling_hours: cool_idx.len(),
                heating_setpoint_c: heating,
                cooling_setpoint_c: if clash { heating } else { cooling },
                clash,
            }))
        })
        .collect();
    let mut out = Vec::new();
    for b in bins {
        if let Some(b) = b? {
            out.push(b);
        }
    }
    Ok(DerivedCurve {
        window_name: window_name.to_string(),
        pmv_min: window.min,
        pmv_max: window.max,
        bins: out,
        skipped_hours,
    })
}

/// The comparison window's states of every scenario on `model` (a bus
/// without panels), on all cores, in order (`None` where a solve failed).
pub fn window_hours(model: &BusModel, scenarios: &[StudyScenario], window: PmvWindow) -> Vec<Option<WindowHour>> {
    scenarios
        .par_iter()
        .map(|s| {
            let sv = ScenarioSolver::new(model, &s.scenario).ok()?;
            window_hour(&sv, window).ok()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hours_go_to_the_nearest_breakpoint() {
        let b = [-5.0, 0.0, 2.5, 5.0];
        assert_eq!(nearest(&b, -20.0), 0);
        assert_eq!(nearest(&b, -2.5), 0);
        assert_eq!(nearest(&b, -2.4), 1);
        assert_eq!(nearest(&b, 1.3), 2);
        assert_eq!(nearest(&b, 3.75), 2);
        assert_eq!(nearest(&b, 40.0), 3);
    }

    #[test]
    fn bisection_finds_the_threshold() {
        let x = lowest(0.0, 10.0, |x| Ok(x >= 3.21)).unwrap();
        assert!((x - 3.21).abs() <= TOL_K, "{x}");
        assert_eq!(lowest(5.0, 10.0, |x| Ok(x >= 3.21)).unwrap(), 5.0);
    }
}
