//! The calibration report: the JSON of `calibrate --json` (parameters,
//! correlations, held-out metrics) and the Markdown of `--report`.

use serde_json::{Value, json};

use crate::calibrate::Calibration;
use crate::calibrate::metrics::{HOURLY, MONTHLY, Metrics};
use crate::calibrate::params::Param;

/// Which of Guideline 14's thresholds a record's periods fall under.
fn resolution(mean_period_h: f64) -> &'static str {
    if mean_period_h <= 1.0 + 1e-9 {
        "hourly"
    } else if mean_period_h >= 28.0 * 24.0 {
        "monthly"
    } else {
        "between hourly and monthly (held against the hourly thresholds, the looser)"
    }
}

fn metrics_json(m: &Option<Metrics>) -> Value {
    match m {
        Some(m) => json!({"n": m.n, "p": m.p, "cv_rmse_pct": m.cv_rmse_pct, "nmbe_pct": m.nmbe_pct}),
        None => json!({"n": null, "p": null, "cv_rmse_pct": null, "nmbe_pct": null}),
    }
}

/// The JSON report.
pub fn json(c: &Calibration, source: &str, controller: &str, bus: &str, out: Option<&str>) -> Value {
    let mut params = serde_json::Map::new();
    for pf in &c.fit.params {
        params.insert(
            pf.param.name().into(),
            json!({
                "estimate": pf.estimate,
                "std_error": pf.std_error,
                "identifiable": pf.identifiable,
                "reason": pf.reason,
                "prior": 1.0,
                "bounds": pf.param.bounds(),
                "keys": pf.param.keys(),
            }),
        );
    }
    let mut holdout = metrics_json(&c.holdout);
    holdout["t_cab_rmse_k"] = json!(c.t_cab_rmse_k);
    holdout["periods"] = json!(c.holdout_periods);
    json!({
        "source": source,
        "controller": controller,
        "bus": bus,
        "out": out,
        "model": c.model,
        "notes": c.notes,
        "periods": {"fitted": c.fitted_periods, "held_out": c.holdout_periods, "mean_hours": c.mean_period_h},
        "absent_columns": c.absent_columns,
        "parameters": params,
        "correlation": {"names": c.fit.correlation_names, "matrix": c.fit.correlation},
        "fit": metrics_json(&c.fit_metrics),
        "holdout": holdout,
        "thresholds": {
            "resolution": resolution(c.mean_period_h),
            "hourly": {"cv_rmse_pct": HOURLY.0, "nmbe_abs_pct": HOURLY.1},
            "monthly": {"cv_rmse_pct": MONTHLY.0, "nmbe_abs_pct": MONTHLY.1},
        },
        "rss_kwh2": c.fit.rss_kwh2,
        "model_evaluations": c.fit.evaluations,
        "seconds": c.seconds,
    })
}

fn fmt_metrics(m: &Option<Metrics>) -> String {
    match m {
        Some(m) => format!(
            "CV(RMSE) {:.2} %, NMBE {:+.2} % (n = {}, p = {})",
            m.cv_rmse_pct, m.nmbe_pct, m.n, m.p
        ),
        None => "not computable (no periods, or n ≤ p)".into(),
    }
}

/// The Markdown report.
pub fn markdown(c: &Calibration, source: &str, controller: &str, bus: &str) -> String {
    let mut s = format!(
        "# Calibration of {bus}\n\nFrom `{source}`: {} periods fitted, {} held out (mean period {:.1} h), \
         under the controller \"{controller}\". Model: {}.\n\n",
        c.fitted_periods, c.holdout_periods, c.mean_period_h, c.model
    );
    for n in &c.notes {
        s += &format!("- {n}\n");
    }
    if !c.notes.is_empty() {
        s += "\n";
    }
    if !c.absent_columns.is_empty() {
        s += &format!(
            "Columns absent (taken as 0 in every period): {}.\n\n",
            c.absent_columns.join(", ")
        );
    }
    s += "## Parameters\n\n| parameter | keys | estimate | std error | |\n|---|---|---|---|---|\n";
    for pf in &c.fit.params {
        let keys = pf.param.keys().join(", ");
        match (pf.estimate, pf.std_error) {
            (Some(e), Some(se)) => {
                s += &format!("| {} | {keys} | {e:.4} | {se:.4} | identifiable |\n", pf.param.name())
            }
            _ => {
                s += &format!(
                    "| {} | {keys} | — (prior 1 kept) | — | not identifiable: {} |\n",
                    pf.param.name(),
                    pf.reason.as_deref().unwrap_or("")
                )
            }
        }
    }
    if !c.fit.correlation_names.is_empty() {
        s += "\n## Correlation of the fitted parameters\n\n|  |";
        for n in &c.fit.correlation_names {
            s += &format!(" {n} |");
        }
        s += "\n|---|";
        s += &"---|".repeat(c.fit.correlation_names.len());
        s += "\n";
        for (n, row) in c.fit.correlation_names.iter().zip(&c.fit.correlation) {
            s += &format!("| {n} |");
            for v in row {
                s += &format!(" {v:+.3} |");
            }
            s += "\n";
        }
    }
    s += &format!(
        "\n## Fit metrics (ASHRAE Guideline 14, degrees of freedom n − p)\n\n\
         - held-out periods: {}{}\n- fitted periods: {}\n\n\
         Thresholds: hourly data CV(RMSE) ≤ {} % and |NMBE| ≤ {} %, monthly ≤ {} % and ≤ {} %. \
         This record: {}.\n",
        fmt_metrics(&c.holdout),
        c.t_cab_rmse_k
            .map(|k| format!("; cabin-temperature RMSE {k:.3} K"))
            .unwrap_or_default(),
        fmt_metrics(&c.fit_metrics),
        HOURLY.0,
        HOURLY.1,
        MONTHLY.0,
        MONTHLY.1,
        resolution(c.mean_period_h)
    );
    s += "\n## Periods\n\n| # | measured kWh | model kWh | held out |\n|---|---|---|---|\n";
    for (i, y, m, h) in &c.per_period {
        s += &format!("| {} | {y:.3} | {m:.3} | {} |\n", i + 1, if *h { "yes" } else { "" });
    }
    s
}

/// Names of all parameters in scale order (for the residual interface).
pub fn param_names() -> Vec<&'static str> {
    Param::ALL.iter().map(|p| p.name()).collect()
}
