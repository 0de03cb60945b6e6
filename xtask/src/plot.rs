//! A small figure description and one renderer for SVG and PNG (plotters), with an
//! embedded font so PNGs render the same on a machine without font packages.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

/// DejaVu Sans (see `assets/DejaVuSans-LICENSE.txt`), registered as "sans-serif".
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register() {
    REGISTER.call_once(|| {
        // Registering a valid embedded font cannot fail; if it did, text would be missing
        // and the drawing call reports it.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    /// Solid.
    Solid,
    /// Dashed.
    Dashed,
    /// Dotted.
    Dotted,
}

/// One data series.
#[derive(Debug, Clone)]
pub struct Line {
    /// Legend label.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
    /// Stroke style.
    pub stroke: Stroke,
    /// Width in px.
    pub width: u32,
}

/// One chart.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption above the chart.
    pub caption: String,
    /// x-axis label with units.
    pub x_label: String,
    /// y-axis label with units.
    pub y_label: String,
    /// Data series (drawn as polylines; legend entries are two-point paths).
    pub lines: Vec<Line>,
    /// Horizontal reference lines (value, label), dotted grey.
    pub hlines: Vec<(f64, String)>,
    /// Draw the y axis growing downwards (image coordinates).
    pub invert_y: bool,
    /// Keep equal scales on both axes (for image paths).
    pub equal_aspect: bool,
}

/// A figure: panels stacked vertically.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File stem, e.g. `fig2-y1`.
    pub name: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Size in px.
    pub size: (u32, u32),
}

/// A palette that reads well in print and for colour-blind readers (Okabe–Ito).
pub mod colors {
    use plotters::style::RGBColor;
    /// Blue.
    pub const BLUE: RGBColor = RGBColor(0, 114, 178);
    /// Vermillion.
    pub const VERMILLION: RGBColor = RGBColor(213, 94, 0);
    /// Bluish green.
    pub const GREEN: RGBColor = RGBColor(0, 158, 115);
    /// Reddish purple.
    pub const PURPLE: RGBColor = RGBColor(204, 121, 167);
    /// Orange.
    pub const ORANGE: RGBColor = RGBColor(230, 159, 0);
    /// Sky blue.
    pub const SKY: RGBColor = RGBColor(86, 180, 233);
    /// Yellow.
    pub const YELLOW: RGBColor = RGBColor(240, 228, 66);
    /// Black.
    pub const BLACK: RGBColor = RGBColor(0, 0, 0);
    /// Grey.
    pub const GREY: RGBColor = RGBColor(120, 120, 120);
    /// Brown.
    pub const BROWN: RGBColor = RGBColor(140, 86, 40);
    /// Eight distinguishable colours, in order (pure black is left to the axes).
    pub const CYCLE: [RGBColor; 8] = [BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BROWN, GREY];
}

/// Keeps the envelope of a dense series: for each bucket of `bucket` points, its first,
/// minimum and maximum (in order), so ripple and spikes survive the thinning.
pub fn thin(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points || max_points < 6 {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max_points / 3);
    let mut out = Vec::with_capacity(max_points + 3);
    for chunk in points.chunks(bucket) {
        let first = chunk[0];
        let (mut lo, mut hi) = (first, first);
        for p in chunk {
            if p.1 < lo.1 {
                lo = *p;
            }
            if p.1 > hi.1 {
                hi = *p;
            }
        }
        let mut three = [first, lo, hi];
        three.sort_by(|a, b| a.0.total_cmp(&b.0));
        for p in three {
            if out.last() != Some(&p) {
                out.push(p);
            }
        }
    }
    if let Some(last) = points.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    for l in &panel.lines {
        for &(a, b) in &l.points {
            x = (x.0.min(a), x.1.max(a));
            y = (y.0.min(b), y.1.max(b));
        }
    }
    for (v, _) in &panel.hlines {
        y = (y.0.min(*v), y.1.max(*v));
    }
    let pad = |r: (f64, f64), frac: f64| {
        let span = (r.1 - r.0).abs().max(1e-9);
        (r.0 - frac * span, r.1 + frac * span)
    };
    (pad(x, 0.0), pad(y, 0.08))
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    let ((x0, x1), (mut y0, mut y1)) = bounds(p);
    let (mut x0, mut x1) = (x0, x1);
    if p.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (
            f64::from(w.saturating_sub(110)),
            f64::from(h.saturating_sub(90)),
        );
        let (sx, sy) = ((x1 - x0) / w, (y1 - y0) / h);
        let s = sx.max(sy);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        (x0, x1) = (cx - 0.5 * s * w, cx + 0.5 * s * w);
        (y0, y1) = (cy - 0.5 * s * h, cy + 0.5 * s * h);
    }
    // An inverted axis is drawn as −y with labels negated back.
    let (fy0, fy1) = if p.invert_y { (-y1, -y0) } else { (y0, y1) };
    let map = |v: f64| if p.invert_y { -v } else { v };
    let mut chart = ChartBuilder::on(area)
        .caption(&p.caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, fy0..fy1)
        .map_err(err)?;
    let y_fmt = |v: &f64| {
        let v = if p.invert_y { -*v } else { *v };
        if v.abs() >= 100.0 || v == 0.0 {
            format!("{v:.0}")
        } else {
            format!("{v:.3}")
                .trim_end_matches('0')
                .trim_end_matches('.')
                .to_string()
        }
    };
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for (v, label) in &p.hlines {
        let style = colors::GREY.stroke_width(1);
        let anno = chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, map(*v)), (x1, map(*v))],
                3,
                4,
                style,
            ))
            .map_err(err)?;
        if !label.is_empty() {
            anno.label(label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
    }
    for l in &p.lines {
        let style = l.color.stroke_width(l.width);
        let pts: Vec<(f64, f64)> = l.points.iter().map(|&(a, b)| (a, map(b))).collect();
        let anno = match l.stroke {
            Stroke::Solid => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?,
            Stroke::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(err)?,
            Stroke::Dotted => chart
                .draw_series(DashedLineSeries::new(pts, 2, 4, style))
                .map_err(err)?,
        };
        anno.label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(colors::GREY)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| format!("{e:?}"))?;
    let areas = root.split_evenly((fig.panels.len(), 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(|e| format!("{e:?}"))
}

/// Writes `dir/<name>.svg` and `dir/<name>.png`.
pub fn render(fig: &Figure, dir: &Path) -> Result<(), String> {
    register();
    let svg = dir.join(format!("{}.svg", fig.name));
    draw(SVGBackend::new(&svg, fig.size).into_drawing_area(), fig)
        .map_err(|e| format!("{}: {e}", svg.display()))?;
    let png = dir.join(format!("{}.png", fig.name));
    draw(BitMapBackend::new(&png, fig.size).into_drawing_area(), fig)
        .map_err(|e| format!("{}: {e}", png.display()))
}
