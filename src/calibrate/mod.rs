//! Calibration: the bus model fitted to what an operator has recorded, so
//! that the product's numbers are the operator's bus, not the paper's
//! (`hvac-setpoint calibrate`).
//!
//! From an aggregate record (fleet telematics: periods of mean ambient
//! temperature and HVAC energy, [`aggregates`]) under the controller the
//! buses run today (a baseline of `config/baselines.toml`): an energy
//! signature on the steady-state model ([`signature`]), fitted by least
//! squares over a few bounded scale factors of the bus file ([`params`],
//! [`fit`]), held against periods left out of the fit ([`metrics`]), and
//! written as a bus file like any other ([`bus_file`]) with a report
//! ([`report`]). [`synthetic`] makes records from a known bus, for the
//! tests, the benchmark and the documentation's example.
//!
//! From a time-series record (candump logs, [`logs`]): hourly windows in
//! which the cabin held steady, each modelled by the steady state at the
//! window's mean conditions and its measured cabin temperature
//! ([`quasi_steady`], which says why this and not output error on the
//! dynamic model), with what the interior mass and the shells store from
//! the dynamic bus's reservoirs driven by the measured cabin temperature
//! ([`reservoirs`]), fitted by the same least squares, and scored on the
//! last days of the record, held out. [`plot`] draws either record's
//! residuals against time and ambient temperature.

pub mod aggregates;
pub mod bus_file;
pub mod fit;
pub mod logs;
pub mod metrics;
pub mod params;
pub mod plot;
pub mod quasi_steady;
pub mod report;
pub mod reservoirs;
pub mod signature;
pub mod synthetic;

use std::time::Instant;

use crate::baseline::Baseline;
use crate::physics::config::BusConfig;
use crate::physics::ghi::GhiDecomposition;

use aggregates::Period;
use fit::Fit;
use metrics::Metrics;
use params::Param;

/// ASSUMPTION: an energy signature needs its ambient temperatures to span
/// at least 5 K over the fitted periods; below that the record holds one
/// operating point, which any one parameter could fit, and none is
/// identifiable.
pub const MIN_T_AMB_SPAN_K: f64 = 5.0;
/// Fewest periods the fit accepts.
pub const MIN_FIT_PERIODS: usize = 8;

/// Everything a calibration gives.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub fit: Fit,
    /// On the fitted periods and on the held-out ones.
    pub fit_metrics: Option<Metrics>,
    pub holdout: Option<Metrics>,
    pub fitted_periods: usize,
    pub holdout_periods: usize,
    /// Hours per period (the mean), which names Guideline 14's thresholds.
    pub mean_period_h: f64,
    pub absent_columns: Vec<&'static str>,
    pub seconds: f64,
    /// (index, measured, model) of every period with the calibrated bus.
    pub per_period: Vec<(usize, f64, f64, bool)>,
    /// (start in h from the first period's, mean ambient °C) of every
    /// period, in the order of `per_period` (the residual plots' axes).
    pub period_axes: Vec<(f64, f64)>,
    /// What a period's model is (for the reports).
    pub model: &'static str,
    /// Held-out cabin-temperature RMSE (K), where the record has it.
    pub t_cab_rmse_k: Option<f64>,
    /// What else the reports say about the record (windows left out).
    pub notes: Vec<String>,
}

/// The aggregate record's model, in the reports.
pub const SIGNATURE_MODEL: &str =
    "energy signature: the baseline controller's steady-state power at each period's mean conditions × hours";
/// The time series' model, in the reports.
pub const QUASI_STEADY_MODEL: &str = "quasi-stationary windows: the steady state at each steady hour's mean conditions and measured cabin temperature × hours";

/// Which periods are held out: every `every`-th (the 5th, 10th, … with 5),
/// so that every season is in both; none with `every` 0.
pub fn split(n: usize, every: usize) -> (Vec<usize>, Vec<usize>) {
    (0..n).partition(|i| every == 0 || (i + 1) % every != 0)
}

/// Calibrate from aggregates.
pub fn calibrate_aggregates(
    prior: &BusConfig,
    baseline: &Baseline,
    ghi: &GhiDecomposition,
    periods: &[Period],
    holdout_every: usize,
) -> Result<Calibration, String> {
    let t0 = Instant::now();
    let sig = signature::Signature::new(prior, baseline, ghi, periods)?;
    let (fitted, held) = split(periods.len(), holdout_every);
    if fitted.len() < MIN_FIT_PERIODS {
        return Err(format!(
            "{} periods to fit (after holding out every {holdout_every}th): at least {MIN_FIT_PERIODS} needed",
            fitted.len()
        ));
    }
    let y: Vec<f64> = fitted.iter().map(|&i| periods[i].hvac_kwh).collect();
    let (lo, hi) = fitted.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &i| {
        (lo.min(periods[i].t_amb_c), hi.max(periods[i].t_amb_c))
    });
    let mut known: Vec<(Param, String)> = Vec::new();
    if hi - lo < MIN_T_AMB_SPAN_K {
        for p in Param::ALL {
            known.push((
                p,
                format!(
                    "too little variation: the fitted periods' t_amb_c spans {:.1} K (at least {MIN_T_AMB_SPAN_K} K needed)",
                    hi - lo
                ),
            ));
        }
    }
    let fit = fit::fit(&sig, &fitted, &y, &known)?;
    let all: Vec<usize> = (0..periods.len()).collect();
    let model = sig.energies_kwh(&fit.scales, &all)?;
    let pick = |idx: &[usize]| -> (Vec<f64>, Vec<f64>) { idx.iter().map(|&i| (periods[i].hvac_kwh, model[i])).unzip() };
    let (fy, fm) = pick(&fitted);
    let (hy, hm) = pick(&held);
    let absent_columns = [
        ("passengers", periods[0].passengers.is_none()),
        ("door_frac", periods[0].door_frac.is_none()),
        ("ghi_w_m2", periods[0].ghi_w_m2.is_none()),
    ]
    .into_iter()
    .filter_map(|(n, a)| a.then_some(n))
    .collect();
    Ok(Calibration {
        fit_metrics: metrics::metrics(&fy, &fm, fit.p),
        holdout: metrics::metrics(&hy, &hm, fit.p),
        fitted_periods: fitted.len(),
        holdout_periods: held.len(),
        mean_period_h: periods.iter().map(|p| p.hours).sum::<f64>() / periods.len() as f64,
        absent_columns,
        seconds: t0.elapsed().as_secs_f64(),
        per_period: (0..periods.len())
            .map(|i| (i, periods[i].hvac_kwh, model[i], held.contains(&i)))
            .collect(),
        period_axes: periods
            .iter()
            .map(|p| {
                let h = (p.start - periods[0].start).num_seconds() as f64 / 3600.0;
                (h, p.t_amb_c)
            })
            .collect(),
        fit,
        model: SIGNATURE_MODEL,
        t_cab_rmse_k: None,
        notes: Vec::new(),
    })
}

/// Fewest steady windows the time-series fit accepts.
pub const MIN_FIT_WINDOWS: usize = 8;

/// A time-series record ready to fit: its steady windows, the model of
/// them, which are fitted and which held out, the fitted windows' measured
/// energies (kWh) and the parameters known beforehand not to be
/// identifiable.
pub struct LogsProblem {
    pub steady: Vec<logs::Window>,
    pub model: quasi_steady::QuasiSteady,
    pub fitted: Vec<usize>,
    pub held: Vec<usize>,
    pub y_kwh: Vec<f64>,
    pub known: Vec<(Param, String)>,
    /// Windows left out, by reason.
    pub left_out: std::collections::BTreeMap<&'static str, usize>,
}

/// The steady windows of `windows` (in time order) modelled, the last
/// `holdout_days` days held out.
pub fn logs_problem(
    prior: &BusConfig,
    ghi: &GhiDecomposition,
    windows: &[logs::Window],
    holdout_days: f64,
) -> Result<LogsProblem, String> {
    let mut left_out: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let base =
        crate::physics::model::BusModel::new(prior.clone()).map_err(|e| format!("the bus cannot be built: {e}"))?;
    let series = prior.dynamic.is_some().then(|| {
        let month = |t_s: f64| chrono::DateTime::from_timestamp(t_s as i64, 0).map(|t| chrono::Datelike::month(&t));
        reservoirs::Series::new(windows.iter().flat_map(|w| w.minutes.iter()), ghi, |t_s| {
            base.zeta_sh(month(t_s))
        })
    });
    let spinning = |w: &logs::Window| {
        series.as_ref().is_some_and(|s| {
            w.minutes
                .first()
                .and_then(|m| s.index_of(m.start_s))
                .is_none_or(|k| s.since_start_s(k) < reservoirs::SPIN_UP_S)
        })
    };
    let steady: Vec<logs::Window> = windows
        .iter()
        .filter(|w| {
            let why = quasi_steady::unsteady_reason(w).or_else(|| {
                spinning(w).then_some("the reservoirs were not yet known (the first 2 h of the record or after a gap)")
            });
            match why {
                Some(why) => {
                    *left_out.entry(why).or_default() += 1;
                    false
                }
                None => true,
            }
        })
        .cloned()
        .collect();
    let end_s = windows
        .iter()
        .map(|w| w.start_s + w.hours * 3600.0)
        .fold(f64::MIN, f64::max);
    let cut_s = end_s - holdout_days * 86_400.0;
    let (fitted, held): (Vec<usize>, Vec<usize>) = (0..steady.len()).partition(|&i| steady[i].start_s < cut_s);
    if fitted.len() < MIN_FIT_WINDOWS {
        return Err(format!(
            "{} steady windows to fit (of {} read, after holding out the last {holdout_days} days): at least {MIN_FIT_WINDOWS} needed; left out: {}",
            fitted.len(),
            windows.len(),
            left_out
                .iter()
                .map(|(why, n)| format!("{n} ({why})"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let model = quasi_steady::QuasiSteady::new(prior, ghi, &steady, series)?;
    let y_kwh: Vec<f64> = fitted
        .iter()
        .map(|&i| steady[i].p_hvac_w * steady[i].hours / 1000.0)
        .collect();
    let mut known: Vec<(Param, String)> = Vec::new();
    let (lo, hi) = fitted.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &i| {
        (lo.min(steady[i].t_amb_c), hi.max(steady[i].t_amb_c))
    });
    if hi - lo < MIN_T_AMB_SPAN_K {
        for p in Param::ALL {
            known.push((
                p,
                format!(
                    "too little variation: the fitted windows' t_amb_c spans {:.1} K (at least {MIN_T_AMB_SPAN_K} K needed)",
                    hi - lo
                ),
            ));
        }
    }
    Ok(LogsProblem {
        steady,
        model,
        fitted,
        held,
        y_kwh,
        known,
        left_out,
    })
}

/// Calibrate from a time-series record read into `windows` (in time
/// order), the last `holdout_days` days held out.
pub fn calibrate_logs(
    prior: &BusConfig,
    ghi: &GhiDecomposition,
    windows: &[logs::Window],
    holdout_days: f64,
) -> Result<Calibration, String> {
    let t0 = Instant::now();
    let LogsProblem {
        steady,
        model,
        fitted,
        held,
        y_kwh: y,
        known,
        left_out,
    } = logs_problem(prior, ghi, windows, holdout_days)?;
    let fit = fit::fit(&model, &fitted, &y, &known)?;
    let all: Vec<usize> = (0..steady.len()).collect();
    let e_model = fit::EnergyModel::energies_kwh(&model, &fit.scales, &all)?;
    let measured = |i: usize| steady[i].p_hvac_w * steady[i].hours / 1000.0;
    let pick = |idx: &[usize]| -> (Vec<f64>, Vec<f64>) { idx.iter().map(|&i| (measured(i), e_model[i])).unzip() };
    let (fy, fm) = pick(&fitted);
    let (hy, hm) = pick(&held);
    let mut sq = 0.0;
    for &i in &held {
        let t = model.t_cab_for_power_c(&fit.scales, i, steady[i].p_hvac_w)?;
        sq += (t - steady[i].t_cab_c).powi(2);
    }
    let t_cab_rmse_k = (!held.is_empty()).then(|| (sq / held.len() as f64).sqrt());
    let mut absent_columns = Vec::new();
    for (name, absent) in [
        ("passengers", steady.iter().all(|w| w.passengers.is_none())),
        ("door_frac", steady.iter().all(|w| w.door_frac.is_none())),
        ("ghi_w_m2", steady.iter().all(|w| w.ghi_w_m2.is_none())),
    ] {
        if absent {
            absent_columns.push(name);
        }
    }
    let mut notes = vec![format!(
        "{} windows of {:.2} h read, {} steady; the last {holdout_days} days held out",
        windows.len(),
        windows.first().map_or(0.0, |w| w.hours),
        steady.len()
    )];
    for (why, n) in &left_out {
        notes.push(format!("{n} windows left out: {why}"));
    }
    Ok(Calibration {
        fit_metrics: metrics::metrics(&fy, &fm, fit.p),
        holdout: metrics::metrics(&hy, &hm, fit.p),
        fitted_periods: fitted.len(),
        holdout_periods: held.len(),
        mean_period_h: steady.iter().map(|w| w.hours).sum::<f64>() / steady.len() as f64,
        absent_columns,
        seconds: t0.elapsed().as_secs_f64(),
        per_period: (0..steady.len())
            .map(|i| (i, measured(i), e_model[i], held.contains(&i)))
            .collect(),
        period_axes: steady
            .iter()
            .map(|w| ((w.start_s - steady[0].start_s) / 3600.0, w.t_amb_c))
            .collect(),
        fit,
        model: QUASI_STEADY_MODEL,
        t_cab_rmse_k,
        notes,
    })
}
