//! The savings' outputs in the study's `--out DIR`: `baselines.csv` (every
//! baseline × concept), `baselines_monthly.csv` (heating and cooling
//! energy per month), `side_by_side.csv` (optimum, table, derived curve and
//! baselines at the comparison window), `pmv_windows.csv` (every window of
//! the grid and the fronts the savings are read off), `derived_curve.csv`,
//! the figure
//! `fig10_baselines.svg`, and the `baselines` / `comparison` sections of
//! `summary.md` and `summary.json`.

use std::fmt::Write as _;

use serde_json::json;

use super::BaselineStudy;
use crate::study::StudyResults;

/// File names written into the output directory.
pub mod files {
    pub const BASELINES: &str = "baselines.csv";
    pub const MONTHLY: &str = "baselines_monthly.csv";
    pub const SIDE_BY_SIDE: &str = "side_by_side.csv";
    pub const WINDOWS: &str = "pmv_windows.csv";
    pub const CURVE: &str = "derived_curve.csv";
    pub const FIG10: &str = "fig10_baselines.svg";
}

/// A CSV field, quoted when it holds a comma or a quote.
fn field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(x: f64, decimals: usize) -> String {
    if x.is_finite() {
        format!("{x:.decimals$}")
    } else {
        String::new()
    }
}

pub fn baselines_csv(b: &BaselineStudy) -> String {
    let mut s = String::from(
        "baseline,family,concept,mean_power_w,mean_ppd_pct,share_outside_pmv_0_5,share_outside_pmv_1,\
         kwh_per_bus_year,saving_equal_ppd_pct,saving_equal_ppd_kwh_per_bus_year,equal_ppd_power_w,\
         equal_ppd_beyond_front,saving_equal_ppd_symmetric_windows_pct,single_window_pmv_min,\
         single_window_pmv_max,single_window_power_w,single_window_ppd_pct,single_window_saving_pct,\
         saving_no_hour_worse_pct,saving_no_hour_worse_kwh_per_bus_year,\
         no_hour_worse_power_w,no_hour_worse_ppd_pct,no_hour_worse_max_pmv_excess\n",
    );
    for base in &b.baselines {
        for f in &base.families {
            let (e, n) = (&f.equal_ppd, &f.no_hour_worse);
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{:.2e}",
                field(&base.name),
                f.family.label(),
                field(&f.concept),
                num(f.baseline.mean_power_w, 3),
                num(f.baseline.mean_ppd_pct, 4),
                num(f.baseline.share_outside_pmv_0_5, 4),
                num(f.baseline.share_outside_pmv_1, 4),
                num(f.baseline.kwh_per_bus_year, 1),
                num(e.saving_pct, 3),
                num(e.saving_kwh_per_bus_year, 1),
                num(e.optimal_power_w, 3),
                e.beyond_front,
                num(e.symmetric_saving_pct, 3),
                e.single_window.map_or(String::new(), |w| w.pmv_min.to_string()),
                e.single_window.map_or(String::new(), |w| w.pmv_max.to_string()),
                num(e.single_window.map_or(f64::NAN, |w| w.mean_power_w), 3),
                num(e.single_window.map_or(f64::NAN, |w| w.mean_ppd_pct), 4),
                num(e.single_window_saving_pct, 3),
                num(n.saving_pct, 3),
                num(n.saving_kwh_per_bus_year, 1),
                num(n.optimal_power_w, 3),
                num(n.optimal_ppd_pct, 4),
                n.max_pmv_excess
            );
        }
    }
    s
}

pub fn monthly_csv(b: &BaselineStudy) -> String {
    let mut s = String::from("baseline,family,month,service_hours,heating_kwh,cooling_kwh\n");
    for base in &b.baselines {
        for f in &base.families {
            for m in 0..12 {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{:.2},{:.2}",
                    field(&base.name),
                    f.family.label(),
                    m + 1,
                    b.hours_by_month[m],
                    f.baseline.heating_kwh_by_month[m],
                    f.baseline.cooling_kwh_by_month[m]
                );
            }
        }
    }
    s
}

pub fn side_by_side_csv(b: &BaselineStudy) -> String {
    let mut s = String::from(
        "policy,kind,family,mean_power_w,mean_ppd_pct,share_outside_window,share_outside_window_by_0_1,\
         mean_pmv_outside_window,excess_over_front_pct\n",
    );
    for row in &b.side_by_side {
        for c in &row.cells {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}",
                field(&row.name),
                row.kind,
                c.family.label(),
                num(c.mean_power_w, 3),
                num(c.mean_ppd_pct, 4),
                num(c.share_outside_window, 4),
                num(c.share_outside_window_by_0_1, 4),
                num(c.mean_pmv_outside_window, 5),
                num(c.excess_over_front_pct, 3)
            );
        }
    }
    s
}

/// Every window of the grid (families without panels) and every front
/// point (all families).
pub fn windows_csv(b: &BaselineStudy) -> String {
    let mut s = String::from("family,pmv_min,pmv_max,mean_power_w,mean_ppd_pct,on_front\n");
    for (fam, pts) in &b.window_points {
        let fi = b.families.iter().position(|f| f.family == *fam).expect("family");
        for p in pts {
            let _ = writeln!(
                s,
                "{},{},{},{:.3},{:.4},{}",
                fam.label(),
                p.pmv_min,
                p.pmv_max,
                p.mean_power_w,
                p.mean_ppd_pct,
                b.fronts[fi].contains(p)
            );
        }
    }
    for (f, front) in b.families.iter().zip(&b.fronts) {
        if !f.radiant {
            continue;
        }
        for p in front {
            let _ = writeln!(
                s,
                "{},{},{},{:.3},{:.4},true",
                f.family.label(),
                p.pmv_min,
                p.pmv_max,
                p.mean_power_w,
                p.mean_ppd_pct
            );
        }
    }
    s
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.1} %")
    } else {
        "n/a".into()
    }
}

/// The savings' sections of `summary.md`, in order.
pub fn summary_md(r: &StudyResults, b: &BaselineStudy) -> String {
    let mut s = String::new();
    savings_intro(&mut s, r, b);
    savings_table(&mut s, b);
    side_by_side(&mut s, b);
    derived_curve(&mut s, b);
    sources(&mut s, b);
    failures_and_files(&mut s, b);
    s
}

/// The heading and how the savings against the baselines are read.
fn savings_intro(s: &mut String, r: &StudyResults, b: &BaselineStudy) {
    let _ = writeln!(s, "## What it saves against today's setpoint curves\n");
    let _ = writeln!(
        s,
        "Baselines from `{}`: each a heating and a cooling setpoint by ambient temperature, the cabin \
         held at them (heating below the heating setpoint, cooling above the cooling setpoint, idle \
         between), radiant panels off. Savings of the optimal setpoints of each concept: **at equal \
         annual mean PPD** (the concept's Pareto front over every PMV window [Ψ_min, Ψ_max] of the \
         grid at the baseline's PPD, on the front's lower convex hull, which mixing two windows over \
         the hours reaches; in brackets the same off the symmetric windows of Fig. 8), the cheapest \
         single window at least as comfortable on average and its saving, and **with no hour less comfortable** (each hour's optimum within ±|PMV| of the baseline's \
         hour; +RH with the family's best panels at ±{}). kWh per bus and year: the difference of the \
         Sec. 4.3 mean powers × {} service hours.{}\n",
        b.file.display(),
        r.study.comfort.headline_half_width,
        b.service_hours,
        if r.quick {
            " **Quick run**: the numbers are for the subset."
        } else {
            ""
        }
    );
}

/// Every baseline × concept: its figures and the three savings.
fn savings_table(s: &mut String, b: &BaselineStudy) {
    let _ = writeln!(
        s,
        "| baseline | concept | mean power | mean PPD | hours outside PMV ±0.5 / ±1 | saving at equal PPD \
         (Fig. 8 windows) | single window | saving, no hour worse |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- |");
    for base in &b.baselines {
        for f in &base.families {
            let e = &f.equal_ppd;
            let n = &f.no_hour_worse;
            let _ = writeln!(
                s,
                "| {} | {} | {:.0} W | {:.1} % | {:.0} % / {:.0} % | {}{}, {:.0} kWh ({}) | {} | {} ({:.0} kWh) |",
                base.name,
                f.family.label(),
                f.baseline.mean_power_w,
                f.baseline.mean_ppd_pct,
                100.0 * f.baseline.share_outside_pmv_0_5,
                100.0 * f.baseline.share_outside_pmv_1,
                pct(e.saving_pct),
                if e.beyond_front { " (beyond the front)" } else { "" },
                e.saving_kwh_per_bus_year,
                pct(e.symmetric_saving_pct),
                e.single_window.map_or("n/a".into(), |w| format!(
                    "[{}, {}]: {}",
                    w.pmv_min,
                    w.pmv_max,
                    pct(e.single_window_saving_pct)
                )),
                pct(n.saving_pct),
                n.saving_kwh_per_bus_year
            );
        }
    }
    let _ = writeln!(s);
}

/// The optimum, the table, the derived curve and the baselines at the
/// comparison window, and why the table is left out or how often it chose
/// its panels.
fn side_by_side(s: &mut String, b: &BaselineStudy) {
    let _ = writeln!(
        s,
        "### Side by side at window {} (PMV {} … {})\n",
        b.window_name, b.window.min, b.window.max
    );
    let _ = writeln!(
        s,
        "The setpoint table is queried every hour as the daemon queries it (ambient, GHI, passengers, \
         doors; its GHI decomposition and interpolation included) and the cabin held at its heating and \
         cooling setpoints; the derived curve is the single-input curve below. \"Outside\": the share of \
         hours with the PMV more than 0.1 outside the window, and the mean PMV distance outside it. \
         \"Over the front\": the power above the concept's front over every window at the row's own \
         annual mean PPD.\n"
    );
    let fams: Vec<String> = b.side_by_side[0]
        .cells
        .iter()
        .map(|c| c.family.label().to_string())
        .collect();
    let _ = write!(s, "| policy |");
    for f in &fams {
        let _ = write!(s, " {f}: power, PPD, outside, over the front |");
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "| --- |{}", " --- |".repeat(fams.len()));
    for row in &b.side_by_side {
        let _ = write!(s, "| {} |", row.name);
        for c in &row.cells {
            let _ = write!(
                s,
                " {:.0} W, {:.1} %, {:.0} % / {:.3}, {} |",
                c.mean_power_w,
                c.mean_ppd_pct,
                100.0 * c.share_outside_window_by_0_1,
                c.mean_pmv_outside_window,
                if c.excess_over_front_pct.is_finite() {
                    format!("{:+.1} %", c.excess_over_front_pct)
                } else {
                    "n/a".into()
                }
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s);
    if let Some(note) = &b.table_note {
        let _ = writeln!(s, "The table is not in the comparison: {note}.\n");
    } else if b.table_rh_on_hours > 0 {
        let _ = writeln!(
            s,
            "In {} hours the table chose its panels-on branch; its setpoints were held without panels.\n",
            b.table_rh_on_hours
        );
    }
}

/// The derived curve's setpoints per ambient bin.
fn derived_curve(s: &mut String, b: &BaselineStudy) {
    let c = &b.curve;
    let _ = writeln!(
        s,
        "### Derived curve, window {} (`{}`; `hvac-setpoint curve` writes it with a `[fallback]` snippet)\n",
        c.window_name,
        files::CURVE
    );
    let _ = writeln!(
        s,
        "Per ambient bin (the table's breakpoints, each hour to the nearest): the lowest heating setpoint \
         that keeps the hours the optimum heats at PMV ≥ {} on average, the highest cooling setpoint that \
         keeps the hours it cools at PMV ≤ {} on average.\n",
        c.pmv_min, c.pmv_max
    );
    let _ = writeln!(
        s,
        "| T_amb | heating setpoint | cooling setpoint | hours (heating / cooling) |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- |");
    for bin in &c.bins {
        let _ = writeln!(
            s,
            "| {} °C | {:.2} °C | {:.2} °C{} | {} ({} / {}) |",
            bin.t_amb_c,
            bin.heating_setpoint_c,
            bin.cooling_setpoint_c,
            if bin.clash {
                " (raised to the heating setpoint)"
            } else {
                ""
            },
            bin.hours,
            bin.heating_hours,
            bin.cooling_hours
        );
    }
    let _ = writeln!(s);
}

/// Where each baseline's curve comes from.
fn sources(s: &mut String, b: &BaselineStudy) {
    let _ = writeln!(s, "### Sources of the baselines\n");
    for base in &b.baselines {
        let _ = writeln!(s, "- **{}**: {}", base.name, base.source);
    }
    let _ = writeln!(s);
}

/// How many solves failed (the first named), and the files written.
fn failures_and_files(s: &mut String, b: &BaselineStudy) {
    let _ = writeln!(
        s,
        "{} of the baselines' and comparison solves failed{}.\n",
        b.failures.len(),
        b.failures.first().map_or(String::new(), |(i, what, e)| format!(
            " (first: scenario {i}, {what}: {e})"
        ))
    );
    let _ = writeln!(
        s,
        "Files: `{}`, `{}`, `{}`, `{}`, `{}`, `{}`.",
        files::BASELINES,
        files::MONTHLY,
        files::SIDE_BY_SIDE,
        files::WINDOWS,
        files::CURVE,
        files::FIG10
    );
}

/// The `baselines` and `comparison` sections of `summary.json`.
pub fn summary_json(b: &BaselineStudy) -> (serde_json::Value, serde_json::Value) {
    let baselines: Vec<_> = b
        .baselines
        .iter()
        .map(|base| {
            let concepts: Vec<_> = base
                .families
                .iter()
                .map(|f| {
                    json!({
                        "concept": f.family.label(),
                        "concept_configuration": f.concept,
                        "mean_power_w": f.baseline.mean_power_w,
                        "mean_ppd_pct": f.baseline.mean_ppd_pct,
                        "share_outside_pmv_0_5": f.baseline.share_outside_pmv_0_5,
                        "share_outside_pmv_1": f.baseline.share_outside_pmv_1,
                        "kwh_per_bus_year": f.baseline.kwh_per_bus_year,
                        "heating_kwh_by_month": f.baseline.heating_kwh_by_month,
                        "cooling_kwh_by_month": f.baseline.cooling_kwh_by_month,
                        "saving_equal_ppd_pct": f.equal_ppd.saving_pct,
                        "saving_equal_ppd_kwh_per_bus_year": f.equal_ppd.saving_kwh_per_bus_year,
                        "equal_ppd_power_w": f.equal_ppd.optimal_power_w,
                        "equal_ppd_beyond_front": f.equal_ppd.beyond_front,
                        "single_window": f.equal_ppd.single_window,
                        "single_window_saving_pct": f.equal_ppd.single_window_saving_pct,
                        "saving_equal_ppd_symmetric_windows_pct": f.equal_ppd.symmetric_saving_pct,
                        "saving_no_hour_worse_pct": f.no_hour_worse.saving_pct,
                        "saving_no_hour_worse_kwh_per_bus_year": f.no_hour_worse.saving_kwh_per_bus_year,
                        "no_hour_worse_power_w": f.no_hour_worse.optimal_power_w,
                        "no_hour_worse_ppd_pct": f.no_hour_worse.optimal_ppd_pct,
                        "no_hour_worse_max_pmv_excess": f.no_hour_worse.max_pmv_excess,
                    })
                })
                .collect();
            json!({
                "name": base.name,
                "source": base.source,
                "curve": base.curve,
                "concepts": concepts,
            })
        })
        .collect();
    let comparison = json!({
        "window": b.window_name,
        "pmv_min": b.window.min,
        "pmv_max": b.window.max,
        "service_hours": b.service_hours,
        "side_by_side": b.side_by_side,
        "derived_curve": b.curve,
        "table_note": b.table_note,
        "table_rh_on_hours": b.table_rh_on_hours,
        "failed_solves": b.failures.len(),
    });
    (json!(baselines), comparison)
}
