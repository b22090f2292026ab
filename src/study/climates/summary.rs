//! The "Climates" and "Sizing" sections of `summary.md`: the tipping-point
//! table, R744 against R134a with the reason the numbers give, what the
//! panels bring, every concept in every climate, and the sizing table with
//! the smallest capacities, each with its figure.

use std::fmt::Write as _;

use super::ClimateStudy;
use super::report::{Figures, figures, files, pct_saving, tipping};
use crate::hvac::{CopSpec, HvacUnit};

/// A signed percentage with one decimal, never "−0.0".
fn signed_pct(x: f64) -> String {
    let r = (x * 10.0).round() / 10.0;
    if r == 0.0 {
        "±0.0 %".into()
    } else {
        format!("{r:+.1} %")
    }
}

fn mwh(kwh: f64) -> String {
    format!("{:.1}", kwh / 1000.0)
}

fn cell(f: &Figures) -> String {
    if f.unmet_h > 0 {
        format!("{} ({} h unmet)", mwh(f.energy_kwh), f.unmet_h)
    } else {
        mwh(f.energy_kwh)
    }
}

/// The ambient temperature (°C) below which an anchor `cop` measured at a
/// cabin temperature `t_cab_c` would put a Carnot-fraction curve above
/// `other` (same T_ref and approach), if both are anchored alike.
fn crossover_anchor_t_amb_c(unit: &HvacUnit, other: &HvacUnit) -> Option<f64> {
    let spec = |u: &HvacUnit| match u.file.heating.as_ref().map(|h| &h.cop) {
        Some(CopSpec::Anchored {
            anchor_cop,
            anchor_t_amb_c,
            anchor_t_cab_c,
            t_ref_k,
            approach_k,
            ..
        }) => Some((*anchor_cop, *anchor_t_amb_c, *anchor_t_cab_c, *t_ref_k, *approach_k)),
        _ => None,
    };
    let (a, _, t_cab, t_ref, appr) = spec(unit)?;
    let (b, b_amb, b_cab, t_ref2, appr2) = spec(other)?;
    if t_ref != t_ref2 || appr != appr2 {
        return None;
    }
    // Same form: the curves are η·T_ref/(lift + approach); `unit` is above
    // `other` where its η is larger, i.e. where a·(L + appr) > b·(L_b + appr).
    let eta_other = b * ((b_cab - b_amb) + appr);
    let lift = eta_other / a - appr;
    Some(t_cab - lift)
}

/// The "Climates" and "Sizing" sections of `summary.md`, one function per
/// part, in this order.
pub fn summary_md(s: &ClimateStudy) -> String {
    let mut m = String::new();
    climates_intro(&mut m, s);
    tipping_points(&mut m, s);
    r744_against_r134a(&mut m, s);
    radiant_panels(&mut m, s);
    every_concept(&mut m, s);
    sizing(&mut m, s);
    m
}

/// The "Climates" heading: what was run, the units' capacities, and the
/// climates whose sun had to be shifted to match their irradiances.
fn climates_intro(m: &mut String, s: &ClimateStudy) {
    let _ = writeln!(m, "## Climates: which concept wins where\n");
    let _ = writeln!(
        m,
        "The same bus{}, service and passengers in {} climates (`{}`{}), every hour solved for {} concepts: \
         each HVAC system (config/hvac/) with and without its PTC backup heater, with and without radiant \
         panels (the configuration of {} that draws least per climate). Capacities: the unit files' rated \
         heating and cooling capacity times their fraction of the ambient temperature; hours where even the \
         backup cannot hold the window are unmet (counted, with their PMV, not failures). Energy: the Sec. 4.3 \
         annual mean power × the service hours, in MWh per bus and year. Runtime {:.1} s for all climates.\n",
        if s.ventilated {
            " with its cabin air (**ventilated**: the water and CO2 balances at each hour's outdoor humidity, \
             the fixed fresh air per passenger, the coil's latent heat priced with the sensible)"
        } else {
            " (the paper's dry cabin, the doors its only air exchange)"
        },
        s.climates.len(),
        s.file.display(),
        if s.quick {
            ", **quick run**: every 20th hour"
        } else {
            ""
        },
        s.climates.first().map_or(0, |c| c.concepts.len()),
        s.config
            .radiant
            .edge_scales
            .iter()
            .flat_map(|e| s
                .config
                .radiant
                .t_rh_c
                .iter()
                .map(move |t| format!("{:.0} m² at {t:.0} °C", 4.0 * e * e)))
            .collect::<Vec<_>>()
            .join(", "),
        s.runtime_s
    );
    let caps: Vec<String> = s
        .units
        .iter()
        .map(|(n, u)| {
            let part = |c: &crate::hvac::Capacity, at: f64| {
                c.q_rated_w.map_or("unlimited".to_string(), |_| {
                    format!("{:.0} kW at {at:.0} °C", c.max_w(at) / 1000.0)
                })
            };
            let mut v = Vec::new();
            if let Some((_, c)) = &u.heating {
                v.push(format!("heating {}", part(c, 0.0)));
            }
            if let Some((_, c)) = &u.cooling {
                v.push(format!("cooling {}", part(c, 35.0)));
            }
            format!("{n}: {}", v.join(", "))
        })
        .collect();
    let _ = writeln!(m, "Units (config/hvac/): {}.\n", caps.join("; "));
    for c in s.climates.iter().filter(|c| c.sun_shift_min != 0) {
        let _ = writeln!(
            m,
            "{}: the file's irradiances close GHI = sin β·DNI + DHI with the sun {} min from the middle of each \
             stamped hour (the start of the hour for −30), so the sun is taken there (weather::align_sun).\n",
            c.spec.name, c.sun_shift_min
        );
    }
}

/// The tipping-point table at the first window: the winner per climate
/// and by how much.
fn tipping_points(m: &mut String, s: &ClimateStudy) {
    let hw = s.half_widths[0];
    let _ = writeln!(m, "### Tipping points at PMV ±{hw}\n");
    let _ = writeln!(
        m,
        "| climate | class | T∞ mean (min … max) | hours < −15 °C / > 30 °C | PTC-AC | R744 HP + backup | R134a HP + backup | winner | by how much |"
    );
    let _ = writeln!(m, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for t in tipping(s, 0) {
        let c = &s.climates[t.climate];
        let margin = match &t.runner_up {
            Some((l, f)) => {
                let vs_ptc = match t.ptc_ac {
                    Some(p) if l != "PTC-AC" && t.winner != "PTC-AC" => format!(
                        "; {:.0} % less than PTC-AC",
                        pct_saving(p.energy_kwh, t.winner_fig.energy_kwh)
                    ),
                    _ => String::new(),
                };
                let fewer = if f.unmet_h > t.winner_fig.unmet_h {
                    format!(", {} fewer unmet hours", f.unmet_h - t.winner_fig.unmet_h)
                } else {
                    String::new()
                };
                format!(
                    "{} energy against {l}{fewer}{vs_ptc}",
                    signed_pct(-pct_saving(f.energy_kwh, t.winner_fig.energy_kwh))
                )
            }
            None => String::new(),
        };
        let _ = writeln!(
            m,
            "| {} | {} | {:.1} °C ({:.0} … {:.0}) | {} / {} | {} | {} | {} | **{}**{} | {} |",
            c.spec.name,
            c.spec.class,
            c.mean_t_amb_c,
            c.min_t_amb_c,
            c.max_t_amb_c,
            c.hours_below_minus_15_c,
            c.hours_above_30_c,
            t.ptc_ac.map_or("–".into(), |f| cell(&f)),
            t.r744.map_or("–".into(), |f| cell(&f)),
            t.r134a.map_or("–".into(), |f| cell(&f)),
            t.winner,
            if t.winner_fig.unmet_h > 0 {
                format!(" ({} h unmet)", t.winner_fig.unmet_h)
            } else {
                String::new()
            },
            margin
        );
    }
    let _ = writeln!(m);
}

/// R744 against R134a: where each wins, and why the numbers say so.
fn r744_against_r134a(m: &mut String, s: &ClimateStudy) {
    let units = &s.units;
    let tips = tipping(s, 0);
    let (mut r744_wins, mut r134a_wins) = (Vec::new(), Vec::new());
    for t in &tips {
        if let (Some(a), Some(b)) = (t.r744, t.r134a) {
            let name = &s.climates[t.climate].spec.name;
            let d = 100.0 * (a.energy_kwh / b.energy_kwh - 1.0);
            let why = if a.unmet_h != b.unmet_h {
                format!(
                    "unmet hours {} against {}, energy {}",
                    a.unmet_h,
                    b.unmet_h,
                    signed_pct(d)
                )
            } else {
                format!("energy {}", signed_pct(d))
            };
            if a.unmet_h < b.unmet_h || (a.unmet_h == b.unmet_h && a.energy_kwh < b.energy_kwh) {
                r744_wins.push(format!("{name} ({why})"));
            } else {
                r134a_wins.push(format!("{name} ({why})"));
            }
        }
    }
    let _ = writeln!(
        m,
        "**R744 against R134a** (both with the backup, no panels; fewer unmet hours first, then less energy; \
         R744's figures first): R744 wins in {}; \
         R134a wins in {}.",
        if r744_wins.is_empty() {
            "no climate".into()
        } else {
            r744_wins.join(", ")
        },
        if r134a_wins.is_empty() {
            "no climate".into()
        } else {
            r134a_wins.join(", ")
        }
    );
    let unit = |n: &str| units.iter().find(|u| u.0 == n).map(|u| &u.1);
    if let (Some(r744), Some(r134a)) = (unit("r744"), unit("r134a")) {
        match crossover_anchor_t_amb_c(r744, r134a) {
            Some(t) => {
                let cut = |u: &HvacUnit| {
                    u.heating
                        .as_ref()
                        .and_then(|h| h.1.t_amb_min_c)
                        .map_or("never".into(), |x| format!("below {x:.0} °C"))
                };
                let bus_ac = crate::physics::cop::CopModel {
                    heating: crate::physics::config::Heating::Hp,
                    heat_pump: crate::physics::config::BusConfig::bundled().hvac.heat_pump,
                    air_conditioner: crate::physics::config::BusConfig::bundled().hvac.air_conditioner,
                };
                let cool_ratio = r744.cooling.as_ref().map(|(c, _)| {
                    let m744 = crate::physics::cop::CopModel {
                        air_conditioner: c.clone(),
                        ..bus_ac.clone()
                    };
                    m744.cooling_cop(-10.0) / bus_ac.cooling_cop(-10.0)
                });
                let _ = writeln!(
                    m,
                    " Why: both curves have the same Carnot-fraction form, so their ratio is fixed by the anchors \
                     (config/hvac/r744.toml, r134a.toml) and the R744 curve lies below the R134a curve at every \
                     lift; it would lie above it only if Konvekta's test (the R744 anchor) had run at an ambient \
                     below {t:.1} °C. Where R744 wins, it wins by capacity: R134a is cut out {} and loses capacity \
                     faster, so the PTC backup (COP 1) heats those hours, while R744 is cut out {}. In cooling, R744's \
                     COP is {} that of the bus file's AC at 35 °C outside and 25 °C inside, which is what it loses \
                     in warm climates.",
                    cut(r134a),
                    cut(r744),
                    cool_ratio.map_or("assumed equal to".into(), |r| format!("{:.0} % of", 100.0 * r))
                );
            }
            None => {
                let _ = writeln!(m);
            }
        }
    }
    let _ = writeln!(m);
}

/// The largest saving the radiant panels bring to any concept, per climate.
fn radiant_panels(m: &mut String, s: &ClimateStudy) {
    let mut rh_lines = Vec::new();
    for c in &s.climates {
        let best_gain = c
            .concepts
            .iter()
            .filter(|k| k.radiant)
            .filter_map(|k| {
                let plain = c.concepts.iter().find(|o| !o.radiant && o.system == k.system)?;
                let (a, b) = (figures(c, &plain.by_window[0].1), figures(c, &k.by_window[0].1));
                Some((pct_saving(a.energy_kwh, b.energy_kwh), k.label.clone()))
            })
            .fold(
                (f64::NEG_INFINITY, String::new()),
                |acc, x| if x.0 > acc.0 { x } else { acc },
            );
        rh_lines.push(format!("{} {:.1} % ({})", c.spec.name, best_gain.0, best_gain.1));
    }
    let _ = writeln!(
        m,
        "**Radiant panels**: the largest saving they bring to any concept, per climate: {}.\n",
        rh_lines.join("; ")
    );
}

/// Every concept in every climate at the first window, the winners at the
/// other windows, and figure 11.
fn every_concept(m: &mut String, s: &ClimateStudy) {
    let hw = s.half_widths[0];
    let _ = writeln!(
        m,
        "### Every concept, MWh per bus and year at PMV ±{hw} (unmet hours in brackets)\n"
    );
    let mut head = String::from("| concept |");
    let mut rule = String::from("| --- |");
    for c in &s.climates {
        let _ = write!(head, " {} |", c.spec.name);
        rule.push_str(" --- |");
    }
    let _ = writeln!(m, "{head}\n{rule}");
    if let Some(first) = s.climates.first() {
        for (i, k) in first.concepts.iter().enumerate() {
            let mut row = format!("| {} |", k.label);
            for c in &s.climates {
                let f = figures(c, &c.concepts[i].by_window[0].1);
                let _ = write!(row, " {} |", cell(&f));
            }
            let _ = writeln!(m, "{row}");
        }
    }
    let _ = writeln!(m);
    if s.half_widths.len() > 1 {
        for (w, &hw2) in s.half_widths.iter().enumerate().skip(1) {
            let winners: Vec<String> = tipping(s, w)
                .iter()
                .map(|t| format!("{}: {}", s.climates[t.climate].spec.name, t.winner))
                .collect();
            let _ = writeln!(m, "At PMV ±{hw2} the winners are: {}.\n", winners.join("; "));
        }
    }
    let _ = writeln!(m, "![Energy per climate and concept]({})\n", files::FIG11);
}

/// The "Sizing" heading: the sweep, the peak heat per climate, the
/// smallest capacities, figure 12 and the files.
fn sizing(m: &mut String, s: &ClimateStudy) {
    let units = &s.units;
    let shw = s.config.sizing.half_width;
    let _ = writeln!(m, "## Sizing: the heat pump's heating capacity\n");
    let _ = writeln!(
        m,
        "Each heat pump of `[sizing]` with its rated heating capacity swept over {} … {} kW (its capacity curve \
         scaled), without panels, at PMV ±{shw}. The smallest capacity with no unmet heating hour is exact: \
         the largest (heat needed − backup) / capacity fraction over the year's heating hours (sizing.rs); \
         \"none\" where the unit is cut out in hours that need more than the backup gives.\n",
        s.config.sizing.q_heat_rated_w.first().map_or(0.0, |q| q / 1000.0),
        s.config.sizing.q_heat_rated_w.last().map_or(0.0, |q| q / 1000.0)
    );
    let peaks: Vec<String> = s
        .climates
        .iter()
        .map(|c| {
            format!(
                "{} {:.0} kW at {:.0} °C / {:.0} kW at {:.0} °C",
                c.spec.name,
                c.peak_heat_w.0 / 1000.0,
                c.peak_heat_w.1,
                c.peak_cool_w.0 / 1000.0,
                c.peak_cool_w.1
            )
        })
        .collect();
    let _ = writeln!(
        m,
        "Peak heating / cooling heat of an hour at PMV ±{shw} (no panels): {}.\n",
        peaks.join("; ")
    );
    let _ = writeln!(
        m,
        "| climate | unit | smallest capacity, no backup | with the {:.0} kW backup | set by the hour at | unmet hours at 30 kW, no backup |",
        units
            .iter()
            .find(|u| u.0 == s.config.sizing.backup)
            .and_then(|u| u.1.heating.as_ref())
            .and_then(|h| h.1.q_rated_w)
            .unwrap_or(0.0)
            / 1000.0
    );
    let _ = writeln!(m, "| --- | --- | --- | --- | --- | --- |");
    for c in &s.climates {
        for pair in c.required.chunks(2) {
            let (no, yes) = (&pair[0], &pair[1]);
            let q = |r: &super::sizing::Required| match r.q_rated_w {
                Some(q) if q <= 0.0 => "0 (the backup suffices)".to_string(),
                Some(q) => format!("{:.1} kW", q / 1000.0),
                None => format!("none ({} h with the unit cut out)", r.cut_out_short_h),
            };
            let at = match (no.at_t_amb_c, no.at_q_need_w) {
                (Some(t), Some(qn)) => format!("{t:.1} °C, {:.1} kW needed", qn / 1000.0),
                _ => "–".into(),
            };
            let at30 = c
                .sizing
                .iter()
                .find(|x| x.unit == no.unit && !x.with_backup && x.q_rated_w == 30_000.0)
                .map_or("–".into(), |x| x.stats.unmet_heating_h.to_string());
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {at} | {at30} |",
                c.spec.name,
                no.unit,
                q(no),
                q(yes)
            );
        }
    }
    let _ = writeln!(m);
    let _ = writeln!(
        m,
        "![Energy and unmet hours against the heating capacity]({})\n",
        files::FIG12
    );
    let _ = writeln!(
        m,
        "Files: `{}`, `{}`, `{}`, `{}`.\n",
        files::CLIMATES,
        files::TIPPING,
        files::SIZING,
        files::REQUIRED
    );
}
