//! The cabin-air study's outputs: one CSV row per climate and variant,
//! the monthly mean powers, the summary (Markdown and JSON) and the
//! figure (annual energy per climate and variant, and the cabin's mean
//! humidity), for `study --cabin-air`.

use std::fmt::Write as _;

use plotters::prelude::*;
use serde_json::{Value, json};

use super::{CabinAirStudy, ClimateCabinAir, RH_DRY_PCT, RH_HUMID_PCT, VARIANTS, VariantYear};
use crate::study::plot_style::{Frame, chart, cycled, draw_legend, err, svg_figure};

/// Output files in --out.
pub mod files {
    pub const TABLE: &str = "cabin_air.csv";
    pub const MONTHLY: &str = "cabin_air_monthly.csv";
    pub const SUMMARY_MD: &str = "cabin_air_summary.md";
    pub const SUMMARY_JSON: &str = "cabin_air_summary.json";
    pub const FIGURE: &str = "fig13_cabin_air.svg";
}

fn variant<'a>(c: &'a ClimateCabinAir, name: &str) -> Option<&'a VariantYear> {
    c.variants.iter().find(|v| v.variant == name)
}

/// A CSV field, quoted where it holds a comma or a quote (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Per baseline of `c`, the optimum's energy against the baseline's (%):
/// `dry` against the dry baseline, and `demand` against the baseline
/// with the fixed fresh-air rate.
pub fn baseline_savings(c: &ClimateCabinAir) -> Vec<(f64, f64)> {
    let e = |n: &str| variant(c, n).map_or(f64::NAN, |v| v.energy_kwh);
    c.baselines
        .iter()
        .map(|b| {
            (
                change_pct(e("dry"), b.dry.energy_kwh),
                change_pct(e("demand"), b.fixed.energy_kwh),
            )
        })
        .collect()
}

/// (a − b) / b in %.
fn change_pct(a: f64, b: f64) -> f64 {
    if b.abs() < 1e-9 { 0.0 } else { 100.0 * (a - b) / b }
}

pub fn table_csv(s: &CabinAirStudy) -> String {
    let mut out = String::from(
        "climate,variant,hours,unmet_h,energy_kwh,heating_kwh,cooling_kwh,latent_heat_kwh,mean_ppd_pct,\
         mean_rh_cab_pct,rh_below_20_h,rh_above_70_h,mean_co2_ppm,co2_above_limit_h,mean_fresh_air_m3_h,rh_defaulted_h\n",
    );
    for c in &s.climates {
        let baselines = c.baselines.iter().flat_map(|b| {
            [
                (format!("{} (dry)", b.name), &b.dry),
                (format!("{} (fixed)", b.name), &b.fixed),
            ]
        });
        let rows = c.variants.iter().map(|v| (v.variant.clone(), v)).chain(baselines);
        for (name, v) in rows {
            let _ = writeln!(
                out,
                "{},{},{},{},{:.1},{:.1},{:.1},{:.1},{:.2},{:.2},{},{},{:.1},{},{:.1},{}",
                c.id,
                csv_field(&name),
                v.hours,
                v.unmet_h,
                v.energy_kwh,
                v.heating_kwh,
                v.cooling_kwh,
                v.latent_heat_kwh,
                v.mean_ppd_pct,
                v.mean_rh_cab_pct,
                v.rh_below_20_h,
                v.rh_above_70_h,
                v.mean_co2_ppm,
                v.co2_above_limit_h,
                v.mean_fresh_air_m3_h,
                v.rh_defaulted_h
            );
        }
    }
    out
}

pub fn monthly_csv(s: &CabinAirStudy) -> String {
    let mut out = String::from("climate,variant,month,mean_p_tot_w\n");
    for c in &s.climates {
        for v in &c.variants {
            for (m, w) in v.monthly_mean_w.iter().enumerate() {
                if let Some(w) = w {
                    let _ = writeln!(out, "{},{},{},{:.1}", c.id, v.variant, m + 1, w);
                }
            }
        }
    }
    out
}

pub fn summary_md(s: &CabinAirStudy) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# The cabin air: dry against humid and ventilated\n");
    let _ = writeln!(
        md,
        "Every service hour of each climate's year at PMV {:+}…{:+}, the bus file's heating and panels{}. \
         `dry` is the paper's cabin (PMV at a fixed humidity, the doors the only air exchange); `fixed` adds the \
         cabin's water and CO2 balances at the hour's own humidity and the bus file's fresh air per passenger; \
         `demand` chooses the fresh air with the setpoints (CO2 ≤ {:.0} ppm, free cooling). Energy as Sec. 4.3 \
         averages it, MWh per bus over the year's service hours.\n",
        s.window.min,
        s.window.max,
        if s.quick { " (`--quick`: every 20th hour)" } else { "" },
        s.co2_limit_ppm
    );
    let _ = writeln!(
        md,
        "| climate | dry MWh | fixed MWh | fixed vs dry | demand MWh | demand vs fixed | latent heat of the coil (fixed) MWh | unmet h dry / fixed / demand | cabin RH fixed: mean, h < {RH_DRY_PCT:.0} %, h > {RH_HUMID_PCT:.0} % | CO2 h above the limit dry / fixed / demand |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for c in &s.climates {
        let (Some(d), Some(f), Some(m)) = (variant(c, "dry"), variant(c, "fixed"), variant(c, "demand")) else {
            continue;
        };
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:+.1} % | {:.2} | {:+.1} % | {:.2} | {} / {} / {} | {:.0} %, {}, {} | {} / {} / {} |",
            c.name,
            d.energy_kwh / 1000.0,
            f.energy_kwh / 1000.0,
            change_pct(f.energy_kwh, d.energy_kwh),
            m.energy_kwh / 1000.0,
            change_pct(m.energy_kwh, f.energy_kwh),
            f.latent_heat_kwh / 1000.0,
            d.unmet_h,
            f.unmet_h,
            m.unmet_h,
            f.mean_rh_cab_pct,
            f.rh_below_20_h,
            f.rh_above_70_h,
            d.co2_above_limit_h,
            f.co2_above_limit_h,
            m.co2_above_limit_h
        );
    }
    if s.climates.iter().any(|c| !c.baselines.is_empty()) {
        let _ = writeln!(
            md,
            "\n## Against today's controllers\n\nEach baseline curve held hour by hour on the dry bus and on the \
             ventilated one with the fixed fresh-air rate (today's buses); the optimum's energy against it: `dry` \
             against the dry baseline (the paper's comparison), `demand` against the fixed-air baseline (what a bus \
             with this product would save). MWh per bus and year.\n"
        );
        let _ = writeln!(
            md,
            "| climate | baseline | baseline dry MWh | optimum dry vs it | baseline fixed air MWh | demand vs it | fixed vs it | mean PPD baseline fixed air / demand | unmet h dry / fixed |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
        for c in &s.climates {
            let e = |n: &str| variant(c, n).map_or(f64::NAN, |v| v.energy_kwh);
            for (b, (dry_pct, demand_pct)) in c.baselines.iter().zip(baseline_savings(c)) {
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.2} | {:+.1} % | {:.2} | {:+.1} % | {:+.1} % | {:.1} / {:.1} % | {} / {} |",
                    c.name,
                    b.name,
                    b.dry.energy_kwh / 1000.0,
                    dry_pct,
                    b.fixed.energy_kwh / 1000.0,
                    demand_pct,
                    change_pct(e("fixed"), b.fixed.energy_kwh),
                    b.fixed.mean_ppd_pct,
                    variant(c, "demand").map_or(f64::NAN, |v| v.mean_ppd_pct),
                    b.dry.unmet_h,
                    b.fixed.unmet_h
                );
            }
        }
    }
    let _ = writeln!(
        md,
        "\nHours counted are the hours solved ({}).",
        if s.quick { "every 20th" } else { "all" }
    );
    md
}

pub fn summary_json(s: &CabinAirStudy) -> Value {
    json!({
        "quick": s.quick,
        "window": [s.window.min, s.window.max],
        "co2_limit_ppm": s.co2_limit_ppm,
        "variants": VARIANTS,
        "climates": s.climates.iter().map(|c| {
            let e = |n: &str| variant(c, n).map_or(f64::NAN, |v| v.energy_kwh);
            json!({
                "id": c.id,
                "name": c.name,
                "service_hours": c.service_hours,
                "fixed_vs_dry_pct": change_pct(e("fixed"), e("dry")),
                "demand_vs_fixed_pct": change_pct(e("demand"), e("fixed")),
                "variants": c.variants,
                "baselines": c.baselines.iter().zip(baseline_savings(c)).map(|(b, (d, m))| json!({
                    "name": b.name,
                    "dry": b.dry,
                    "fixed": b.fixed,
                    "optimum_dry_vs_baseline_dry_pct": d,
                    "demand_vs_baseline_fixed_pct": m,
                })).collect::<Vec<_>>(),
            })
        }).collect::<Vec<_>>(),
        "runtime_s": s.runtime_s,
    })
}

/// Colours of the variants, 0xRRGGBB: dry grey, fixed red, demand blue.
const PALETTE_RGB: [u32; 3] = [0x787878, 0xc81e1e, 0x1450c8];

/// Fig. 13: grouped bars of the annual energy per climate, one per
/// variant; a bar with unmet hours hollow.
pub fn figure_svg(s: &CabinAirStudy) -> Result<String, String> {
    let y_max = s
        .climates
        .iter()
        .flat_map(|c| c.variants.iter().map(|v| v.energy_kwh / 1000.0))
        .fold(0.0f64, f64::max)
        .max(1.0)
        * 1.15;
    let names: Vec<String> = s.climates.iter().map(|c| c.name.clone()).collect();
    svg_figure((1000, 620), |root| {
        let caption = format!(
            "Annual HVAC energy: dry cabin, fixed and demand-controlled fresh air, PMV ±{} (hollow: hours unmet)",
            s.window.max
        );
        let mut c = chart(
            root,
            caption,
            Frame::new(18, 14, 50, 60),
            0.0..names.len() as f64,
            0.0..y_max,
        )?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(names.len() * 2 + 1)
            .x_label_formatter(&|x| {
                let i = x.floor() as usize;
                if (x - x.floor() - 0.5).abs() < 1e-6 && i < names.len() {
                    names[i].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("MWh per bus and year")
            .draw()
            .map_err(err)?;
        let width = 0.8 / VARIANTS.len() as f64;
        for (b, name) in VARIANTS.iter().enumerate() {
            let color = cycled(&PALETTE_RGB, b);
            let rects: Vec<Rectangle<(f64, f64)>> = s
                .climates
                .iter()
                .enumerate()
                .filter_map(|(i, cl)| {
                    let v = variant(cl, name)?;
                    let x0 = i as f64 + 0.1 + b as f64 * width;
                    let style = if v.unmet_h > 0 {
                        color.stroke_width(2)
                    } else {
                        color.filled()
                    };
                    Some(Rectangle::new(
                        [(x0, 0.0), (x0 + width * 0.9, v.energy_kwh / 1000.0)],
                        style,
                    ))
                })
                .collect();
            c.draw_series(rects)
                .map_err(err)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        }
        draw_legend(&mut c, SeriesLabelPosition::UpperRight)
    })
}
