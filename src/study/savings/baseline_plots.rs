//! The savings figure (`fig10_baselines.svg`): on top, the baselines'
//! setpoint curves over the optimal hourly setpoints at the comparison
//! window (T_set against T_amb, each hour that heats or cools coloured by
//! its passengers), with the derived curve; below, the Pareto fronts of
//! Fig. 8 and the fronts over every PMV window, with every baseline, the
//! setpoint table and the derived curve as points (annual mean power
//! against annual mean PPD).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::BaselineStudy;
use crate::solver::Mode;
use crate::study::StudyResults;
use crate::study::concepts::Family;
use crate::study::plot_style::{
    Chart, Frame, chart, cycled, draw_axes, draw_labelled_line, draw_legend, err, line_key, padded_range, svg_figure,
};

/// Colours of the baselines (0xRRGGBB), in file order (repeated beyond eight).
const PALETTE_RGB: [u32; 8] = [
    0xc81e1e, 0x1450c8, 0x00963c, 0xe68200, 0x8c28aa, 0x00a0aa, 0x785a28, 0xdc3c96,
];

/// The frame of the setpoint chart (top).
const CURVES: Frame = Frame::new(17, 12, 36, 56);

/// The frame of the fronts' chart (bottom).
const FRONTS: Frame = Frame::new(17, 12, 40, 60);

/// Passengers → colour, light blue (empty) to dark red (the fullest hour).
fn passenger_color(n: f64, max: f64) -> RGBColor {
    let x = (n / max.max(1.0)).clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64| (a + (b - a) * x).round() as u8;
    RGBColor(lerp(110.0, 170.0), lerp(170.0, 20.0), lerp(230.0, 30.0))
}

/// The figure: the setpoint curves on top, the fronts below.
pub fn baselines_svg(r: &StudyResults, b: &BaselineStudy) -> Result<String, String> {
    let curves = CurvesData::new(r, b);
    svg_figure((960, 1080), |root| {
        let (top, bottom) = root.split_vertically(560);
        curves_panel(&top, b, &curves)?;
        fronts_panel(&bottom, r, b)
    })
}

/// The top panel's data: the hours that heat or cool as dots, the axes'
/// ranges and the ambient temperatures the curves are drawn at.
struct CurvesData {
    /// (T_amb, T_set, passengers), one per 0.1 K × 0.05 K cell.
    dots: Vec<(f64, f64, f64)>,
    /// Hours that heat or cool.
    n_active: usize,
    /// The passengers the colour scale ends at.
    max_pass: f64,
    x: (f64, f64),
    y: (f64, f64),
    /// Where the curves are sampled.
    xs: Vec<f64>,
}

impl CurvesData {
    /// The data of `r`'s hours at `b`'s comparison window, and the range
    /// of `b`'s curves.
    fn new(r: &StudyResults, b: &BaselineStudy) -> Self {
        let sc = &r.set.scenarios;
        let active: Vec<(f64, f64, f64)> = sc
            .iter()
            .zip(&b.window_hours)
            .filter_map(|(s, w)| {
                let w = w.as_ref()?;
                (w.optimum.mode != Mode::Passive).then_some((
                    s.scenario.t_amb_c,
                    w.optimum.t_cab_c,
                    s.scenario.passengers,
                ))
            })
            .collect();
        let n_active = active.len();
        // One dot per 0.1 K × 0.05 K cell (the fullest hour's colour), to keep
        // the file small; the dots overlap at this size anyway.
        let mut cells: std::collections::BTreeMap<(i64, i64), (f64, f64, f64)> = Default::default();
        for &(x, y, n) in &active {
            let key = ((x * 10.0).round() as i64, (y * 20.0).round() as i64);
            let e = cells.entry(key).or_insert((x, y, n));
            if n > e.2 {
                *e = (x, y, n);
            }
        }
        let dots: Vec<(f64, f64, f64)> = cells.into_values().collect();
        // Colour scale to the 95th percentile of the passengers.
        let mut pass: Vec<f64> = sc.iter().map(|s| s.scenario.passengers).collect();
        pass.sort_by(f64::total_cmp);
        let max_pass = crate::study::aggregate::percentile_sorted(&pass, 95.0).max(1.0);
        let (xlo, xhi) = padded_range(sc.iter().map(|s| s.scenario.t_amb_c), 0.03);
        let xs: Vec<f64> = (0..=200).map(|i| xlo + (xhi - xlo) * i as f64 / 200.0).collect();
        let mut all_y: Vec<f64> = active.iter().map(|p| p.1).collect();
        for base in &b.baselines {
            for &x in &xs {
                let (h, c) = curve_at(&base.curve, x);
                all_y.extend([h, c]);
            }
        }
        let (ylo, yhi) = padded_range(all_y.into_iter(), 0.04);
        // Room below the data for the legend.
        let ylo = ylo - 0.3 * (yhi - ylo);
        CurvesData {
            dots,
            n_active,
            max_pass,
            x: (xlo, xhi),
            y: (ylo, yhi),
            xs,
        }
    }
}

/// The heating and cooling setpoints of the curve with `rows` at `t`.
fn curve_at(rows: &[[f64; 3]], t: f64) -> (f64, f64) {
    crate::baseline::SetpointCurve { rows: rows.to_vec() }.setpoints_c(t)
}

/// The top panel: the optimal hourly setpoints as dots, the baselines'
/// curves and the derived curve over them.
fn curves_panel(area: &DrawingArea<SVGBackend, Shift>, b: &BaselineStudy, d: &CurvesData) -> Result<(), String> {
    let caption = format!(
        "Setpoint curves of today (lines) over the optimal hourly setpoints, window {} (PMV {} … {})",
        b.window_name, b.window.min, b.window.max
    );
    let mut c = chart(area, caption, CURVES, d.x.0..d.x.1, d.y.0..d.y.1)?;
    draw_axes(&mut c, "ambient temperature T_inf (°C)", "cabin setpoint T_set (°C)")?;
    let (n_active, max_pass) = (d.n_active, d.max_pass);
    c.draw_series(
        d.dots
            .iter()
            .map(|&(x, y, n)| Circle::new((x, y), 1, passenger_color(n, max_pass).mix(0.7).filled())),
    )
    .map_err(err)?
    .label(format!(
        "optimal setpoint of each hour that heats or cools ({n_active} h; blue empty … red ≥ {max_pass:.0} passengers)"
    ))
    .legend(|(x, y)| Circle::new((x + 9, y), 3, passenger_color(0.5, 1.0).filled()));
    let xs = &d.xs;
    // Earlier baselines wider, so that curves on top of each other (22 °C
    // in winter) stay visible as a border.
    let nb = b.baselines.len() as u32;
    for (i, base) in b.baselines.iter().enumerate() {
        let color = cycled(&PALETTE_RGB, i);
        let width = 2 + 2 * (nb - 1 - i as u32).min(4);
        let heat: Vec<(f64, f64)> = xs.iter().map(|&x| (x, curve_at(&base.curve, x).0)).collect();
        let cool: Vec<(f64, f64)> = xs.iter().map(|&x| (x, curve_at(&base.curve, x).1)).collect();
        c.draw_series(LineSeries::new(heat, color.stroke_width(width)))
            .map_err(err)?
            .label(format!("{} (heating thick, cooling thin)", base.name))
            .legend(line_key(color, 18, 3));
        c.draw_series(LineSeries::new(cool, color.stroke_width(1)))
            .map_err(err)?;
    }
    let rows = b.curve.curve().rows;
    let heat: Vec<(f64, f64)> = xs.iter().map(|&x| (x, curve_at(&rows, x).0)).collect();
    let cool: Vec<(f64, f64)> = xs.iter().map(|&x| (x, curve_at(&rows, x).1)).collect();
    draw_labelled_line(
        &mut c,
        heat,
        BLACK,
        4,
        format!("derived curve, window {}", b.window_name),
    )?;
    c.draw_series(LineSeries::new(cool, BLACK.stroke_width(2)))
        .map_err(err)?;
    draw_legend(&mut c, SeriesLabelPosition::LowerRight)
}

/// The bottom panel: the fronts (Fig. 8's, and over every window) as
/// lines, the baselines, the table and the derived curve as points.
fn fronts_panel(area: &DrawingArea<SVGBackend, Shift>, r: &StudyResults, b: &BaselineStudy) -> Result<(), String> {
    let fronts: Vec<(Family, Vec<(f64, f64)>)> = Family::ALL
        .iter()
        .map(|&f| (f, crate::study::pareto::family_front(&r.points, f)))
        .collect();
    let all_fronts: Vec<(Family, Vec<(f64, f64)>)> = b
        .families
        .iter()
        .zip(&b.fronts)
        .filter(|(f, _)| !f.radiant)
        .map(|(f, front)| (f.family, super::all_windows::hull(front)))
        .collect();
    let mut px: Vec<f64> = fronts.iter().flat_map(|f| f.1.iter().map(|p| p.0)).collect();
    let mut py: Vec<f64> = fronts.iter().flat_map(|f| f.1.iter().map(|p| p.1 / 1000.0)).collect();
    for base in &b.baselines {
        for f in &base.families {
            px.push(f.baseline.mean_ppd_pct);
            py.push(f.baseline.mean_power_w / 1000.0);
        }
    }
    let (pxlo, pxhi) = padded_range(px.into_iter(), 0.04);
    let (_, pyhi) = padded_range(py.into_iter().chain([0.0]), 0.05);
    let caption = "Pareto fronts (lines) and today's curves, the table and the derived curve (points)";
    let mut c = chart(area, caption, FRONTS, pxlo.max(0.0)..pxhi, 0.0..pyhi)?;
    draw_axes(&mut c, "annual mean PPD (%)", "annual mean power P_tot (kW)")?;
    draw_fronts(&mut c, &fronts, &all_fronts)?;
    draw_baseline_points(&mut c, b)?;
    draw_policy_points(&mut c, b)?;
    draw_legend(&mut c, SeriesLabelPosition::UpperRight)
}

/// Fig. 8's front of each family (grey), and the front over every window
/// of each family without panels (green).
fn draw_fronts<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    fronts: &[(Family, Vec<(f64, f64)>)],
    all_fronts: &[(Family, Vec<(f64, f64)>)],
) -> Result<(), String> {
    for (f, front) in fronts {
        let (color, width) = match f {
            Family::PtcAc => (RGBColor(120, 120, 120), 2),
            Family::PtcAcRh => (RGBColor(190, 190, 190), 2),
            Family::HpAc => (RGBColor(40, 40, 40), 2),
            Family::HpAcRh => (RGBColor(150, 150, 150), 1),
        };
        let pts: Vec<(f64, f64)> = front.iter().map(|&(x, y)| (x, y / 1000.0)).collect();
        draw_labelled_line(c, pts, color, width, format!("{} front", f.label()))?;
    }
    for (f, front) in all_fronts {
        let color = RGBColor(40, 160, 40);
        let pts: Vec<(f64, f64)> = front.iter().map(|&(x, y)| (x, y / 1000.0)).collect();
        let label = format!(
            "{} front over every window [Ψmin, Ψmax], convex hull (the savings' front)",
            f.label()
        );
        draw_labelled_line(c, pts, color, 2, label)?;
    }
    Ok(())
}

/// Each baseline with PTC-AC and with HP-AC, in the baseline's colour.
fn draw_baseline_points<'a, DB: DrawingBackend + 'a>(c: &mut Chart<'a, DB>, b: &BaselineStudy) -> Result<(), String> {
    for (i, base) in b.baselines.iter().enumerate() {
        let color = cycled(&PALETTE_RGB, i);
        let pts: Vec<(f64, f64)> = base
            .families
            .iter()
            .filter(|f| matches!(f.family, Family::PtcAc | Family::HpAc))
            .map(|f| (f.baseline.mean_ppd_pct, f.baseline.mean_power_w / 1000.0))
            .collect();
        c.draw_series(pts.into_iter().map(|p| Circle::new(p, 6, color.filled())))
            .map_err(err)?
            .label(format!("{} (PTC-AC above, HP-AC below)", base.name))
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, color.filled()));
    }
    Ok(())
}

/// The side-by-side rows that are no baseline: the table as squares, the
/// derived curve as triangles, the optimum as crosses.
fn draw_policy_points<'a, DB: DrawingBackend + 'a>(c: &mut Chart<'a, DB>, b: &BaselineStudy) -> Result<(), String> {
    for row in b.side_by_side.iter().filter(|r| r.kind != "baseline") {
        let pts: Vec<(f64, f64)> = row
            .cells
            .iter()
            .map(|c| (c.mean_ppd_pct, c.mean_power_w / 1000.0))
            .collect();
        let name = row.name.clone();
        match row.kind {
            "table" => {
                c.draw_series(
                    pts.into_iter()
                        .map(|p| EmptyElement::at(p) + Rectangle::new([(-5, -5), (5, 5)], BLACK.filled())),
                )
                .map_err(err)?
                .label(name)
                .legend(|(x, y)| Rectangle::new([(x + 5, y - 4), (x + 13, y + 4)], BLACK.filled()));
            }
            "curve" => {
                c.draw_series(pts.into_iter().map(|p| TriangleMarker::new(p, 7, BLACK.filled())))
                    .map_err(err)?
                    .label(name)
                    .legend(|(x, y)| TriangleMarker::new((x + 9, y), 5, BLACK.filled()));
            }
            _ => {
                c.draw_series(pts.into_iter().map(|p| Cross::new(p, 6, BLACK.stroke_width(2))))
                    .map_err(err)?
                    .label(name)
                    .legend(|(x, y)| Cross::new((x + 9, y), 5, BLACK.stroke_width(2)));
            }
        }
    }
    Ok(())
}
