//! The paper's time-scale claim, tested over a year: every service day of
//! a weather year run closed loop through the dynamic bus, per policy,
//! against the steady state's prediction for the same hours and the same
//! policy.
//!
//! The steady state is the study's: each service hour at its mean
//! passengers and door fraction, the cabin held at the policy's setpoints
//! ([`crate::baseline::hold`]: heating setpoint when the passive cabin is
//! colder, cooling setpoint when warmer, passive between), the daemon
//! policy's setpoints being the table's at the hour's mean inputs. The
//! dynamic run sees the same hours ([`ServiceDay`]): the doors opening at
//! every stop, the unit's PI, the masses warming up from a bus soaked
//! overnight at the first hour's ambient temperature (the cold start at
//! pull-out), the daemon's own pipeline with its filters and rate limit.
//! What differs between the two is what the dynamics do, and the first
//! hour's share of it is reported on its own.
//!
//! Both are priced by the same unit ([`electric_w`]: its COP, and its
//! capacity where it falls short). Days are independent (each starts
//! soaked), so they run side by side on all cores, in a fixed order.

use rayon::prelude::*;
use serde::Serialize;

use super::daemon_policy::Daemon;
use crate::baseline::{SetpointCurve, hold};
use crate::daemon::config::DaemonConfig;
use crate::dynamic::policy::{Curve, Panels};
use crate::dynamic::run::{DynamicBus, Policy, RunOptions, Start, Summary, electric_w, simulate};
use crate::dynamic::service::{ServiceDay, days};
use crate::solver::ScenarioSolver;
use crate::study::scenarios::StudyScenario;
use crate::table::{Table, TableInputs};

/// A policy of the yearly comparison.
#[derive(Debug, Clone)]
pub enum YearPolicyKind {
    /// The daemon's pipeline on the table (dynamic); the table at the
    /// hour's mean inputs (steady state).
    Daemon,
    /// A setpoint curve of the ambient temperature (a baseline).
    Curve { curve: SetpointCurve, panels: Panels },
}

#[derive(Debug, Clone)]
pub struct YearPolicy {
    pub name: String,
    pub kind: YearPolicyKind,
}

/// The daemon's inputs, for [`YearPolicyKind::Daemon`].
pub struct DaemonInputs<'a> {
    pub config: &'a DaemonConfig,
    pub table: &'a Table,
}

/// Energy and comfort over the hours compared.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Figures {
    pub energy_kwh: f64,
    /// Hours with the mean PMV outside the window.
    pub outside_window_h: f64,
    /// ∫ the PMV's distance outside the window dt (PMV·h).
    pub pmv_hours_outside: f64,
}

/// One policy's year.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PolicyYear {
    pub policy: String,
    pub days: usize,
    pub hours: usize,
    pub steady: Figures,
    pub dynamic: Figures,
    /// The dynamic run's energy in the first hour of each day, summed.
    pub dynamic_first_hour_kwh: f64,
    /// The steady state's energy in the same first hours.
    pub steady_first_hour_kwh: f64,
    /// The dynamic run's PMV-outside hours within the first hour of each
    /// day.
    pub dynamic_first_hour_outside_h: f64,
    /// Mean over the days of the time from pull-out to the window (min),
    /// over the days that reach it.
    pub mean_time_to_window_min: Option<f64>,
    /// Days that never reached the window.
    pub days_never_in_window: usize,
    /// Hours whose steady state could not be solved (left out of the
    /// steady figures; the dynamic run goes through them).
    pub failed_hours: usize,
}

impl PolicyYear {
    /// (dynamic − steady) / steady energy (%).
    pub fn dynamic_excess_pct(&self) -> f64 {
        100.0 * (self.dynamic.energy_kwh - self.steady.energy_kwh) / self.steady.energy_kwh.max(1e-9)
    }
}

/// A policy's steady state in one hour: electric power (W) and PMV.
fn steady_hour(
    bus: &DynamicBus,
    p: &YearPolicy,
    daemon: Option<&DaemonInputs>,
    window_index: usize,
    s: &StudyScenario,
) -> Result<(f64, f64), String> {
    let model = bus.model;
    let sc = &s.scenario;
    let sv = ScenarioSolver::new(model, sc).map_err(|e| e.to_string())?;
    let has_panels = model.has_radiant_heaters();
    let (heat_c, cool_c, panels) = match &p.kind {
        YearPolicyKind::Curve { curve, panels } => {
            let (h, c) = curve.setpoints_c(sc.t_amb_c);
            (h, c, has_panels && *panels != Panels::Never)
        }
        YearPolicyKind::Daemon => {
            let d = daemon.ok_or("the daemon policy needs the daemon's config and table")?;
            let ghi = crate::dynamic::service::ghi_w_m2(sc);
            let sp = d.table.query(
                &TableInputs::new(sc.t_amb_c, ghi, sc.passengers, sc.door_open_frac),
                window_index,
            );
            (sp.heating_setpoint_c, sp.cooling_setpoint_c, has_panels && sp.rh_on)
        }
    };
    let st = hold(&sv, heat_c, cool_c, panels).map_err(|e| e.to_string())?;
    let p_w = electric_w(bus.hvac, st.q_hvac_w, st.t_cab_c - sc.t_amb_c, sc.t_amb_c) + st.p_rh_w;
    Ok((p_w, st.pmv))
}

fn policy_for(p: &YearPolicy, daemon: Option<&DaemonInputs>) -> Result<Box<dyn Policy>, String> {
    Ok(match &p.kind {
        YearPolicyKind::Curve { curve, panels } => Box::new(Curve {
            curve: curve.clone(),
            panels: *panels,
        }),
        YearPolicyKind::Daemon => {
            let d = daemon.ok_or("the daemon policy needs the daemon's config and table")?;
            Box::new(Daemon::new(d.config.clone(), d.table.clone())?)
        }
    })
}

/// One day of one policy: the dynamic summary, and per hour the steady
/// state's (power W, PMV) or the error.
type DayResult = (Summary, Vec<Result<(f64, f64), String>>);

/// Run every `day_stride`-th service day of `hours` under each policy.
pub fn run_year(
    bus: &DynamicBus,
    hours: &[StudyScenario],
    policies: &[YearPolicy],
    daemon: Option<&DaemonInputs>,
    day_stride: usize,
) -> Result<Vec<PolicyYear>, String> {
    let window_index = match daemon {
        Some(d) => d.table.window_index(&d.config.window).map_err(|e| e.to_string())?,
        None => 0,
    };
    let all_days = days(hours);
    let chosen: Vec<&[StudyScenario]> = all_days.into_iter().step_by(day_stride.max(1)).collect();
    let w = bus.window;
    let outside = |pmv: f64| {
        if pmv < w.min {
            w.min - pmv
        } else if pmv > w.max {
            pmv - w.max
        } else {
            0.0
        }
    };
    let mut out = Vec::with_capacity(policies.len());
    for p in policies {
        let results: Vec<Result<DayResult, String>> = chosen
            .par_iter()
            .map(|day| {
                let steady: Vec<_> = day
                    .iter()
                    .map(|s| steady_hour(bus, p, daemon, window_index, s))
                    .collect();
                let mut policy = policy_for(p, daemon)?;
                let run = simulate(
                    bus,
                    &mut ServiceDay { hours: day },
                    policy.as_mut(),
                    Start::Soaked,
                    RunOptions {
                        duration_s: day.len() as f64 * 3600.0,
                        ..RunOptions::default()
                    },
                )
                .map_err(|e| format!("{} on {}: {e}", p.name, day[0].local.date()))?;
                Ok((run.summary, steady))
            })
            .collect();
        let mut y = PolicyYear {
            policy: p.name.clone(),
            days: chosen.len(),
            hours: chosen.iter().map(|d| d.len()).sum(),
            steady: Figures::default(),
            dynamic: Figures::default(),
            dynamic_first_hour_kwh: 0.0,
            steady_first_hour_kwh: 0.0,
            dynamic_first_hour_outside_h: 0.0,
            mean_time_to_window_min: None,
            days_never_in_window: 0,
            failed_hours: 0,
        };
        let (mut ttw_sum, mut ttw_n) = (0.0, 0usize);
        for r in results {
            let (dynamic, steady) = r?;
            y.dynamic.energy_kwh += dynamic.energy_kwh;
            y.dynamic.outside_window_h += dynamic.outside_window_h;
            y.dynamic.pmv_hours_outside += dynamic.pmv_hours_outside;
            y.dynamic_first_hour_kwh += dynamic.first_hour_kwh;
            y.dynamic_first_hour_outside_h += dynamic.first_hour_outside_window_h;
            match dynamic.time_to_window_min {
                Some(m) => {
                    ttw_sum += m;
                    ttw_n += 1;
                }
                None => y.days_never_in_window += 1,
            }
            for (i, h) in steady.iter().enumerate() {
                match h {
                    Ok((p_w, pmv)) => {
                        let e_kwh = p_w / 1000.0;
                        y.steady.energy_kwh += e_kwh;
                        if i == 0 {
                            y.steady_first_hour_kwh += e_kwh;
                        }
                        let o = outside(*pmv);
                        if o > 0.0 {
                            y.steady.outside_window_h += 1.0;
                            y.steady.pmv_hours_outside += o;
                        }
                    }
                    Err(_) => y.failed_hours += 1,
                }
            }
        }
        y.mean_time_to_window_min = (ttw_n > 0).then(|| ttw_sum / ttw_n as f64);
        out.push(y);
    }
    Ok(out)
}

/// Saving of `policy` against `baseline` (%), steady and dynamic.
pub fn savings_pct(baseline: &PolicyYear, policy: &PolicyYear) -> (f64, f64) {
    let pct = |b: f64, p: f64| 100.0 * (b - p) / b.max(1e-9);
    (
        pct(baseline.steady.energy_kwh, policy.steady.energy_kwh),
        pct(baseline.dynamic.energy_kwh, policy.dynamic.energy_kwh),
    )
}
