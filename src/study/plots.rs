//! The study's figures as SVG (plotters' SVG backend): the scenario
//! overview (paper Fig. 3), the monthly heat and power with the shares of
//! heating, cooling and passive hours (Fig. 7), the power–PPD Pareto
//! fronts (Fig. 8) and the one-at-a-time sensitivity (Fig. 9). Each
//! function returns the SVG text; `report` writes the files.

use plotters::prelude::*;

use super::StudyResults;
use super::clock::DayType;
use super::concepts::Family;
use super::plot_style::{
    Frame, chart, draw_axes, draw_dots, draw_labelled_line, draw_legend, err, padded_range, svg_figure,
};

type PlotResult<T> = Result<T, String>;

/// The frame of a figure's half (Figs. 3 and 7).
const HALF: Frame = Frame::new(18, 12, 36, 56);

/// The frame of a whole figure (Figs. 8 and 9; Fig. 9 widens the label area).
const WHOLE: Frame = Frame::new(18, 14, 40, 60);

const MONTHS: [&str; 12] = [
    "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
];

fn family_color(f: Family) -> RGBColor {
    match f {
        Family::PtcAc => RGBColor(200, 30, 30),
        Family::PtcAcRh => RGBColor(240, 140, 0),
        Family::HpAc => RGBColor(20, 80, 200),
        Family::HpAcRh => RGBColor(0, 160, 150),
    }
}

/// Fig. 3: ambient temperature over the year and the mean passengers by
/// hour of day and day type.
pub fn scenarios_svg(r: &StudyResults) -> PlotResult<String> {
    svg_figure((900, 720), |root| {
        let (top, bottom) = root.split_vertically(360);
        let pts: Vec<(f64, f64)> = r
            .set
            .scenarios
            .iter()
            .map(|s| {
                use chrono::Datelike;
                (s.local.ordinal() as f64, s.scenario.t_amb_c)
            })
            .collect();
        let (ylo, yhi) = padded_range(pts.iter().map(|p| p.1), 0.05);
        let caption = format!(
            "Scenarios: {} operating hours, ambient temperature",
            r.set.scenarios.len()
        );
        let mut c = chart(&top, caption, HALF, 0.0..367.0, ylo..yhi)?;
        draw_axes(&mut c, "day of the year (local time)", "T_inf (°C)")?;
        draw_dots(&mut c, &pts, 1, RGBColor(60, 60, 160).mix(0.35).filled())?;

        let (first, end) = (r.study.operation.first_hour_local, r.study.operation.end_hour_local);
        let mut lines = Vec::new();
        for (dt, color) in [
            (DayType::Weekday, RGBColor(20, 80, 200)),
            (DayType::Saturday, RGBColor(240, 140, 0)),
            (DayType::Sunday, RGBColor(200, 30, 30)),
        ] {
            let mut v = Vec::new();
            for h in first..end {
                let xs: Vec<f64> = r
                    .set
                    .scenarios
                    .iter()
                    .filter(|s| s.day_type == dt && s.hour_local == h)
                    .map(|s| s.scenario.passengers)
                    .collect();
                if !xs.is_empty() {
                    v.push((h as f64 + 0.5, xs.iter().sum::<f64>() / xs.len() as f64));
                }
            }
            lines.push((dt, color, v));
        }
        let ymax = lines.iter().flat_map(|l| l.2.iter().map(|p| p.1)).fold(1.0, f64::max) * 1.15;
        let caption = "Mean passengers on board by local hour";
        let mut c = chart(&bottom, caption, HALF, first as f64..end as f64, 0.0..ymax)?;
        draw_axes(&mut c, "local hour", "passengers")?;
        for (dt, color, v) in lines {
            draw_labelled_line(&mut c, v, color, 2, dt.as_str())?;
        }
        draw_legend(&mut c, SeriesLabelPosition::MiddleRight)
    })
}

/// Fig. 7: monthly mean Q_hvac and P_hvac (HP-AC and PTC-AC, no panels) at
/// the headline window, and the shares of heating, cooling and passive
/// scenarios.
pub fn monthly_svg(r: &StudyResults) -> PlotResult<String> {
    let eval = r.evaluation.as_ref().ok_or("no evaluation")?;
    let wi = r
        .half_widths
        .iter()
        .position(|&w| w == r.study.comfort.headline_half_width)
        .ok_or("no headline window")?;
    let hp = &eval.stats[1][wi];
    let ptc = &eval.stats[0][wi];
    let kw = |m: [Option<f64>; 12]| -> Vec<(f64, f64)> {
        m.iter()
            .enumerate()
            .filter_map(|(i, v)| v.map(|v| (i as f64 + 1.0, v / 1000.0)))
            .collect()
    };
    let series = [
        (
            "Q_hvac (heat, + heats)",
            RGBColor(200, 30, 30),
            kw(hp.q_hvac_w.monthly()),
        ),
        ("P_hvac HP-AC", RGBColor(20, 80, 200), kw(hp.p_hvac_w.monthly())),
        ("P_hvac PTC-AC", RGBColor(240, 140, 0), kw(ptc.p_hvac_w.monthly())),
    ];
    let (ylo, yhi) = padded_range(series.iter().flat_map(|s| s.2.iter().map(|p| p.1)).chain([0.0]), 0.08);
    svg_figure((900, 720), |root| {
        let (top, bottom) = root.split_vertically(400);
        let caption = format!(
            "Monthly means, PMV in [-{w}, {w}], no radiant heaters",
            w = r.study.comfort.headline_half_width
        );
        let mut c = chart(&top, caption, HALF, 0.5..12.5, ylo..yhi)?;
        draw_month_axes(&mut c, "kW")?;
        c.draw_series(LineSeries::new([(0.5, 0.0), (12.5, 0.0)], BLACK.mix(0.4)))
            .map_err(err)?;
        for (name, color, v) in series {
            draw_labelled_line(&mut c, v.clone(), color, 2, name)?;
            draw_dots(&mut c, &v, 3, color.filled())?;
        }
        draw_legend(&mut c, SeriesLabelPosition::UpperMiddle)?;

        let caption = "Share of scenarios (HP-AC): heating (red), cooling (blue), passive (grey)";
        let mut c = chart(&bottom, caption, HALF, 0.5..12.5, 0.0..100.0)?;
        draw_month_axes(&mut c, "%")?;
        let (h, co, pa) = (hp.heating.monthly(), hp.cooling.monthly(), hp.passive.monthly());
        let parts = [
            ("heating", RGBColor(200, 30, 30), h),
            ("cooling", RGBColor(20, 80, 200), co),
            ("passive", RGBColor(150, 150, 150), pa),
        ];
        let mut base = [0.0f64; 12];
        for (_, color, share) in parts {
            let bars: Vec<_> = (0..12)
                .filter_map(|i| {
                    share[i].map(|s| {
                        let (y0, y1) = (base[i], base[i] + 100.0 * s);
                        base[i] = y1;
                        let mut rect = Rectangle::new([(i as f64 + 0.6, y0), (i as f64 + 1.4, y1)], color.filled());
                        rect.set_margin(0, 0, 1, 1);
                        rect
                    })
                })
                .collect();
            c.draw_series(bars).map_err(err)?;
        }
        Ok(())
    })
}

/// Fig. 7's mesh: the months on x, `y_desc` on y.
fn draw_month_axes<'a, DB: DrawingBackend + 'a>(
    c: &mut super::plot_style::Chart<'a, DB>,
    y_desc: &str,
) -> PlotResult<()> {
    c.configure_mesh()
        .x_labels(12)
        .x_label_formatter(&|x: &f64| MONTHS[((x.round() as usize).clamp(1, 12)) - 1].to_string())
        .y_desc(y_desc)
        .draw()
        .map_err(err)
}

/// Fig. 8: annual mean power against annual mean PPD, every configuration
/// and window as a point, each family's Pareto front as a line.
pub fn pareto_svg(r: &StudyResults) -> PlotResult<String> {
    let (xlo, xhi) = padded_range(r.points.iter().map(|p| p.mean_ppd_pct), 0.04);
    let (_, yhi) = padded_range(r.points.iter().map(|p| p.mean_power_w / 1000.0).chain([0.0]), 0.05);
    svg_figure((900, 640), |root| {
        let caption = format!(
            "Pareto front, {} scenarios, PMV windows 0 … ±{}",
            r.set.scenarios.len(),
            r.half_widths.iter().cloned().fold(0.0, f64::max)
        );
        let mut c = chart(root, caption, WHOLE, xlo.max(0.0)..xhi, 0.0..yhi)?;
        draw_axes(&mut c, "annual mean PPD (%)", "annual mean power P_tot (kW)")?;
        // The radiant families first, so that a base family whose front
        // coincides with its radiant family's (HP-AC) stays visible on top.
        for fam in [Family::PtcAcRh, Family::HpAcRh, Family::PtcAc, Family::HpAc] {
            let color = family_color(fam);
            let width = if matches!(fam, Family::PtcAcRh | Family::HpAcRh) {
                4
            } else {
                2
            };
            let pts: Vec<(f64, f64)> = r
                .points
                .iter()
                .filter(|p| p.family == fam)
                .map(|p| (p.mean_ppd_pct, p.mean_power_w / 1000.0))
                .collect();
            if pts.is_empty() {
                continue;
            }
            draw_dots(&mut c, &pts, 2, color.mix(0.35).filled())?;
            let front: Vec<(f64, f64)> = super::pareto::family_front(&r.points, fam)
                .into_iter()
                .map(|(x, y)| (x, y / 1000.0))
                .collect();
            let base = match fam {
                Family::PtcAcRh => Some(Family::PtcAc),
                Family::HpAcRh => Some(Family::HpAc),
                _ => None,
            };
            let same_as_base = base.is_some_and(|b| {
                let other = super::pareto::family_front(&r.points, b);
                other.len() == front.len()
                    && other
                        .iter()
                        .zip(&front)
                        .all(|(o, f)| (o.1 / 1000.0 - f.1).abs() <= 1e-9 * f.1.abs().max(1e-3))
            });
            let label = match (same_as_base, base) {
                (true, Some(b)) => format!("{} (same as {})", fam.label(), b.label()),
                _ => fam.label().to_string(),
            };
            draw_labelled_line(&mut c, front.clone(), color, width, label)?;
            draw_dots(&mut c, &front, 3, color.filled())?;
        }
        draw_legend(&mut c, SeriesLabelPosition::UpperRight)
    })
}

/// Fig. 9: relative change of the annual mean power for +step (↑) and
/// −step (↓) of each parameter, whiskers at the 5th/95th percentiles of
/// the scenarios; whiskers beyond the axis are written as numbers.
pub fn sensitivity_svg(r: &StudyResults) -> PlotResult<String> {
    let sens = r.sensitivity.as_ref().ok_or("no sensitivity")?;
    let mut rows = Vec::new();
    for row in &sens.rows {
        let tag = if row.design { " (design)" } else { "" };
        rows.push((
            format!("{} ↑{tag}", row.parameter),
            row.up_pct,
            row.up_p5_pct,
            row.up_p95_pct,
        ));
        rows.push((
            format!("{} ↓{tag}", row.parameter),
            row.down_pct,
            row.down_p5_pct,
            row.down_p95_pct,
        ));
    }
    let n = rows.len().max(1);
    let xmax_means = rows.iter().map(|r| r.1.abs()).fold(0.1f64, f64::max);
    let xmax = rows
        .iter()
        .flat_map(|r| [r.2.abs(), r.3.abs()])
        .filter(|v| v.is_finite())
        .fold(xmax_means, f64::max)
        .min(3.0 * xmax_means)
        * 1.05;
    let height = 120 + 16 * n as u32;
    let labels: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    svg_figure((1000, height), |root| {
        let caption = format!(
            "Sensitivity of the annual mean power to ±{} % (HP-AC, PMV ±{})",
            sens.step_pct, sens.half_width
        );
        let frame = Frame {
            y_label_area_px: 250,
            ..WHOLE
        };
        let mut c = chart(root, caption, frame, -xmax..xmax, 0.0..n as f64)?;
        c.configure_mesh()
            .disable_y_mesh()
            .y_labels(0)
            .x_desc("relative change of the annual mean power (%)")
            .draw()
            .map_err(err)?;
        // Row labels left of the plot, at the rows' pixel heights.
        let x_left = c.backend_coord(&(-xmax, 0.0)).0 - 8;
        for (i, name) in labels.iter().enumerate() {
            let (_, py) = c.backend_coord(&(0.0, n as f64 - 0.5 - i as f64));
            let style = TextStyle::from(("sans-serif", 12).into_font()).pos(plotters::style::text_anchor::Pos::new(
                plotters::style::text_anchor::HPos::Right,
                plotters::style::text_anchor::VPos::Center,
            ));
            root.draw(&Text::new(name.clone(), (x_left, py), style)).map_err(err)?;
        }
        // Row i is drawn from the top.
        let y_of = |i: usize| n as f64 - 0.5 - i as f64;
        let bars: Vec<_> = rows
            .iter()
            .enumerate()
            .map(|(i, row)| {
                let color = if row.1 >= 0.0 {
                    RGBColor(200, 30, 30)
                } else {
                    RGBColor(20, 80, 200)
                };
                let v = row.1.clamp(-xmax, xmax);
                Rectangle::new([(0.0, y_of(i) - 0.35), (v, y_of(i) + 0.35)], color.filled())
            })
            .collect();
        c.draw_series(bars).map_err(err)?;
        let mut whiskers = Vec::new();
        let mut notes = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            if !(row.2.is_finite() && row.3.is_finite()) {
                continue;
            }
            let (a, b) = (row.2.clamp(-xmax, xmax), row.3.clamp(-xmax, xmax));
            whiskers.push(PathElement::new(
                vec![(a, y_of(i)), (b, y_of(i))],
                BLACK.stroke_width(1),
            ));
            for (raw, clipped) in [(row.2, a), (row.3, b)] {
                if raw != clipped {
                    let x = if clipped > 0.0 {
                        clipped - 0.25 * xmax
                    } else {
                        clipped + 0.02 * xmax
                    };
                    notes.push(Text::new(format!("{raw:.1}"), (x, y_of(i) + 0.45), ("sans-serif", 11)));
                }
            }
        }
        c.draw_series(whiskers).map_err(err)?;
        c.draw_series(notes).map_err(err)?;
        c.draw_series(LineSeries::new([(0.0, 0.0), (0.0, n as f64)], BLACK))
            .map_err(err)?;
        Ok(())
    })
}
