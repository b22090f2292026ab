//! The climate study's tables: the ranking and tipping points, the CSV
//! files (every climate × concept × window, the tipping points, the sizing
//! sweep and the smallest capacities) and the `climates` object of
//! `summary.json`; the `summary.md` sections are [`super::summary`]'s.
//! Fixed decimals, so two runs write the same files (apart from the
//! runtimes).

use std::fmt::Write as _;

use serde_json::{Value, json};

use super::evaluate::Stats;
use super::{ClimateResult, ClimateStudy, ConceptResult};

/// File names written into the output directory.
pub mod files {
    pub const CLIMATES: &str = "climates.csv";
    pub const TIPPING: &str = "tipping_points.csv";
    pub const SIZING: &str = "sizing.csv";
    pub const REQUIRED: &str = "sizing_required.csv";
    pub const FIG11: &str = "fig11_climates.svg";
    pub const FIG12: &str = "fig12_sizing.svg";
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => String::new(),
    }
}

/// The key figures of one concept at one window.
#[derive(Debug, Clone, Copy)]
pub struct Figures {
    pub mean_power_w: f64,
    pub energy_kwh: f64,
    pub ppd_pct: f64,
    pub unmet_h: u64,
}

pub fn figures(c: &ClimateResult, st: &Stats) -> Figures {
    let p = st.p_tot_w.annual();
    Figures {
        mean_power_w: p,
        energy_kwh: c.kwh_per_year(p),
        ppd_pct: st.ppd_pct.annual(),
        unmet_h: st.unmet_h(),
    }
}

/// The concepts of a climate at window `w`, best first: fewest unmet
/// hours, then least energy.
pub fn ranking(c: &ClimateResult, w: usize) -> Vec<(&ConceptResult, Figures)> {
    let mut v: Vec<_> = c.concepts.iter().map(|k| (k, figures(c, &k.by_window[w].1))).collect();
    v.sort_by(|a, b| {
        a.1.unmet_h
            .cmp(&b.1.unmet_h)
            .then(a.1.energy_kwh.total_cmp(&b.1.energy_kwh))
    });
    v
}

/// The concept whose system heats with unit `heater`, with or without
/// backup, without panels.
pub fn find<'a>(s: &ClimateStudy, c: &'a ClimateResult, heater: &str, backup: bool) -> Option<&'a ConceptResult> {
    c.concepts.iter().find(|k| {
        let sys = &s.systems[k.system];
        s.config.systems[sys.spec].heating == heater && sys.with_backup == backup && !k.radiant
    })
}

/// One row of the tipping-point table.
#[derive(Debug, Clone)]
pub struct Tipping {
    pub climate: usize,
    pub winner: String,
    pub winner_fig: Figures,
    pub runner_up: Option<(String, Figures)>,
    pub ptc_ac: Option<Figures>,
    pub r744: Option<Figures>,
    pub r134a: Option<Figures>,
}

pub fn tipping(s: &ClimateStudy, w: usize) -> Vec<Tipping> {
    s.climates
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let r = ranking(c, w);
            let fig = |k: Option<&ConceptResult>| k.map(|k| figures(c, &k.by_window[w].1));
            Tipping {
                climate: i,
                winner: r[0].0.label.clone(),
                winner_fig: r[0].1,
                runner_up: r.get(1).map(|x| (x.0.label.clone(), x.1)),
                ptc_ac: fig(find(s, c, "ptc", false)),
                r744: fig(find(s, c, "r744", true)),
                r134a: fig(find(s, c, "r134a", true)),
            }
        })
        .collect()
}

/// Saving of `improved` over `reference` (%).
pub fn pct_saving(reference: f64, improved: f64) -> f64 {
    100.0 * (1.0 - improved / reference)
}

/// `climates.csv`: every climate × window × concept.
pub fn climates_csv(s: &ClimateStudy) -> String {
    let mut out = String::from(
        "climate_id,climate,class,pmv_half_width,concept,system,radiant,a_rh_m2,t_rh_c,mean_power_w,\
         energy_kwh_per_bus_year,mean_ppd_pct,unmet_heating_h,unmet_cooling_h,worst_pmv,\
         backup_energy_kwh_per_bus_year,rh_on_h,hours,failed_h\n",
    );
    for c in &s.climates {
        for (w, &hw) in s.half_widths.iter().enumerate() {
            for k in &c.concepts {
                let (rc, st) = &k.by_window[w];
                let f = figures(c, st);
                let _ = writeln!(
                    out,
                    "{},\"{}\",\"{}\",{hw},\"{}\",\"{}\",{},{},{},{:.3},{:.1},{:.4},{},{},{},{:.1},{},{},{}",
                    c.spec.id,
                    c.spec.name,
                    c.spec.class,
                    k.label,
                    s.systems[k.system].label,
                    k.radiant,
                    opt(rc.map(|r| r.a_rh_m2), 4),
                    opt(rc.map(|r| r.t_rh_c), 1),
                    f.mean_power_w,
                    f.energy_kwh,
                    f.ppd_pct,
                    st.unmet_heating_h,
                    st.unmet_cooling_h,
                    opt(st.worst_pmv, 4),
                    c.kwh_per_year(st.p_backup_w.annual()),
                    st.rh_on_h,
                    st.hours,
                    st.failed_h
                );
            }
        }
    }
    out
}

/// `tipping_points.csv`.
pub fn tipping_csv(s: &ClimateStudy) -> String {
    let mut out = String::from(
        "pmv_half_width,climate_id,winner,winner_kwh,winner_unmet_h,runner_up,runner_up_kwh,margin_pct,\
         ptc_ac_kwh,saving_vs_ptc_ac_pct,r744_backup_kwh,r134a_backup_kwh,r744_vs_r134a_pct\n",
    );
    for (w, &hw) in s.half_widths.iter().enumerate() {
        for t in tipping(s, w) {
            let c = &s.climates[t.climate];
            let (ru, ru_kwh, margin) = match &t.runner_up {
                Some((l, f)) => (
                    l.clone(),
                    Some(f.energy_kwh),
                    Some(pct_saving(f.energy_kwh, t.winner_fig.energy_kwh)),
                ),
                None => (String::new(), None, None),
            };
            let _ = writeln!(
                out,
                "{hw},{},\"{}\",{:.1},{},\"{}\",{},{},{},{},{},{},{}",
                c.spec.id,
                t.winner,
                t.winner_fig.energy_kwh,
                t.winner_fig.unmet_h,
                ru,
                opt(ru_kwh, 1),
                opt(margin, 3),
                opt(t.ptc_ac.map(|f| f.energy_kwh), 1),
                opt(t.ptc_ac.map(|f| pct_saving(f.energy_kwh, t.winner_fig.energy_kwh)), 3),
                opt(t.r744.map(|f| f.energy_kwh), 1),
                opt(t.r134a.map(|f| f.energy_kwh), 1),
                opt(
                    t.r744
                        .zip(t.r134a)
                        .map(|(a, b)| 100.0 * (a.energy_kwh / b.energy_kwh - 1.0)),
                    3
                )
            );
        }
    }
    out
}

/// `sizing.csv` and `sizing_required.csv`.
pub fn sizing_csv(s: &ClimateStudy) -> (String, String) {
    let mut a = String::from(
        "climate_id,unit,q_heat_rated_w,backup,mean_power_w,energy_kwh_per_bus_year,mean_ppd_pct,\
         unmet_heating_h,unmet_cooling_h,worst_pmv,backup_energy_kwh_per_bus_year\n",
    );
    let mut b = String::from("climate_id,unit,backup,min_q_heat_rated_w,at_t_amb_c,at_q_need_w,cut_out_short_h\n");
    for c in &s.climates {
        for cell in &c.sizing {
            let f = figures(c, &cell.stats);
            let _ = writeln!(
                a,
                "{},\"{}\",{},{},{:.3},{:.1},{:.4},{},{},{},{:.1}",
                c.spec.id,
                cell.unit,
                cell.q_rated_w,
                cell.with_backup,
                f.mean_power_w,
                f.energy_kwh,
                f.ppd_pct,
                cell.stats.unmet_heating_h,
                cell.stats.unmet_cooling_h,
                opt(cell.stats.worst_pmv, 4),
                c.kwh_per_year(cell.stats.p_backup_w.annual())
            );
        }
        for r in &c.required {
            let _ = writeln!(
                b,
                "{},\"{}\",{},{},{},{},{}",
                c.spec.id,
                r.unit,
                r.with_backup,
                opt(r.q_rated_w, 1),
                opt(r.at_t_amb_c, 2),
                opt(r.at_q_need_w, 1),
                r.cut_out_short_h
            );
        }
    }
    (a, b)
}

fn stats_json(c: &ClimateResult, st: &Stats) -> Value {
    let f = figures(c, st);
    json!({
        "mean_power_w": f.mean_power_w,
        "energy_kwh_per_bus_year": f.energy_kwh,
        "mean_ppd_pct": f.ppd_pct,
        "unmet_heating_h": st.unmet_heating_h,
        "unmet_cooling_h": st.unmet_cooling_h,
        "worst_pmv": st.worst_pmv,
        "backup_energy_kwh_per_bus_year": c.kwh_per_year(st.p_backup_w.annual()),
        "rh_on_h": st.rh_on_h,
        "hours": st.hours,
        "failed_h": st.failed_h,
    })
}

/// The `climates` object of `summary.json`.
pub fn summary_json(s: &ClimateStudy) -> Value {
    let climates: Vec<Value> = s
        .climates
        .iter()
        .map(|c| {
            let concepts: Vec<Value> = c
                .concepts
                .iter()
                .map(|k| {
                    let by_window: Vec<Value> = s
                        .half_widths
                        .iter()
                        .zip(&k.by_window)
                        .map(|(hw, (rc, st))| {
                            let mut v = stats_json(c, st);
                            v["pmv_half_width"] = json!(hw);
                            v["radiant"] = json!(rc);
                            v
                        })
                        .collect();
                    json!({"label": k.label, "system": s.systems[k.system].label, "radiant": k.radiant, "by_window": by_window})
                })
                .collect();
            let sizing: Vec<Value> = c
                .sizing
                .iter()
                .map(|x| {
                    let mut v = stats_json(c, &x.stats);
                    v["unit"] = json!(x.unit);
                    v["q_heat_rated_w"] = json!(x.q_rated_w);
                    v["backup"] = json!(x.with_backup);
                    v
                })
                .collect();
            json!({
                "id": c.spec.id,
                "name": c.spec.name,
                "class": c.spec.class,
                "weather_file": c.spec.weather_file,
                "format": c.format.as_str(),
                "site": c.site,
                "lat_deg": c.place.lat_deg,
                "lon_deg": c.place.lon_deg,
                "utc_offset_h": c.place.clock.utc_offset_h,
                "dst": c.place.clock.dst.as_str(),
                "scenarios": c.scenarios,
                "service_hours": c.service_hours,
                "mean_t_amb_c": c.mean_t_amb_c,
                "min_t_amb_c": c.min_t_amb_c,
                "max_t_amb_c": c.max_t_amb_c,
                "hours_below_minus_15_c": c.hours_below_minus_15_c,
                "hours_above_30_c": c.hours_above_30_c,
                "peak_heat_w": c.peak_heat_w.0,
                "peak_heat_at_t_amb_c": c.peak_heat_w.1,
                "peak_cool_w": c.peak_cool_w.0,
                "peak_cool_at_t_amb_c": c.peak_cool_w.1,
                "sun_shift_min": c.sun_shift_min,
                "concepts": concepts,
                "sizing": sizing,
                "sizing_required": c.required,
                "runtime_s": c.runtime_s,
            })
        })
        .collect();
    let tipping: Vec<Value> = s
        .half_widths
        .iter()
        .enumerate()
        .flat_map(|(w, hw)| {
            tipping(s, w).into_iter().map(move |t| {
                json!({
                    "pmv_half_width": hw,
                    "climate": t.climate,
                    "winner": t.winner,
                    "winner_energy_kwh_per_bus_year": t.winner_fig.energy_kwh,
                    "winner_unmet_h": t.winner_fig.unmet_h,
                    "runner_up": t.runner_up.as_ref().map(|r| &r.0),
                    "runner_up_energy_kwh_per_bus_year": t.runner_up.as_ref().map(|r| r.1.energy_kwh),
                })
            })
        })
        .collect();
    json!({
        "file": s.file,
        "quick": s.quick,
        "ventilated": s.ventilated,
        "pmv_half_widths": s.half_widths,
        "climates": climates,
        "tipping_points": tipping,
        "runtime_s": s.runtime_s,
    })
}
