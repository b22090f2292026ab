//! `simulate --plot run.svg`: a dynamic run in one picture (plotters' SVG
//! backend, in the house style of `study::plot_style` and the replay's
//! day plot). Five panels (seven with the cabin air) over one time axis: the reservoirs' temperatures
//! (cabin air, interior mass, inner and outer shell, panels) with the
//! heating and cooling setpoints; the PMV with the comfort window as a
//! band; the electric power of the HVAC unit and the panels; with the bus
//! file's `[cabin_air]` the cabin's CO2 and relative humidity; the ambient
//! temperature; the door-open fraction.
//!
//! A run of hours at 1 s has tens of thousands of samples; each line is
//! drawn from at most [`BUCKETS`] time buckets, each giving its minimum
//! and its maximum in time order, so a door's dip of a few seconds still
//! shows and a service day's figure stays a few hundred kB. The doors,
//! open or shut from second to second, are drawn in a bucketed figure as
//! the mean over [`MEAN_WINDOW_S`] about each bucket (the daemon's own
//! door window), which an envelope would fill from 0 to 1.

use plotters::prelude::*;

use super::run::Sample;
use crate::solver::PmvWindow;
use crate::study::plot_style::{err, svg_figure};

/// The most time buckets a line is drawn from (about one per pixel).
pub const BUCKETS: usize = 900;

/// The window (s) of a mean line in a bucketed figure.
pub const MEAN_WINDOW_S: f64 = 600.0;

type Get = fn(&Sample) -> Option<f64>;

/// One line of a panel.
struct Line {
    label: &'static str,
    color: RGBColor,
    get: Get,
    /// The mean over [`MEAN_WINDOW_S`] instead of the minimum and maximum.
    mean: bool,
}

/// The range of the finite values, padded by 6 % of the span and at least
/// 2 % of the magnitude (a constant line gets a readable axis); (0, 1)
/// without finite values.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(0.02 * hi.abs().max(lo.abs()).max(1.0));
    (lo - pad, hi + pad)
}

/// The (t, value) points of `get` over the samples, at most two per bucket
/// (its minimum and maximum, in time order); time in `scale_s` units.
fn envelope(samples: &[Sample], get: Get, mean: bool, scale_s: f64) -> Vec<(f64, f64)> {
    let n = samples.len();
    let per = n.div_ceil(BUCKETS).max(1);
    let mut pts = Vec::with_capacity(2 * n.min(BUCKETS) + 2);
    if mean && per > 1 {
        return window_means(samples, get, per, scale_s);
    }
    for chunk in samples.chunks(per) {
        let vals: Vec<(f64, f64)> = chunk
            .iter()
            .filter_map(|s| get(s).filter(|v| v.is_finite()).map(|v| (s.t_s / scale_s, v)))
            .collect();
        if per == 1 {
            pts.extend(vals);
            continue;
        }
        if mean {
            continue;
        }
        let lo = vals.iter().copied().min_by(|a, b| a.1.total_cmp(&b.1));
        let hi = vals.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(lo), Some(hi)) = (lo, hi) {
            if lo.0 <= hi.0 {
                pts.extend([lo, hi]);
            } else {
                pts.extend([hi, lo]);
            }
        }
    }
    pts
}

/// The mean of `get` over [`MEAN_WINDOW_S`] about the middle of every
/// bucket of `per` samples (prefix sums over the finite values).
fn window_means(samples: &[Sample], get: Get, per: usize, scale_s: f64) -> Vec<(f64, f64)> {
    let mut sum = Vec::with_capacity(samples.len() + 1);
    let mut count = Vec::with_capacity(samples.len() + 1);
    let (mut s, mut c) = (0.0, 0usize);
    sum.push(0.0);
    count.push(0);
    for x in samples {
        if let Some(v) = get(x).filter(|v| v.is_finite()) {
            s += v;
            c += 1;
        }
        sum.push(s);
        count.push(c);
    }
    let step_s = match samples {
        [a, b, ..] => (b.t_s - a.t_s).max(1e-9),
        _ => 1.0,
    };
    let half = ((0.5 * MEAN_WINDOW_S / step_s).round() as usize).max(1);
    let mut pts = Vec::new();
    let mut mid = per / 2;
    while mid < samples.len() {
        let (lo, hi) = (mid.saturating_sub(half), (mid + half).min(samples.len()));
        let k = count[hi] - count[lo];
        if k > 0 {
            pts.push((samples[mid].t_s / scale_s, (sum[hi] - sum[lo]) / k as f64));
        }
        mid += per;
    }
    pts
}

/// The figure as SVG text; `title` heads it.
pub fn run_svg(samples: &[Sample], window: PmvWindow, title: &str) -> Result<String, String> {
    let span_s = samples.last().map_or(1.0, |s| s.t_s).max(1.0);
    let (scale_s, unit) = if span_s > 3.0 * 3600.0 {
        (3600.0, "h")
    } else {
        (60.0, "min")
    };
    let x_max = span_s / scale_s;
    let temps = vec![
        Line {
            label: "cabin air",
            color: RGBColor(200, 30, 30),
            get: |s| Some(s.t_cab_c),
            mean: false,
        },
        Line {
            label: "interior mass",
            color: RGBColor(120, 60, 160),
            get: |s| Some(s.t_int_c),
            mean: false,
        },
        Line {
            label: "inner shell",
            color: RGBColor(0, 130, 130),
            get: |s| Some(s.t_si_c),
            mean: false,
        },
        Line {
            label: "outer shell",
            color: RGBColor(110, 110, 110),
            get: |s| Some(s.t_so_c),
            mean: false,
        },
        Line {
            label: "panels",
            color: RGBColor(230, 150, 0),
            get: |s| s.t_rh_c,
            mean: false,
        },
        Line {
            label: "heating setpoint",
            color: RGBColor(255, 120, 120),
            get: |s| Some(s.heat_sp_c),
            mean: false,
        },
        Line {
            label: "cooling setpoint",
            color: RGBColor(20, 80, 200),
            get: |s| Some(s.cool_sp_c),
            mean: false,
        },
    ];
    let pmv = vec![Line {
        label: "PMV",
        color: RGBColor(40, 40, 40),
        get: |s| Some(s.pmv),
        mean: false,
    }];
    let power = vec![
        Line {
            label: "HVAC unit",
            color: RGBColor(0, 140, 60),
            get: |s| Some(s.p_hvac_w),
            mean: false,
        },
        Line {
            label: "panels",
            color: RGBColor(230, 150, 0),
            get: |s| Some(s.p_rh_w),
            mean: false,
        },
    ];
    let ambient = vec![Line {
        label: "T∞",
        color: RGBColor(40, 40, 40),
        get: |s| Some(s.t_amb_c),
        mean: false,
    }];
    let doors = vec![Line {
        label: "doors",
        color: RGBColor(0, 130, 130),
        get: |s| Some(s.door_open_frac),
        mean: true,
    }];
    let mut panels: Vec<(&str, Vec<Line>, u32)> = vec![
        ("temperature (°C)", temps, 330),
        ("PMV", pmv, 200),
        ("electric power (W)", power, 200),
    ];
    // The cabin air's CO2 and humidity where the bus file has
    // `[cabin_air]` (the samples carry a CO2).
    if samples.iter().any(|s| s.co2_ppm.is_some()) {
        panels.push((
            "cabin CO2 (ppm)",
            vec![Line {
                label: "CO2",
                color: RGBColor(90, 90, 90),
                get: |s| s.co2_ppm,
                mean: false,
            }],
            130,
        ));
        panels.push((
            "cabin RH (%)",
            vec![Line {
                label: "RH",
                color: RGBColor(20, 80, 200),
                get: |s| Some(s.rh_cab_pct),
                mean: false,
            }],
            130,
        ));
    }
    panels.push(("ambient (°C)", ambient, 130));
    panels.push(("door-open fraction", doors, 150));
    let height_px = 50 + panels.iter().map(|p| p.2).sum::<u32>();
    svg_figure((960, height_px), |root| {
        let (head, body) = root.split_vertically(40);
        head.titled(title, ("sans-serif", 20)).map_err(err)?;
        let mut rest = body;
        let n = panels.len();
        for (i, (label, lines, height_px)) in panels.iter().enumerate() {
            let (area, below) = rest.split_vertically(*height_px);
            rest = below;
            let last = i + 1 == n;
            let drawn: Vec<(&Line, Vec<(f64, f64)>)> = lines
                .iter()
                .map(|l| (l, envelope(samples, l.get, l.mean, scale_s)))
                .filter(|(_, pts)| !pts.is_empty())
                .collect();
            let mut values: Vec<f64> = drawn.iter().flat_map(|(_, p)| p.iter().map(|q| q.1)).collect();
            if *label == "PMV" {
                values.extend([window.min, window.max]);
            }
            if *label == "door-open fraction" || *label == "electric power (W)" {
                values.push(0.0);
            }
            let (ylo, yhi) = range(values.into_iter());
            let mut c = ChartBuilder::on(&area)
                .margin_left(12)
                .margin_right(16)
                .x_label_area_size(if last { 36 } else { 8 })
                .y_label_area_size(64)
                .build_cartesian_2d(0.0..x_max, ylo..yhi)
                .map_err(err)?;
            let mut mesh = c.configure_mesh();
            mesh.y_desc(*label).y_labels(5).x_labels(12);
            if last {
                mesh.x_desc(format!("time from the start ({unit})"));
            } else {
                mesh.x_label_formatter(&|_| String::new());
            }
            mesh.draw().map_err(err)?;
            if *label == "PMV" {
                let band = RGBColor(0, 160, 80);
                c.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, window.min), (x_max, window.max)],
                    band.mix(0.15).filled(),
                )))
                .map_err(err)?
                .label(format!("comfort window {:+.1} … {:+.1}", window.min, window.max))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], band.mix(0.3).filled()));
            }
            for (line, pts) in drawn {
                let color = line.color;
                c.draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(err)?
                    .label(line.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            }
            if lines.len() > 1 || *label == "PMV" {
                c.configure_series_labels()
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK.mix(0.3))
                    .label_font(("sans-serif", 12))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(err)?;
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_run_still_draws() {
        let svg = run_svg(&[], PmvWindow::DEFAULT, "empty").unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("comfort window"));
    }
}
