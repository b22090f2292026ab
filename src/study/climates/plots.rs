//! The climate study's figures (plotters' SVG backend): the annual energy
//! per climate and concept at the comparison window (Fig. 11), and the
//! sizing sweep's annual energy and unmet hours against the heat pump's
//! rated heating capacity (Fig. 12).

use plotters::prelude::*;

use super::ClimateStudy;
use super::report::{figures, find};

/// (climate index, unit index, points) of one line.
type Lines = Vec<(usize, usize, Vec<(f64, f64)>)>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(200, 30, 30),
    RGBColor(120, 120, 120),
    RGBColor(20, 80, 200),
    RGBColor(0, 150, 140),
    RGBColor(240, 140, 0),
    RGBColor(130, 60, 170),
    RGBColor(90, 160, 40),
    RGBColor(30, 30, 30),
];

/// Fig. 11: grouped bars, one group per climate, one bar per concept
/// without panels (PTC-AC and every heat pump with its backup); a bar
/// with unmet hours is drawn hollow.
pub fn climates_svg(s: &ClimateStudy) -> Result<String, String> {
    let heaters: Vec<(String, bool)> = s
        .config
        .systems
        .iter()
        .map(|sys| (sys.heating.clone(), sys.backup.is_some()))
        .collect();
    let bars: Vec<Vec<(String, f64, u64)>> = s
        .climates
        .iter()
        .map(|c| {
            heaters
                .iter()
                .filter_map(|(h, b)| {
                    let k = find(s, c, h, *b)?;
                    let f = figures(c, &k.by_window[0].1);
                    Some((k.label.clone(), f.energy_kwh / 1000.0, f.unmet_h))
                })
                .collect()
        })
        .collect();
    let n_bars = bars.first().map_or(0, Vec::len).max(1);
    let y_max = bars.iter().flatten().map(|b| b.1).fold(0.0f64, f64::max).max(1.0) * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 620)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let n = s.climates.len() as f64;
        let names: Vec<String> = s.climates.iter().map(|c| c.spec.name.clone()).collect();
        let mut c = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Annual HVAC energy per climate and concept, PMV ±{} (hollow: hours unmet)",
                    s.half_widths[0]
                ),
                ("sans-serif", 18),
            )
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..n, 0.0..y_max)
            .map_err(err)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(s.climates.len() * 2 + 1)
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
        let width = 0.8 / n_bars as f64;
        for b in 0..n_bars {
            let color = PALETTE[b % PALETTE.len()];
            let label = bars
                .iter()
                .find_map(|g| g.get(b).map(|x| x.0.clone()))
                .unwrap_or_default();
            let rects: Vec<Rectangle<(f64, f64)>> = bars
                .iter()
                .enumerate()
                .filter_map(|(i, g)| {
                    let (_, e, unmet) = g.get(b)?;
                    let x0 = i as f64 + 0.1 + b as f64 * width;
                    let style = if *unmet > 0 {
                        color.stroke_width(2)
                    } else {
                        color.filled()
                    };
                    Some(Rectangle::new([(x0, 0.0), (x0 + width * 0.9, *e)], style))
                })
                .collect();
            c.draw_series(rects)
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], color.filled()));
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Fig. 12: per climate, the annual energy with the backup (top) and the
/// unmet heating hours without it (bottom) against the rated heating
/// capacity, for the first two units of `[sizing]` (circles, triangles).
pub fn sizing_svg(s: &ClimateStudy) -> Result<String, String> {
    let units: Vec<String> = s
        .climates
        .first()
        .map(|c| {
            let mut u: Vec<String> = Vec::new();
            for cell in &c.sizing {
                if !u.contains(&cell.unit) {
                    u.push(cell.unit.clone());
                }
            }
            u.into_iter().take(2).collect()
        })
        .unwrap_or_default();
    let series = |backup: bool, value: &dyn Fn(&super::ClimateResult, &super::sizing::SizingCell) -> f64| {
        let mut out: Lines = Vec::new();
        for (ci, c) in s.climates.iter().enumerate() {
            for (ui, u) in units.iter().enumerate() {
                let pts: Vec<(f64, f64)> = c
                    .sizing
                    .iter()
                    .filter(|x| &x.unit == u && x.with_backup == backup)
                    .map(|x| (x.q_rated_w / 1000.0, value(c, x)))
                    .collect();
                out.push((ci, ui, pts));
            }
        }
        out
    };
    let energy = series(true, &|c, x| figures(c, &x.stats).energy_kwh / 1000.0);
    let unmet = series(false, &|_, x| x.stats.unmet_heating_h as f64);
    let x_range = s
        .config
        .sizing
        .q_heat_rated_w
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
            (a.min(q / 1000.0), b.max(q / 1000.0))
        });
    let top = |v: &Lines| {
        v.iter()
            .flat_map(|x| x.2.iter().map(|p| p.1))
            .fold(0.0f64, f64::max)
            .max(1.0)
            * 1.08
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (upper, lower) = root.split_vertically(410);
        for (area, data, y_desc, caption) in [
            (
                &upper,
                &energy,
                "MWh per bus and year",
                format!(
                    "Annual energy with the backup heater, PMV ±{} ({})",
                    s.config.sizing.half_width,
                    units.join(": circles; ") + ": triangles"
                ),
            ),
            (
                &lower,
                &unmet,
                "unmet heating hours",
                "Hours the heat pump alone cannot hold the window (no backup)".to_string(),
            ),
        ] {
            let mut c = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(38)
                .y_label_area_size(64)
                .build_cartesian_2d(x_range.0..x_range.1, 0.0..top(data))
                .map_err(err)?;
            c.configure_mesh()
                .x_desc("rated heating capacity of the heat pump (kW)")
                .y_desc(y_desc)
                .draw()
                .map_err(err)?;
            for (ci, ui, pts) in data.iter() {
                let color = PALETTE[*ci % PALETTE.len()];
                let line = c
                    .draw_series(LineSeries::new(
                        pts.clone(),
                        color.stroke_width(if *ui == 0 { 2 } else { 1 }),
                    ))
                    .map_err(err)?;
                if *ui == 0 {
                    let name = s.climates[*ci].spec.name.clone();
                    line.label(name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
                }
                if *ui == 0 {
                    c.draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                        .map_err(err)?;
                } else {
                    c.draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 4, color.filled())))
                        .map_err(err)?;
                }
            }
            c.configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .draw()
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
