//! The calibration's residual plots (`calibrate --report cal.md` writes
//! them beside the report): each period's residual, model minus measured
//! HVAC energy (kWh), against time and against the period's mean ambient
//! temperature, the fitted periods and the held-out ones apart. A model
//! error that is systematic shows as a trend or a curve in one of them
//! (ASHRAE Guideline 14 asks to look at both before trusting a fit);
//! noise shows as a band about zero. Drawn with plotters' SVG backend in
//! the house style of [`crate::study::plot_style`].

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::calibrate::Calibration;
use crate::study::plot_style::{Frame, chart, draw_axes, draw_dots, err, padded_range, svg_figure};

const SIZE_PX: (u32, u32) = (900, 420);
const FRAME: Frame = Frame::new(18, 12, 40, 60);
const FITTED: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
const HELD_OUT: RGBColor = RGBColor(0xd6, 0x27, 0x28);

/// The two files beside `report` (`cal.md` → `cal-residuals-time.svg`,
/// `cal-residuals-ambient.svg`).
pub fn paths_beside(report: &Path) -> (PathBuf, PathBuf) {
    let stem = report
        .file_stem()
        .map_or("calibration".into(), |s| s.to_string_lossy().into_owned());
    let dir = report.parent().unwrap_or(Path::new(""));
    (
        dir.join(format!("{stem}-residuals-time.svg")),
        dir.join(format!("{stem}-residuals-ambient.svg")),
    )
}

/// (x, residual kWh, held out) of every period, with x the period's start
/// (h since the first period's) or its mean ambient temperature (°C).
fn points(c: &Calibration, by_ambient: bool) -> Vec<(f64, f64, bool)> {
    c.per_period
        .iter()
        .zip(&c.period_axes)
        .map(|((_, y, m, held), (t_h, t_amb_c))| (if by_ambient { *t_amb_c } else { *t_h }, m - y, *held))
        .collect()
}

/// One residual plot as SVG text.
fn residual_svg(c: &Calibration, by_ambient: bool) -> Result<String, String> {
    let pts = points(c, by_ambient);
    let (x0, x1) = padded_range(pts.iter().map(|p| p.0), 0.03);
    let (y0, y1) = padded_range(pts.iter().map(|p| p.1).chain([0.0]), 0.08);
    let (caption, x_desc) = if by_ambient {
        (
            "Residuals against the ambient temperature",
            "mean ambient temperature (°C)",
        )
    } else {
        ("Residuals against time", "period start (h from the first)")
    };
    svg_figure(SIZE_PX, |root| {
        let mut ch = chart(root, caption, FRAME, x0..x1, y0..y1)?;
        draw_axes(&mut ch, x_desc, "model − measured HVAC energy (kWh)")?;
        ch.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK.stroke_width(1)))
            .map_err(err)?;
        for (held, color, label) in [(false, FITTED, "fitted"), (true, HELD_OUT, "held out")] {
            let sel: Vec<(f64, f64)> = pts.iter().filter(|p| p.2 == held).map(|p| (p.0, p.1)).collect();
            draw_dots(&mut ch, &sel, 3, color.filled())?;
            ch.draw_series(std::iter::once(Circle::new((x0, y0), 0, color.filled())))
                .map_err(err)?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 4, color.filled()));
        }
        crate::study::plot_style::draw_legend(&mut ch, SeriesLabelPosition::UpperRight)
    })
}

/// Write both plots beside `report`; returns their paths.
pub fn write_beside(c: &Calibration, report: &Path) -> Result<(PathBuf, PathBuf), String> {
    let (time, ambient) = paths_beside(report);
    for (path, by_ambient) in [(&time, false), (&ambient, true)] {
        let svg = residual_svg(c, by_ambient)?;
        std::fs::write(path, svg).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok((time, ambient))
}
