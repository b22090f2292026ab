//! The study's outputs in `--out DIR`: the scenario set and the results as
//! CSV, the figures as SVG, and `summary.md` / `summary.json` with the
//! headline numbers beside the paper's claims and the reasons for any
//! difference. Numbers are written with fixed decimals so that the files
//! of two runs on the same inputs are identical (apart from `runtime_s`).

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use super::headline::{Headline, paper};
use super::sensitivity::SensitivityResult;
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
        use super::baseline_report as br;
        write(dir, br::files::BASELINES, &br::baselines_csv(b))?;
        write(dir, br::files::MONTHLY, &br::monthly_csv(b))?;
        write(dir, br::files::SIDE_BY_SIDE, &br::side_by_side_csv(b))?;
        write(dir, br::files::WINDOWS, &br::windows_csv(b))?;
        write(dir, br::files::CURVE, &b.curve.to_csv())?;
        plot(br::files::FIG10, super::baseline_plots::baselines_svg(r, b))?;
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

fn scenario_results_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let ptc = &eval.detail[0].1;
    let hp = &eval.detail[1].1;
    let mut s = String::from(
        "index,month,t_amb_c,passengers,door_open_frac,mode,t_cab_c,t_mr_c,pmv,ppd_pct,q_hvac_w,\
         p_hvac_hp_ac_w,p_hvac_ptc_ac_w\n",
    );
    for ((sc, h), p) in r.set.scenarios.iter().zip(hp).zip(ptc) {
        let c = &sc.scenario;
        match h {
            Some(h) => {
                let _ = writeln!(
                    s,
                    "{},{},{},{:.2},{:.6},{},{:.4},{:.4},{:.5},{:.4},{:.3},{:.3},{}",
                    sc.index,
                    sc.month,
                    c.t_amb_c,
                    c.passengers,
                    c.door_open_frac,
                    h.mode,
                    h.t_cab_c,
                    h.t_mr_c,
                    h.pmv,
                    h.ppd,
                    h.q_hvac_w,
                    h.p_hvac_w,
                    opt(p.map(|p| p.p_hvac_w), 3)
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "{},{},{},{:.2},{:.6},failed,,,,,,,",
                    sc.index, sc.month, c.t_amb_c, c.passengers, c.door_open_frac
                );
            }
        }
    }
    s
}

fn headline_index(r: &StudyResults) -> usize {
    r.half_widths
        .iter()
        .position(|&w| w == r.study.comfort.headline_half_width)
        .expect("headline window in list")
}

fn monthly_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let wi = headline_index(r);
    let (ptc, hp) = (&eval.stats[0][wi], &eval.stats[1][wi]);
    let mut t = super::aggregate::MonthlyMean::default();
    for s in &r.set.scenarios {
        t.add(s.month, s.scenario.t_amb_c);
    }
    let mut s = String::from(
        "month,scenarios,t_amb_c,q_hvac_w,q_heat_w,q_cool_w,p_hvac_hp_ac_w,p_hvac_ptc_ac_w,\
         heating_share,cooling_share,passive_share,ppd_pct\n",
    );
    let m = |x: &super::aggregate::MonthlyMean| x.monthly();
    let (tq, qh, qc, q, php, pptc) = (
        m(&t),
        m(&hp.q_heat_w),
        m(&hp.q_cool_w),
        m(&hp.q_hvac_w),
        m(&hp.p_hvac_w),
        m(&ptc.p_hvac_w),
    );
    let (sh, sc, sp, ppd) = (m(&hp.heating), m(&hp.cooling), m(&hp.passive), m(&hp.ppd_pct));
    for i in 0..12 {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            i + 1,
            hp.p_tot_w.count[i],
            opt(tq[i], 3),
            opt(q[i], 2),
            opt(qh[i], 2),
            opt(qc[i], 2),
            opt(php[i], 2),
            opt(pptc[i], 2),
            opt(sh[i], 4),
            opt(sc[i], 4),
            opt(sp[i], 4),
            opt(ppd[i], 4)
        );
    }
    let _ = writeln!(
        s,
        "annual,{},{:.3},{:.2},{:.2},{:.2},{:.2},{:.2},{:.4},{:.4},{:.4},{:.4}",
        r.set.scenarios.len(),
        t.annual(),
        hp.q_hvac_w.annual(),
        hp.q_heat_w.annual(),
        hp.q_cool_w.annual(),
        hp.p_hvac_w.annual(),
        ptc.p_hvac_w.annual(),
        hp.heating.annual(),
        hp.cooling.annual(),
        hp.passive.annual(),
        hp.ppd_pct.annual()
    );
    s
}

fn pareto_csv(r: &StudyResults) -> String {
    let eval = r.evaluation.as_ref().expect("evaluated");
    let mut s = String::from(
        "family,concept,a_rh_m2,t_rh_c,pmv_half_width,mean_power_w,mean_ppd_pct,on_front,\
         mean_p_hvac_w,mean_p_rh_w,rh_on_share,heating_share,cooling_share,passive_share\n",
    );
    for p in &r.points {
        let wi = r.half_widths.iter().position(|&w| w == p.half_width).expect("window");
        let st = &eval.stats[p.concept][wi];
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.3},{:.4},{},{:.3},{:.3},{:.4},{:.4},{:.4},{:.4}",
            p.family.label(),
            p.label,
            opt(p.a_rh_m2, 4),
            opt(p.t_rh_c, 1),
            p.half_width,
            p.mean_power_w,
            p.mean_ppd_pct,
            p.on_front,
            st.p_hvac_w.annual(),
            st.p_rh_w.annual(),
            st.rh_on.annual(),
            st.heating.annual(),
            st.cooling.annual(),
            st.passive.annual()
        );
    }
    s
}

fn savings_csv(h: &Headline) -> String {
    let mut s = String::from(
        "pmv_half_width,hp_vs_ptc_saving_pct,rh_with_ptc_saving_pct,rh_with_ptc_best_a_rh_m2,\
         rh_with_ptc_best_t_rh_c,rh_with_hp_saving_pct,rh_with_hp_best_a_rh_m2,rh_with_hp_best_t_rh_c\n",
    );
    for w in &h.by_window {
        let _ = writeln!(
            s,
            "{},{:.4},{:.4},{},{},{:.4},{},{}",
            w.half_width,
            w.hp_vs_ptc_pct,
            w.rh_with_ptc_pct,
            opt(w.rh_with_ptc_best.map(|r| r.a_rh_m2), 4),
            opt(w.rh_with_ptc_best.map(|r| r.t_rh_c), 1),
            w.rh_with_hp_pct,
            opt(w.rh_with_hp_best.map(|r| r.a_rh_m2), 4),
            opt(w.rh_with_hp_best.map(|r| r.t_rh_c), 1)
        );
    }
    s
}

fn sensitivity_csv(sens: &SensitivityResult) -> String {
    let mut s = String::from("parameter,keys,design,up_pct,down_pct,up_p5_pct,up_p95_pct,down_p5_pct,down_p95_pct\n");
    for r in &sens.rows {
        let _ = writeln!(
            s,
            "\"{}\",{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
            r.parameter,
            r.keys.join(";"),
            r.design,
            r.up_pct,
            r.down_pct,
            r.up_p5_pct,
            r.up_p95_pct,
            r.down_p5_pct,
            r.down_p95_pct
        );
    }
    s
}

fn failures_csv(r: &StudyResults) -> String {
    let mut s = String::from("scenario_index,concept,pmv_half_width,error\n");
    if let Some(e) = &r.evaluation {
        for f in &e.failures {
            let _ = writeln!(
                s,
                "{},{},{},\"{}\"",
                f.scenario_index,
                f.concept,
                f.half_width,
                f.error.replace('"', "'")
            );
        }
    }
    if let Some(first) = r.sensitivity.as_ref().and_then(|x| x.first_failure.as_ref()) {
        let _ = writeln!(s, ",sensitivity,,\"{}\"", first.replace('"', "'"));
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

fn rh_desc(s: &super::headline::Saving) -> String {
    match s.radiant {
        Some(r) => format!("{:.1} m² at {:.0} °C", r.a_rh_m2, r.t_rh_c),
        None => "none, the panels never pay".into(),
    }
}

fn summary_md(r: &StudyResults, h: &Headline, sens: &SensitivityResult) -> String {
    let mut s = String::new();
    let w = h.half_width;
    let _ = writeln!(s, "# Year-round study: summary\n");
    let _ = writeln!(
        s,
        "Generated by `hvac-setpoint study`{} from `{}` (bus) and `{}` (study), weather `{}` \
         ({:.3}° N, {:.3}° E, local time UTC{:+} with {} summer time). Runtime {:.1} s (scenarios \
         {:.1} s, concepts × windows {:.1} s, sensitivity {:.1} s) on {} threads.\n",
        if r.quick { " --quick" } else { "" },
        r.bus_file.display(),
        r.study_file.display(),
        r.set.place.weather_file.display(),
        r.set.place.lat_deg,
        r.set.place.lon_deg,
        r.set.place.clock.utc_offset_h,
        r.set.place.clock.dst.as_str(),
        r.runtime_s,
        r.timings.scenarios_s,
        r.timings.concepts_s,
        r.timings.sensitivity_s,
        rayon::current_num_threads()
    );
    if r.quick {
        let _ = writeln!(
            s,
            "**Quick run**: every {}-th of the {} scenarios, PMV half-widths {:?}, radiant panels with \
             edge scales {:?} × temperatures {:?} °C, the full sensitivity. The numbers below are for \
             this subset only.\n",
            r.study.quick.scenario_stride,
            r.full_scenarios,
            r.half_widths,
            r.study.quick.edge_scales,
            r.study.quick.t_rh_c
        );
    }
    let _ = writeln!(
        s,
        "All annual figures are Sec. 4.3 means: the mean of each calendar month, then the mean of the \
         months; comfort is averaged as PPD. Concepts are compared at the same PMV window \
         [−{w}, {w}] unless said otherwise.\n"
    );
    let _ = writeln!(s, "## Headline numbers beside the paper's claims\n");
    let _ = writeln!(s, "| quantity | this study | paper |");
    let _ = writeln!(s, "| --- | --- | --- |");
    let _ = writeln!(s, "| scenarios | {} | {} |", h.scenarios, paper::SCENARIOS);
    let range = |f: &dyn Fn(&super::headline::SavingsByWindow) -> f64| {
        let v: Vec<f64> = h.by_window.iter().map(f).filter(|x| x.is_finite()).collect();
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    };
    let hp_r = range(&|x| x.hp_vs_ptc_pct);
    let rp_r = range(&|x| x.rh_with_ptc_pct);
    let rh_r = range(&|x| x.rh_with_hp_pct);
    let _ = writeln!(
        s,
        "| HP-AC saving over PTC-AC, PMV ±{w} | **{}** ({} … {} over all windows) | 50 … 60 % (\"up to 60 %\") |",
        pct(h.hp_vs_ptc.pct),
        pct(hp_r.0),
        pct(hp_r.1)
    );
    let _ = writeln!(
        s,
        "| RH added to PTC-AC, PMV ±{w}, best of the sweep | **{}**; best: {} ({} … {} over all windows) | 5 … 10 % |",
        pct(h.rh_with_ptc.pct),
        rh_desc(&h.rh_with_ptc),
        pct(rp_r.0),
        pct(rp_r.1)
    );
    let _ = writeln!(
        s,
        "| RH added to HP-AC, PMV ±{w}, best of the sweep | **{}**; best: {} ({} … {} over all windows) | about 0.3 % |",
        pct(h.rh_with_hp.pct),
        rh_desc(&h.rh_with_hp),
        pct(rh_r.0),
        pct(rh_r.1)
    );
    let _ = writeln!(
        s,
        "| RH savings at equal annual mean PPD (read off the fronts) | PTC: {}, HP: {} | — |",
        h.rh_with_ptc_equal_ppd_pct.map_or("n/a".into(), pct),
        h.rh_with_hp_equal_ppd_pct.map_or("n/a".into(), pct)
    );
    let _ = writeln!(
        s,
        "| annual heating heat / cooling heat (HP-AC, ±{w}) | **{:.1}** (electric energy: {:.1}) | about 8 |",
        h.heating_to_cooling_heat_ratio, h.heating_to_cooling_electric_ratio
    );
    let _ = writeln!(
        s,
        "| lowest annual mean PPD of any concept and window | {:.2} % | never below 5 % |",
        h.min_mean_ppd_pct
    );
    let top: Vec<String> = sens
        .rows
        .iter()
        .take(5)
        .map(|x| format!("{} ({:+.2} % / {:+.2} %)", x.parameter, x.up_pct, x.down_pct))
        .collect();
    let _ = writeln!(
        s,
        "| largest sensitivities (+{0} % / −{0} %) | {1} | Q_met, then R_clo; γ_hp the largest design lever |",
        sens.step_pct,
        top.join("; ")
    );
    let _ = writeln!(s);

    let _ = writeln!(s, "## Annual means at PMV ±{w}\n");
    let _ = writeln!(s, "| concept | mean power | mean PPD |");
    let _ = writeln!(s, "| --- | --- | --- |");
    for (label, sv) in [
        ("PTC-AC", (h.hp_vs_ptc.reference_power_w, h.hp_vs_ptc.reference_ppd_pct)),
        ("HP-AC", (h.hp_vs_ptc.improved_power_w, h.hp_vs_ptc.improved_ppd_pct)),
        (
            "PTC-AC+RH (best)",
            (h.rh_with_ptc.improved_power_w, h.rh_with_ptc.improved_ppd_pct),
        ),
        (
            "HP-AC+RH (best)",
            (h.rh_with_hp.improved_power_w, h.rh_with_hp.improved_ppd_pct),
        ),
    ] {
        let _ = writeln!(s, "| {label} | {:.0} W | {:.2} % |", sv.0, sv.1);
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Heating in {:.1} %, cooling in {:.1} %, passive in {:.1} % of the hours (HP-AC, monthly-mean \
         shares). Seasonal COP of the heat pump {:.2} (annual heating heat over heating electricity), \
         of the AC {:.2}.\n",
        100.0 * h.heating_share,
        100.0 * h.cooling_share,
        100.0 * h.passive_share,
        h.hp_seasonal_heating_cop,
        h.ac_seasonal_cooling_cop
    );

    let _ = writeln!(s, "## Why the numbers differ from the paper's\n");
    let _ = writeln!(
        s,
        "The assumptions stay as chosen from their sources (config/bus.toml, config/study.toml); none was tuned to match the paper.\n"
    );
    // HP vs PTC.
    let cop = h.hp_seasonal_heating_cop;
    let heat_share_ptc = {
        let eval = r.evaluation.as_ref().expect("evaluated");
        let wi = headline_index(r);
        let st = &eval.stats[0][wi];
        st.p_heat_w.annual() / st.p_tot_w.annual()
    };
    let implied = 100.0 * heat_share_ptc * (1.0 - 1.0 / cop);
    let _ = writeln!(
        s,
        "- **HP over PTC ({} vs 50–60 %).** Without radiant heaters both concepts reach the same states \
         (same comfort), so the saving is the heat pump's: heating is {:.0} % of PTC-AC's power and the \
         heat pump delivers it at a seasonal COP of {:.2}, i.e. a saving of {:.0} % × (1 − 1/{:.2}) = \
         {:.1} %. The COP curve is ours (a Carnot fraction of 0.40 with 30 K of heat-exchanger \
         approach, config/bus.toml), because the paper gives its R407c fit only as a plot (Fig. 2); \
         the saving follows that curve directly (the sensitivity to γ_hp below).",
        pct(h.hp_vs_ptc.pct),
        100.0 * heat_share_ptc,
        cop,
        100.0 * heat_share_ptc,
        cop,
        implied
    );
    let eval = r.evaluation.as_ref().expect("evaluated");
    let wi = headline_index(r);
    let rh_share = |ci: usize, k: usize| eval.stats[ci][k].rh_on.annual();
    let hp_rh_max_share = r
        .concepts
        .iter()
        .enumerate()
        .filter(|(_, c)| c.family == super::concepts::Family::HpAcRh)
        .flat_map(|(ci, _)| (0..r.half_widths.len()).map(move |k| (ci, k)))
        .map(|(ci, k)| rh_share(ci, k))
        .fold(0.0f64, f64::max);
    let ptc_best_share = r
        .concepts
        .iter()
        .position(|c| c.family == super::concepts::Family::PtcAcRh && c.radiant == h.rh_with_ptc.radiant)
        .map(|ci| rh_share(ci, wi));
    let ptc_heat_w = eval.stats[0][wi].p_heat_w.annual();
    let of_heating = 100.0 * (h.rh_with_ptc.reference_power_w - h.rh_with_ptc.improved_power_w) / ptc_heat_w;
    // The best panel configuration of PTC-AC+RH by window, in runs.
    let mut runs: Vec<(f64, f64, String)> = Vec::new();
    for x in &h.by_window {
        let d = x.rh_with_ptc_best.map_or("none".to_string(), |c| {
            format!("{:.0} m² at {:.0} °C", c.a_rh_m2, c.t_rh_c)
        });
        match runs.last_mut() {
            Some(last) if last.2 == d => last.1 = x.half_width,
            _ => runs.push((x.half_width, x.half_width, d)),
        }
    }
    let runs_text: Vec<String> = runs
        .iter()
        .map(|(a, b, d)| {
            if a == b {
                format!("±{a}: {d}")
            } else {
                format!("±{a}…±{b}: {d}")
            }
        })
        .collect();
    let (max_area, max_t) = r
        .concepts
        .iter()
        .filter_map(|c| c.radiant)
        .fold((0.0f64, 0.0f64), |(a, t), c| (a.max(c.a_rh_m2), t.max(c.t_rh_c)));
    let n_configs = r
        .concepts
        .iter()
        .filter(|c| c.family == super::concepts::Family::PtcAcRh)
        .count();
    let hotter_not_best = h
        .by_window
        .iter()
        .any(|x| x.rh_with_ptc_best.is_some_and(|c| c.t_rh_c < max_t));
    let mut rh_text = format!(
        "- **Radiant heaters with PTC ({} vs 5–10 %).** The panels pay off only where their radiation \
         lets the cabin air be colder for the same mean PMV by more than the panels draw. The best of \
         the {n_configs} panel configurations (up to {:.0} m² and {:.0} °C) is, by window, {}; at ±{w} it \
         is switched on in {} of the hours, and its saving is {:.1} % of PTC-AC's heating power alone. \
         The paper finds larger panels better for high comfort demands and hotter panels better in \
         general (hence its 90 °C in Fig. 8).",
        pct(h.rh_with_ptc.pct),
        max_area,
        max_t,
        runs_text.join("; "),
        ptc_best_share.map_or("n/a".into(), |x| pct(100.0 * x)),
        of_heating
    );
    if hotter_not_best {
        rh_text.push_str(
            " Here the hottest panel is not best at every window: eq. (23) fixes the panel temperature, \
             so a large hot panel radiates a fixed σA(T_rh⁴ − T_si⁴) that often exceeds what the cabin \
             needs, and the solver then keeps it off.",
        );
    }
    rh_text.push_str(
        " Where we differ: each passenger's view factor to the panels comes from our layout and \
         placement (config/bus.toml; the paper shows them only as a picture, Fig. 4), the paper's \
         sweep may have reached larger panels (\"very large heater surfaces\"), and our warmer year \
         has fewer heating hours, so a heating saving is a smaller share of the total.",
    );
    let _ = writeln!(s, "{rh_text}");
    let _ = writeln!(
        s,
        "- **Radiant heaters with HP ({} vs about 0.3 %).** A watt of panel power saves at most {:.2} W \
         of HVAC heat (mean {:.2} W over the heating hours and panel configurations at ±{w}): the panels \
         warm the passengers by radiation, but they also heat the shell, which loses the heat. With PTC \
         heating (COP 1) that is a gain wherever the ratio exceeds 1; the heat pump's COP never falls \
         below {:.2} here (seasonal {:.2}), so the panels never pay: they are switched on in at most {} \
         of the hours of any configuration and window. The paper's 0.3 % is no worthwhile gain either; \
         a heat pump whose COP falls to about the ratio above on the coldest days (the paper's R407c \
         curve is shown only as a plot, Fig. 2) would give the panels a few winning hours.",
        pct(h.rh_with_hp.pct),
        h.panel_heat_ratio_max,
        h.panel_heat_ratio_mean,
        h.hp_min_heating_cop,
        cop,
        pct(100.0 * hp_rh_max_share)
    );
    let _ = writeln!(
        s,
        "- **Heating/cooling ratio ({:.1} vs about 8).** Mostly the climate: our weather is a typical \
         year of the Po plain at 45° N (Sec. 4.3 mean T∞ over the service hours {:.1} °C, hot summers), \
         the paper's was measured in Zürich (annual mean about 9–10 °C, milder summers), so our year has \
         less heating and more cooling ({:.0} % of the hours cool). The internal and solar gains that \
         push the cabin into cooling also count: 125 W per passenger (eq. 1, latent heat included) and \
         our assumed monthly shading. The ratio counts heat (Q_hvac > 0 against Q_hvac < 0, Sec. 5.2); \
         the abstract's \"energy expenditure\" read as electric energy gives {:.1}.",
        h.heating_to_cooling_heat_ratio,
        h.mean_t_amb_c,
        100.0 * h.cooling_share,
        h.heating_to_cooling_electric_ratio
    );
    let _ = writeln!(
        s,
        "- **Scenarios ({} vs 7500).** Ours are every service hour (05:00–24:00 local) of one typical \
         year, spread evenly; the paper's are the recorded operating hours of a trolleybus, uneven over \
         the year, which is why Sec. 4.3 averages by month. Passengers and door openings are drawn from \
         documented distributions (pooled terciles {:.1} / {:.1} passengers against ZTBus's 9 / 19, \
         mean {:.1} passengers, mean door-open fraction {:.3}), not recorded.",
        h.scenarios, h.passenger_terciles.0, h.passenger_terciles.1, h.mean_passengers, h.mean_door_open_frac
    );
    let rank = |name: &str| {
        sens.rows
            .iter()
            .position(|x| x.parameter.starts_with(name))
            .map(|i| i + 1)
    };
    let row = |name: &str| sens.rows.iter().find(|x| x.parameter.starts_with(name));
    let rank_text = |name: &str| rank(name).map_or("–".into(), |r| format!("#{r}"));
    let up = |name: &str| row(name).map_or("n/a".into(), |x| format!("{:+.2} %", x.up_pct));
    let design_top = sens
        .rows
        .iter()
        .find(|x| x.design)
        .map(|x| x.parameter.clone())
        .unwrap_or_default();
    let solar = ["tau_win", "alpha_paint", "zeta_win"]
        .iter()
        .filter_map(|n| row(n))
        .map(|x| {
            format!(
                "{} {:+.3} % (scenarios {:+.2} … {:+.2} %)",
                x.parameter, x.up_pct, x.up_p5_pct, x.up_p95_pct
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let _ = writeln!(
        s,
        "- **Sensitivities.** As in the paper, the metabolic rate leads: Q_met moved in eq. (1) and the \
         PMV together ranks {} ({}), almost all of it through the PMV (met alone {}, the heat of eq. (1) \
         alone {}); R_clo ranks {} ({}); γ_hp ({}) is {} the largest design variable (here: {}), and γ_ac \
         ({}) much smaller, since cooling is a small part of the energy. Solar parameters change the \
         annual mean little although single scenarios move both ways: {}. By construction some rows \
         coincide: the COP is proportional to η·T_ref, so T_cond,ref ≡ γ_hp and T_evap,ref ≡ γ_ac; \
         ρ∞, c_p,a, C_d, w_door,tot and ζ_door are factors of the same door coefficient (eq. 6); \
         N_pass ≡ Q_met in eq. (1).",
        rank_text("Q_met (eq. 1"),
        up("Q_met (eq. 1"),
        up("met in the PMV"),
        up("Q_met in eq. (1)"),
        rank_text("R_clo"),
        up("R_clo"),
        up("gamma_hp"),
        if design_top.starts_with("gamma_hp") {
            "also"
        } else {
            "not"
        },
        design_top,
        up("gamma_ac"),
        solar
    );
    let _ = writeln!(s);

    let _ = writeln!(s, "## Sensitivity of the annual mean power (HP-AC, PMV ±{w})\n");
    let _ = writeln!(
        s,
        "Base {:.0} W. Each row: the parameter × (1 ± {} %); 5th/95th percentiles of the per-scenario \
         changes over the non-passive scenarios.\n",
        sens.base_mean_power_w, sens.step_pct
    );
    let _ = writeln!(
        s,
        "| parameter | design | +{0} % | 5th…95th | −{0} % | 5th…95th |",
        sens.step_pct
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- |");
    for x in &sens.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:+.3} % | {:+.2} … {:+.2} | {:+.3} % | {:+.2} … {:+.2} |",
            x.parameter,
            if x.design { "yes" } else { "" },
            x.up_pct,
            x.up_p5_pct,
            x.up_p95_pct,
            x.down_pct,
            x.down_p5_pct,
            x.down_p95_pct
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "## Checks\n");
    let _ = writeln!(
        s,
        "{} solves, {} failed; largest |residual| of eq. (16) over every returned state {:.2e} W.\n",
        h.solves, h.failed_solves, h.max_abs_residual_w
    );
    let _ = writeln!(s, "## Files\n");
    for (f, what) in [
        (files::SCENARIOS, "the scenario set (inputs of every solve)"),
        (
            files::SCENARIO_RESULTS,
            "per scenario: HP-AC state and PTC-AC power at the headline window",
        ),
        (files::MONTHLY, "Fig. 7 data: monthly means and shares"),
        (files::PARETO, "Fig. 8 data: every concept × window, Pareto flags"),
        (files::SAVINGS, "savings at every window"),
        (files::SENSITIVITY, "Fig. 9 data"),
        (files::FAILURES, "solves that failed (header only when none)"),
        (files::FIG3, "scenario overview"),
        (files::FIG7, "monthly heat, power and shares"),
        (files::FIG8, "Pareto fronts"),
        (files::FIG9, "sensitivity"),
        (files::SUMMARY_JSON, "the headline numbers"),
    ] {
        let _ = writeln!(s, "- `{f}`: {what}");
    }
    s
}

fn summary_json(r: &StudyResults, h: &Headline, sens: &SensitivityResult) -> serde_json::Value {
    let sensitivity: Vec<_> = sens
        .rows
        .iter()
        .map(|x| {
            json!({
                "parameter": x.parameter,
                "keys": x.keys,
                "design": x.design,
                "up_pct": x.up_pct,
                "down_pct": x.down_pct,
                "up_p5_pct": x.up_p5_pct,
                "up_p95_pct": x.up_p95_pct,
                "down_p5_pct": x.down_p5_pct,
                "down_p95_pct": x.down_p95_pct,
            })
        })
        .collect();
    json!({
        "scenarios": h.scenarios,
        "quick": r.quick,
        "pmv_half_width": h.half_width,
        "hp_vs_ptc_saving_pct": h.hp_vs_ptc.pct,
        "rh_with_ptc_saving_pct": h.rh_with_ptc.pct,
        "rh_with_hp_saving_pct": h.rh_with_hp.pct,
        "rh_with_ptc_best": h.rh_with_ptc.radiant,
        "rh_with_hp_best": h.rh_with_hp.radiant,
        "rh_with_ptc_equal_ppd_saving_pct": h.rh_with_ptc_equal_ppd_pct,
        "rh_with_hp_equal_ppd_saving_pct": h.rh_with_hp_equal_ppd_pct,
        "savings_by_window": h.by_window,
        "heating_to_cooling_heat_ratio": h.heating_to_cooling_heat_ratio,
        "heating_to_cooling_electric_ratio": h.heating_to_cooling_electric_ratio,
        "hp_seasonal_heating_cop": h.hp_seasonal_heating_cop,
        "hp_min_heating_cop": h.hp_min_heating_cop,
        "panel_heat_saved_per_panel_watt": {"max": h.panel_heat_ratio_max, "mean": h.panel_heat_ratio_mean},
        "ac_seasonal_cooling_cop": h.ac_seasonal_cooling_cop,
        "shares": {"heating": h.heating_share, "cooling": h.cooling_share, "passive": h.passive_share},
        "annual_means": {
            "ptc_ac": {"power_w": h.hp_vs_ptc.reference_power_w, "ppd_pct": h.hp_vs_ptc.reference_ppd_pct},
            "hp_ac": {"power_w": h.hp_vs_ptc.improved_power_w, "ppd_pct": h.hp_vs_ptc.improved_ppd_pct},
            "ptc_ac_rh_best": {"power_w": h.rh_with_ptc.improved_power_w, "ppd_pct": h.rh_with_ptc.improved_ppd_pct},
            "hp_ac_rh_best": {"power_w": h.rh_with_hp.improved_power_w, "ppd_pct": h.rh_with_hp.improved_ppd_pct},
        },
        "min_mean_ppd_pct": h.min_mean_ppd_pct,
        "sensitivity": sensitivity,
        "sensitivity_base_mean_power_w": sens.base_mean_power_w,
        "sensitivity_step_pct": sens.step_pct,
        "scenario_stats": {
            "mean_t_amb_c": h.mean_t_amb_c,
            "mean_passengers": h.mean_passengers,
            "passenger_terciles": [h.passenger_terciles.0, h.passenger_terciles.1],
            "mean_door_open_frac": h.mean_door_open_frac,
            "passenger_fit": r.set.fit,
        },
        "solves": h.solves,
        "failed_solves": h.failed_solves,
        "max_abs_residual_w": h.max_abs_residual_w,
        "paper": {
            "scenarios": paper::SCENARIOS,
            "hp_vs_ptc_saving_pct": [paper::HP_VS_PTC_SAVING_PCT.0, paper::HP_VS_PTC_SAVING_PCT.1],
            "rh_with_ptc_saving_pct": [paper::RH_WITH_PTC_SAVING_PCT.0, paper::RH_WITH_PTC_SAVING_PCT.1],
            "rh_with_hp_saving_pct": paper::RH_WITH_HP_SAVING_PCT,
            "heating_to_cooling_heat_ratio": paper::HEATING_TO_COOLING_HEAT_RATIO,
            "min_ppd_pct": paper::MIN_PPD_PCT,
        },
        "runtime_s": r.runtime_s,
        "timings_s": r.timings,
        "threads": rayon::current_num_threads(),
    })
}
