//! The presentation the study's SVG figures share (plotters' SVG backend),
//! used by [`super::plots`], [`super::savings::baseline_plots`] and
//! [`super::climates::plots`]: a white figure rendered to SVG text, the
//! chart frame (caption, margin, label areas), axes with their
//! descriptions, the framed legend box, lines with a legend key, dots,
//! palettes cycled by index, and the padded axis range. The figures keep
//! what is their own (data, colours, captions, layout).

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// A chart on f64 axes, as every study figure draws.
pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A drawing error as the figures' error text.
pub fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Renders a white figure of `size_px` (width, height) with `draw` and
/// returns the SVG text.
pub fn svg_figure(
    size_px: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size_px).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// A chart's frame: caption font size, margin and label areas, in pixels.
#[derive(Clone, Copy)]
pub struct Frame {
    pub caption_px: u32,
    pub margin_px: u32,
    pub x_label_area_px: u32,
    pub y_label_area_px: u32,
}

impl Frame {
    /// A frame from the caption's font size, the margin and the x and y
    /// label areas, in pixels.
    pub const fn new(caption_px: u32, margin_px: u32, x_label_area_px: u32, y_label_area_px: u32) -> Self {
        Frame {
            caption_px,
            margin_px,
            x_label_area_px,
            y_label_area_px,
        }
    }
}

/// A captioned chart on `area` over `x` × `y`.
pub fn chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    caption: impl AsRef<str>,
    frame: Frame,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    ChartBuilder::on(area)
        .caption(caption, ("sans-serif", frame.caption_px))
        .margin(frame.margin_px)
        .x_label_area_size(frame.x_label_area_px)
        .y_label_area_size(frame.y_label_area_px)
        .build_cartesian_2d(x, y)
        .map_err(err)
}

/// The mesh with both axes described.
pub fn draw_axes<'a, DB: DrawingBackend + 'a>(c: &mut Chart<'a, DB>, x_desc: &str, y_desc: &str) -> Result<(), String> {
    c.configure_mesh().x_desc(x_desc).y_desc(y_desc).draw().map_err(err)
}

/// The legend: the series' labels in a framed, nearly opaque white box.
pub fn draw_legend<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    position: SeriesLabelPosition,
) -> Result<(), String> {
    c.configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()
        .map_err(err)
}

/// A line's legend key: a stroke `length_px` long, `stroke_px` wide.
pub fn line_key(color: RGBColor, length_px: i32, stroke_px: u32) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + length_px, y)], color.stroke_width(stroke_px))
}

/// A line `stroke_px` wide, labelled, with a key of the same width.
pub fn draw_labelled_line<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    points: Vec<(f64, f64)>,
    color: RGBColor,
    stroke_px: u32,
    label: impl Into<String>,
) -> Result<(), String> {
    c.draw_series(LineSeries::new(points, color.stroke_width(stroke_px)))
        .map_err(err)?
        .label(label)
        .legend(line_key(color, 18, stroke_px));
    Ok(())
}

/// A dot of `radius_px` at every point.
pub fn draw_dots<'a, DB: DrawingBackend + 'a>(
    c: &mut Chart<'a, DB>,
    points: &[(f64, f64)],
    radius_px: u32,
    style: ShapeStyle,
) -> Result<(), String> {
    c.draw_series(points.iter().map(|&p| Circle::new(p, radius_px, style)))
        .map_err(err)?;
    Ok(())
}

/// Colour `i` of a palette of 0xRRGGBB values, repeated beyond its end.
pub fn cycled(palette_rgb: &[u32], i: usize) -> RGBColor {
    let rgb = palette_rgb[i % palette_rgb.len()];
    RGBColor((rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8)
}

/// The range of the finite values, widened by `pad` × its span on each
/// side; (0, 1) without finite values.
pub fn padded_range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo - pad * span, hi + pad * span)
}
