//! The climate study's figures (plotters' SVG backend): the annual energy
//! per climate and concept at the comparison window (Fig. 11), and the
//! sizing sweep's annual energy and unmet hours against the heat pump's
//! rated heating capacity (Fig. 12).

use plotters::prelude::*;

use super::ClimateStudy;
use super::report::{figures, find};
use crate::study::plot_style::{Frame, chart, cycled, draw_axes, draw_dots, draw_legend, err, line_key, svg_figure};

/// (climate index, unit index, points) of one line.
type Lines = Vec<(usize, usize, Vec<(f64, f64)>)>;

/// Colours of the concepts (Fig. 11) and climates (Fig. 12), 0xRRGGBB.
const PALETTE_RGB: [u32; 8] = [
    0xc81e1e, 0x787878, 0x1450c8, 0x00968c, 0xf08c00, 0x823caa, 0x5aa028, 0x1e1e1e,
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
    svg_figure((1000, 620), |root| {
        let n = s.climates.len() as f64;
        let names: Vec<String> = s.climates.iter().map(|c| c.spec.name.clone()).collect();
        let caption = format!(
            "Annual HVAC energy per climate and concept, PMV ±{} (hollow: hours unmet)",
            s.half_widths[0]
        );
        let frame = Frame::new(18, 14, 50, 60);
        let mut c = chart(root, caption, frame, 0.0..n, 0.0..y_max)?;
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
            let color = cycled(&PALETTE_RGB, b);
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
        draw_legend(&mut c, SeriesLabelPosition::UpperRight)
    })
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
    let frame = Frame::new(16, 12, 38, 64);
    svg_figure((1000, 820), |root| {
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
            let mut c = chart(area, caption, frame, x_range.0..x_range.1, 0.0..top(data))?;
            draw_axes(&mut c, "rated heating capacity of the heat pump (kW)", y_desc)?;
            for (ci, ui, pts) in data.iter() {
                let color = cycled(&PALETTE_RGB, *ci);
                let line = c
                    .draw_series(LineSeries::new(
                        pts.clone(),
                        color.stroke_width(if *ui == 0 { 2 } else { 1 }),
                    ))
                    .map_err(err)?;
                if *ui == 0 {
                    let name = s.climates[*ci].spec.name.clone();
                    line.label(name).legend(line_key(color, 16, 2));
                }
                if *ui == 0 {
                    draw_dots(&mut c, pts, 3, color.filled())?;
                } else {
                    c.draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 4, color.filled())))
                        .map_err(err)?;
                }
            }
            draw_legend(&mut c, SeriesLabelPosition::UpperRight)?;
        }
        Ok(())
    })
}
