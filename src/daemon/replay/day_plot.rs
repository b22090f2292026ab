//! `replay --plot day.svg`: the replayed day in one picture (plotters'
//! SVG backend, as the study's figures). Six panels over the same time
//! axis: the conditioned inputs (ambient, irradiance, passengers, door-open
//! fraction), the heating and cooling setpoints with the cabin target, and
//! the electric power of the optimal setpoints against the baseline's.

use plotters::prelude::*;

use crate::daemon::replay::digest::{Digest, Point};

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(0.02 * hi.abs().max(lo.abs()).max(1.0));
    (lo - pad, hi + pad)
}

type Series<'a> = (&'a str, RGBColor, &'a dyn Fn(&Point) -> Option<f64>);

/// The figure as SVG text.
pub fn day_svg(d: &Digest) -> Result<String, String> {
    let span_s = d.series.last().map_or(1.0, |p| p.t_s).max(1.0);
    let (scale, unit) = if span_s > 3.0 * 3600.0 {
        (3600.0, "h")
    } else {
        (60.0, "min")
    };
    let x_max = span_s / scale;
    let panels: [(&str, Vec<Series>); 6] = [
        (
            "ambient (°C)",
            vec![("T∞", RGBColor(40, 40, 40), &|p: &Point| p.t_amb_c)],
        ),
        (
            "irradiance (W/m²)",
            vec![("GHI", RGBColor(230, 150, 0), &|p: &Point| p.ghi_w_m2)],
        ),
        (
            "passengers",
            vec![("on board", RGBColor(120, 60, 160), &|p: &Point| p.passengers)],
        ),
        (
            "door-open fraction",
            vec![("doors", RGBColor(0, 130, 130), &|p: &Point| p.door_open_frac)],
        ),
        (
            "setpoints (°C)",
            vec![
                ("heat below", RGBColor(200, 30, 30), &|p: &Point| {
                    Some(p.heating_setpoint_c)
                }),
                ("cool above", RGBColor(20, 80, 200), &|p: &Point| {
                    Some(p.cooling_setpoint_c)
                }),
                ("cabin target", RGBColor(40, 40, 40), &|p: &Point| p.t_cab_c),
            ],
        ),
        (
            "electric power (W)",
            vec![
                ("optimal setpoints", RGBColor(0, 140, 60), &|p: &Point| p.p_tot_w),
                ("baseline", RGBColor(160, 160, 160), &|p: &Point| p.p_baseline_w),
            ],
        ),
    ];
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (960, 1140)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let title = match &d.baseline {
            Some(b) => format!("Replayed timeline: inputs, setpoints, power (baseline \"{b}\")"),
            None => "Replayed timeline: inputs, setpoints, power".to_string(),
        };
        let (head, body) = root.split_vertically(40);
        head.titled(&title, ("sans-serif", 20)).map_err(err)?;
        let heights = [150, 150, 150, 150, 260, 240];
        let mut rest = body;
        for ((label, series), hgt) in panels.iter().zip(heights) {
            let (area, below) = rest.split_vertically(hgt);
            rest = below;
            let (ylo, yhi) = range(series.iter().flat_map(|(_, _, f)| d.series.iter().filter_map(f)));
            let last = *label == "electric power (W)";
            let mut c = ChartBuilder::on(&area)
                .margin_left(12)
                .margin_right(16)
                .x_label_area_size(if last { 36 } else { 8 })
                .y_label_area_size(64)
                .build_cartesian_2d(0.0..x_max, ylo..yhi)
                .map_err(err)?;
            let mut mesh = c.configure_mesh();
            mesh.y_desc(*label).y_labels(4).x_labels(10);
            if last {
                mesh.x_desc(format!("time ({unit})"));
            } else {
                mesh.x_label_formatter(&|_| String::new());
            }
            mesh.draw().map_err(err)?;
            for (name, color, f) in series {
                let pts: Vec<(f64, f64)> = d
                    .series
                    .iter()
                    .filter_map(|p| f(p).map(|v| (p.t_s / scale, v)))
                    .collect();
                let color = *color;
                c.draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(err)?
                    .label(*name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            }
            if series.len() > 1 {
                c.configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(err)?;
            }
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
