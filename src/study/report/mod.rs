//! The study's outputs in `--out DIR`: the scenario set and the results as
//! CSV ([`csv`]), the figures as SVG (`plots`), and `summary.md`
//! ([`summary_md`]) / `summary.json` ([`summary_json`]) with the headline
//! numbers beside the paper's claims (`headline::paper`, one table for
//! both) and the reasons for any difference. Numbers are written with
//! fixed decimals so that the files of two runs on the same inputs are
//! identical (apart from `runtime_s`). This module writes them all.

mod csv;
mod summary_json;
mod summary_md;

use std::path::Path;

use self::csv::{failures_csv, monthly_csv, pareto_csv, savings_csv, scenario_results_csv, sensitivity_csv};
use self::summary_json::summary_json;
use self::summary_md::summary_md;
use super::{StudyError, StudyResults, plots};

/// File names written into the output directory.
pub mod files {
    pub const SCENARIOS: &str = "scenarios.csv";
    pub const SCENARIO_RESULTS: &str = "scenario_results.csv";
    pub const MONTHLY: &str = "monthly.csv";
    pub const PARETO: &str = "pareto.csv";
    pub const SAVINGS: &str = "savings_by_window.csv";
    pub const SENSITIVITY: &str = "sensitivity.csv";
    pub const FAILURES: &str = "failures.csv";
    pub const FIG3: &str = "fig3_scenarios.svg";
    pub const FIG7: &str = "fig7_monthly.svg";
    pub const FIG8: &str = "fig8_pareto.svg";
    pub const FIG9: &str = "fig9_sensitivity.svg";
    pub const SUMMARY_MD: &str = "summary.md";
    pub const SUMMARY_JSON: &str = "summary.json";
}

fn write(dir: &Path, name: &str, text: &str) -> Result<(), StudyError> {
    let path = dir.join(name);
    std::fs::write(&path, text).map_err(|source| StudyError::Write { path, source })
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => String::new(),
    }
}

/// Write every output of `r` into `dir` (created if missing).
pub fn write_all(r: &StudyResults, dir: &Path) -> Result<(), StudyError> {
    std::fs::create_dir_all(dir).map_err(|source| StudyError::Write {
        path: dir.to_owned(),
        source,
    })?;
    write(dir, files::SCENARIOS, &r.set.to_csv())?;
    let plot = |name: &str, svg: Result<String, String>| -> Result<(), StudyError> {
        let svg = svg.map_err(|message| StudyError::Plot {
            name: name.to_string(),
            message,
        })?;
        write(dir, name, &svg)
    };
    plot(files::FIG3, plots::scenarios_svg(r))?;
    let (Some(_), Some(head), Some(sens)) = (&r.evaluation, &r.headline, &r.sensitivity) else {
        return Ok(());
    };
    write(dir, files::SCENARIO_RESULTS, &scenario_results_csv(r))?;
    write(dir, files::MONTHLY, &monthly_csv(r))?;
    write(dir, files::PARETO, &pareto_csv(r))?;
    write(dir, files::SAVINGS, &savings_csv(head))?;
    write(dir, files::SENSITIVITY, &sensitivity_csv(sens))?;
    write(dir, files::FAILURES, &failures_csv(r))?;
    plot(files::FIG7, plots::monthly_svg(r))?;
    plot(files::FIG8, plots::pareto_svg(r))?;
    plot(files::FIG9, plots::sensitivity_svg(r))?;
    let mut md = summary_md(r, head, sens);
    let mut json = summary_json(r, head, sens);
    if let Some(b) = &r.baselines {
        use super::savings::baseline_report as br;
        write(dir, br::files::BASELINES, &br::baselines_csv(b))?;
        write(dir, br::files::MONTHLY, &br::monthly_csv(b))?;
        write(dir, br::files::SIDE_BY_SIDE, &br::side_by_side_csv(b))?;
        write(dir, br::files::WINDOWS, &br::windows_csv(b))?;
        write(dir, br::files::CURVE, &b.curve.to_csv())?;
        plot(br::files::FIG10, super::savings::baseline_plots::baselines_svg(r, b))?;
        md.push('\n');
        md.push_str(&br::summary_md(r, b));
        let (baselines, comparison) = br::summary_json(b);
        json["baselines"] = baselines;
        json["comparison"] = comparison;
    }
    if let Some(c) = &r.climates {
        use super::climates::{plots as cp, report as cr};
        write(dir, cr::files::CLIMATES, &cr::climates_csv(c))?;
        write(dir, cr::files::TIPPING, &cr::tipping_csv(c))?;
        let (sizing, required) = cr::sizing_csv(c);
        write(dir, cr::files::SIZING, &sizing)?;
        write(dir, cr::files::REQUIRED, &required)?;
        plot(cr::files::FIG11, cp::climates_svg(c))?;
        plot(cr::files::FIG12, cp::sizing_svg(c))?;
        md.push('\n');
        md.push_str(&super::climates::summary::summary_md(c));
        json["climates"] = cr::summary_json(c);
    }
    write(dir, files::SUMMARY_MD, &md)?;
    let json = serde_json::to_string_pretty(&json).expect("serialisable");
    write(dir, files::SUMMARY_JSON, &(json + "\n"))?;
    Ok(())
}

fn headline_index(r: &StudyResults) -> usize {
    r.half_widths
        .iter()
        .position(|&w| w == r.study.comfort.headline_half_width)
        .expect("headline window in list")
}
