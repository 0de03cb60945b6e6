//! A small figure description ([`Figure`] of [`Panel`]s of [`Line`]s) and one renderer
//! to SVG and PNG bytes (plotters, in memory), with an embedded font so PNGs render the
//! same on a machine without font packages. Nothing here writes a file.

use crate::text::{FONT_BYTES, TextFix};
use plotters::coord::Shift;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::sync::Once;

static REGISTER: Once = Once::new();

fn register() {
    REGISTER.call_once(|| {
        // Registering a valid embedded font cannot fail; if it did, text would be missing
        // and the drawing call reports it.
        let _ = register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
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

impl Line {
    /// A line from its parts.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        color: RGBColor,
        stroke: Stroke,
        width: u32,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            color,
            stroke,
            width,
        }
    }
}

/// Where a panel's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Legend {
    /// Inside the plot, in the corner that covers the fewest data (upper right on ties).
    #[default]
    Auto,
    /// Inside the plot, upper right.
    UpperRight,
    /// Inside the plot, upper left.
    UpperLeft,
    /// Inside the plot, lower right.
    LowerRight,
    /// Inside the plot, lower left.
    LowerLeft,
    /// In a column right of the plot (covers no data).
    Outside,
    /// No legend.
    Hidden,
}

/// One chart.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Caption above the chart.
    pub caption: String,
    /// x-axis label with units.
    pub x_label: String,
    /// y-axis label with units.
    pub y_label: String,
    /// Data series (drawn as polylines in order: later ones on top).
    pub lines: Vec<Line>,
    /// Horizontal reference lines (value, label), dashed grey.
    pub hlines: Vec<(f64, String)>,
    /// Draw the y axis growing downwards (image coordinates).
    pub invert_y: bool,
    /// Keep equal scales on both axes (for image paths).
    pub equal_aspect: bool,
    /// The x range; `None`: the data's extent. Time axes pass (0, duration) so that the
    /// last tick (10 s) is drawn.
    pub x_range: Option<(f64, f64)>,
    /// Logarithmic y axis (values ≤ 0 are drawn at the axis' lower end).
    pub log_y: bool,
    /// Where the legend goes.
    pub legend: Legend,
}

impl Panel {
    /// A panel with a caption and axis labels, no data yet.
    pub fn new(
        caption: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            caption: caption.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }
}

/// A figure: panels stacked vertically.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Name, the stem of its files (`<name>.svg`, `<name>.png`), e.g. `fig2-y1`.
    pub name: String,
    /// The panels.
    pub panels: Vec<Panel>,
    /// Size in px.
    pub size: (u32, u32),
}

/// Palettes that read well in print and for colour-blind readers.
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
    /// Eight distinguishable colours (Okabe–Ito, yellow replaced by brown and grey for
    /// contrast on white), in order; pure black is left to the axes.
    pub const CYCLE: [RGBColor; 8] = [BLUE, VERMILLION, GREEN, PURPLE, ORANGE, SKY, BROWN, GREY];
    /// Twelve distinguishable colours for figures with more series than [`CYCLE`] holds:
    /// Paul Tol's "muted" nine (colour-blind safe), then three dark ones.
    pub const MANY: [RGBColor; 12] = [
        RGBColor(51, 34, 136),   // indigo
        RGBColor(204, 102, 119), // rose
        RGBColor(17, 119, 51),   // green
        RGBColor(136, 204, 238), // cyan
        RGBColor(221, 204, 119), // sand
        RGBColor(136, 34, 85),   // wine
        RGBColor(68, 170, 153),  // teal
        RGBColor(153, 153, 51),  // olive
        RGBColor(170, 68, 153),  // purple
        RGBColor(0, 0, 0),       // black
        RGBColor(230, 97, 1),    // orange
        RGBColor(90, 90, 90),    // dark grey
    ];
    /// The `k`-th of `n` series: [`CYCLE`] when it has room for all `n`, else [`MANY`].
    pub fn pick(k: usize, n: usize) -> RGBColor {
        if n <= CYCLE.len() {
            CYCLE[k % CYCLE.len()]
        } else {
            MANY[k % MANY.len()]
        }
    }
}

/// Keeps the envelope of a dense series: for each bucket of points, its first, minimum and
/// maximum (in order), so ripple and spikes survive the thinning; the last point is kept.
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

/// The data's extent: ((x0, x1), (y0, y1)), finite values only; y padded by 8 % (or by a
/// factor on a log axis).
fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y_pos_min = f64::INFINITY;
    for l in &panel.lines {
        for &(a, b) in &l.points {
            if a.is_finite() && b.is_finite() {
                x = (x.0.min(a), x.1.max(a));
                y = (y.0.min(b), y.1.max(b));
                if b > 0.0 {
                    y_pos_min = y_pos_min.min(b);
                }
            }
        }
    }
    for (v, _) in &panel.hlines {
        if v.is_finite() {
            y = (y.0.min(*v), y.1.max(*v));
            if *v > 0.0 {
                y_pos_min = y_pos_min.min(*v);
            }
        }
    }
    if !x.0.is_finite() {
        x = (0.0, 1.0);
    }
    if !y.0.is_finite() {
        y = (0.0, 1.0);
    }
    if let Some(r) = panel.x_range {
        x = r;
    }
    if x.1 - x.0 <= 0.0 {
        x = (x.0 - 0.5, x.0 + 0.5);
    }
    if panel.log_y {
        let hi = if y.1 > 0.0 { y.1 } else { 1.0 };
        // At most eight decades below the top, so a single zero does not flatten the rest.
        let lo = y_pos_min.min(hi).max(hi * 1e-8);
        let lo = if lo.is_finite() { lo } else { hi * 1e-3 };
        let (lo, hi) = if hi / lo < 10.0 {
            (hi / 10.0, hi)
        } else {
            (lo, hi)
        };
        return (x, (lo / 1.3, hi * 1.3));
    }
    let span = (y.1 - y.0).abs().max(1e-9);
    (x, (y.0 - 0.08 * span, y.1 + 0.08 * span))
}

/// A tick label on a linear axis spanning `span`: a value within 10⁻⁹ of the span of
/// zero is zero (the axis' steps are sums of floats: "0", never "-2e-16").
fn tick_on(v: f64, span: f64) -> String {
    if v.abs() <= span.abs() * 1e-9 {
        "0".into()
    } else {
        tick(v)
    }
}

/// Tick label: whole numbers without decimals, others with up to three, trailing zeros
/// removed ("10", "2.5", "0.125").
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.0e}");
    }
    let s = if a >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    };
    if s == "-0" { "0".into() } else { s }
}

/// The width (px) of an outside legend for these entries at `font` px.
fn legend_width(entries: &[(String, ShapeStyle, Stroke)], font: f64) -> u32 {
    let text = entries
        .iter()
        .map(|(l, _, _)| crate::text::layout(l, font as f32).width)
        .fold(0.0f32, f32::max);
    (text as u32).saturating_add(58)
}

/// Draws a legend swatch: a short line in the series' style (dashes for dashed series).
fn swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x, y): (i32, i32),
    style: ShapeStyle,
    stroke: Stroke,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    match stroke {
        Stroke::Solid => area.draw(&PathElement::new(vec![(x, y), (x + 28, y)], style)),
        Stroke::Dashed => {
            for k in 0..3 {
                let x0 = x + k * 11;
                area.draw(&PathElement::new(vec![(x0, y), (x0 + 7, y)], style))?;
            }
            Ok(())
        }
        Stroke::Dotted => {
            for k in 0..5 {
                let x0 = x + k * 6;
                area.draw(&PathElement::new(vec![(x0, y), (x0 + 2, y)], style))?;
            }
            Ok(())
        }
    }
}

/// The inside corner whose legend box covers the fewest points of the panel's lines
/// (segments sampled, so a line crossing a corner counts). `frac` maps a data point to
/// the plot's unit square (y = 1 at the top); `box_frac` is the legend's size in it.
fn auto_corner(p: &Panel, frac: impl Fn(f64, f64) -> (f64, f64), box_frac: (f64, f64)) -> Legend {
    let (bw, bh) = box_frac;
    let corners = [
        (Legend::UpperRight, 1.0 - bw, 1.0, 1.0 - bh, 1.0),
        (Legend::UpperLeft, 0.0, bw, 1.0 - bh, 1.0),
        (Legend::LowerRight, 1.0 - bw, 1.0, 0.0, bh),
        (Legend::LowerLeft, 0.0, bw, 0.0, bh),
    ];
    let mut counts = [0usize; 4];
    let mut add = |(fx, fy): (f64, f64)| {
        for (k, &(_, xa, xb, ya, yb)) in corners.iter().enumerate() {
            if fx >= xa && fx <= xb && fy >= ya && fy <= yb {
                counts[k] += 1;
            }
        }
    };
    let mut walk = |pts: &[(f64, f64)]| {
        let mut prev: Option<(f64, f64)> = None;
        for &(x, y) in pts {
            if !(x.is_finite() && y.is_finite()) {
                prev = None;
                continue;
            }
            let b = frac(x, y);
            if let Some(a) = prev {
                for i in 1..=8 {
                    let f = f64::from(i) / 8.0;
                    add((a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1)));
                }
            } else {
                add(b);
            }
            prev = Some(b);
        }
    };
    for l in &p.lines {
        walk(&l.points);
    }
    let (x0, x1) = p.x_range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    for (v, _) in &p.hlines {
        let (a, b) = (x0.max(-1e300), x1.min(1e300));
        if a.is_finite() && b.is_finite() {
            walk(&[(a, *v), (b, *v)]);
        }
    }
    let best = (0..4).min_by_key(|&k| counts[k]).unwrap_or(0);
    corners[best].0
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    // Legend entries: every labelled line and hline.
    let hline_style = colors::GREY.stroke_width(1);
    let mut entries: Vec<(String, ShapeStyle, Stroke)> = Vec::new();
    for (_, label) in &p.hlines {
        if !label.is_empty() {
            entries.push((label.clone(), hline_style, Stroke::Dashed));
        }
    }
    for l in &p.lines {
        if !l.label.is_empty() {
            entries.push((l.label.clone(), l.color.stroke_width(l.width), l.stroke));
        }
    }
    let (plot_area, legend_area) = if p.legend == Legend::Outside && !entries.is_empty() {
        let (w, _) = area.dim_in_pixel();
        let lw = legend_width(&entries, 15.0).min(w / 2);
        let (a, b) = area.split_horizontally(w - lw);
        (a, Some(b))
    } else {
        (area.clone(), None)
    };
    let ((x0, x1), (mut y0, mut y1)) = bounds(p);
    let (mut x0, mut x1) = (x0, x1);
    if p.equal_aspect {
        let (w, h) = plot_area.dim_in_pixel();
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
    let legend = if p.legend == Legend::Auto {
        let (w, h) = plot_area.dim_in_pixel();
        let (pw, ph) = (
            f64::from(w.saturating_sub(70 + 12 + 24)).max(1.0),
            f64::from(h.saturating_sub(45 + 24 + 30)).max(1.0),
        );
        let box_frac = (
            (f64::from(legend_width(&entries, 15.0)) + 12.0) / pw,
            (22.0 * entries.len() as f64 + 16.0) / ph,
        );
        let (lx0, lx1, ly0, ly1) = (x0, x1, y0, y1);
        let log = |v: f64| v.max(ly0).log10();
        auto_corner(
            p,
            |x, y| {
                let fx = (x - lx0) / (lx1 - lx0);
                let fy = if p.log_y {
                    (log(y) - log(ly0)) / (log(ly1) - log(ly0))
                } else if p.invert_y {
                    (ly1 - y) / (ly1 - ly0)
                } else {
                    (y - ly0) / (ly1 - ly0)
                };
                (fx, fy)
            },
            box_frac,
        )
    } else {
        p.legend
    };
    let mut builder = ChartBuilder::on(&plot_area);
    // No caption, no space for one (`amca plot --no-titles`: a paper's caption carries it).
    if !p.caption.is_empty() {
        builder.caption(&p.caption, ("sans-serif", 22));
    }
    builder
        .margin(12)
        .margin_right(24)
        .x_label_area_size(45)
        .y_label_area_size(70);
    let lo = y0;
    if p.log_y {
        let chart = builder
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(err)?;
        let axis = AxisY {
            range: (y0, y1),
            log: true,
        };
        fill(
            chart,
            p,
            legend,
            &entries,
            x0,
            x1,
            axis,
            |v| v.max(lo),
            |v| v,
        )?;
    } else if p.invert_y {
        // An inverted axis is drawn as −y with labels negated back.
        let chart = builder.build_cartesian_2d(x0..x1, -y1..-y0).map_err(err)?;
        let axis = AxisY {
            range: (-y1, -y0),
            log: false,
        };
        fill(chart, p, legend, &entries, x0, x1, axis, |v| -v, |v| -v)?;
    } else {
        let chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
        let axis = AxisY {
            range: (y0, y1),
            log: false,
        };
        fill(chart, p, legend, &entries, x0, x1, axis, |v| v, |v| v)?;
    }
    if let Some(la) = legend_area {
        let font = ("sans-serif", 15).into_font().color(&BLACK);
        let top = 12 + 30; // below the caption, level with the plot's top
        for (k, (label, style, stroke)) in entries.iter().enumerate() {
            let y = top + 12 + 22 * k as i32;
            swatch(&la, (6, y), *style, *stroke).map_err(err)?;
            la.draw(&Text::new(
                label.clone(),
                (42, y),
                font.clone().pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Left,
                    plotters::style::text_anchor::VPos::Center,
                )),
            ))
            .map_err(err)?;
        }
    }
    Ok(())
}

/// The five segments (pixel offsets from the swatch's left end) of an inside legend's
/// swatch: one 24 px line, three dashes or five dots, like the series.
fn swatch_segments(stroke: Stroke) -> [(i32, i32); 5] {
    match stroke {
        Stroke::Solid => [(0, 5), (5, 10), (10, 15), (15, 20), (20, 24)],
        Stroke::Dashed => [(0, 6), (9, 15), (18, 24), (18, 24), (18, 24)],
        Stroke::Dotted => [(0, 2), (5, 7), (10, 12), (15, 17), (20, 22)],
    }
}

/// A chart's y axis: its range in axis values, and whether it is logarithmic.
#[derive(Debug, Clone, Copy)]
struct AxisY {
    range: (f64, f64),
    log: bool,
}

impl AxisY {
    /// An axis value in a coordinate that is linear on the page.
    fn linear(&self, v: f64) -> f64 {
        if self.log { v.log10() } else { v }
    }
    fn unlinear(&self, v: f64) -> f64 {
        if self.log { 10f64.powf(v) } else { v }
    }
}

/// The part of the segment a–b inside the box (Liang–Barsky), if any.
fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    bx: (f64, f64),
    by: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - bx.0),
        (dx, bx.1 - a.0),
        (-dy, a.1 - by.0),
        (dy, by.1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some((at(t0), at(t1)))
}

/// A polyline clipped to the box: the pieces inside, in order, each a polyline (a segment
/// that leaves the box ends on its border, one that enters starts there). Every backend then
/// draws inside the plot area.
fn clip_polyline(pts: &[(f64, f64)], bx: (f64, f64), by: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let inside = |p: (f64, f64)| p.0 >= bx.0 && p.0 <= bx.1 && p.1 >= by.0 && p.1 <= by.1;
    if pts.len() == 1 && inside(pts[0]) {
        return vec![pts.to_vec()];
    }
    for w in pts.windows(2) {
        let Some((a, b)) = clip_segment(w[0], w[1], bx, by) else {
            continue;
        };
        match pieces.last_mut() {
            Some(piece) if piece.last() == Some(&a) => piece.push(b),
            _ => pieces.push(vec![a, b]),
        }
    }
    pieces
}

/// Draws the mesh, the series and an inside legend on a built chart. `to_axis` maps a data
/// value to the axis (negation for an inverted axis, clamping for a log axis), `to_label`
/// maps an axis value back for the tick labels. Every series is clipped to the plot area
/// (`axis`, x0..x1), and a line wider than 1 px is drawn segment by segment: a polyline's
/// mitred joins at the sharp reversals of a chattering signal reach far outside it.
#[allow(clippy::too_many_arguments)]
fn fill<'a, DB, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<RangedCoordf64, Y>>,
    p: &Panel,
    legend: Legend,
    entries: &[(String, ShapeStyle, Stroke)],
    x0: f64,
    x1: f64,
    axis: AxisY,
    to_axis: impl Fn(f64) -> f64,
    to_label: impl Fn(f64) -> f64,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| format!("{e:?}");
    let y_span = if axis.log {
        0.0
    } else {
        axis.range.1 - axis.range.0
    };
    let y_fmt = |v: &f64| tick_on(to_label(*v), y_span);
    let x_fmt = |v: &f64| tick_on(*v, x1 - x0);
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    let inside = !matches!(legend, Legend::Outside | Legend::Hidden);
    let hline_style = colors::GREY.stroke_width(1);
    for (v, label) in &p.hlines {
        let y = to_axis(*v);
        let anno = chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, y), (x1, y)],
                3,
                4,
                hline_style,
            ))
            .map_err(err)?;
        if inside && !label.is_empty() {
            anno.label(label.clone()).legend(move |c| {
                let [a, b, d, e, f] = swatch_segments(Stroke::Dashed)
                    .map(|(x0, x1)| PathElement::new(vec![(x0, 0), (x1, 0)], hline_style));
                EmptyElement::at(c) + a + b + d + e + f
            });
        }
    }
    #[cfg(test)]
    tests::PLOT_AREAS.with(|a| {
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        a.borrow_mut().push((xr, yr));
    });
    let by = (
        axis.linear(axis.range.0.min(axis.range.1)),
        axis.linear(axis.range.0.max(axis.range.1)),
    );
    for l in &p.lines {
        let style = l.color.stroke_width(l.width);
        let pts: Vec<(f64, f64)> = l
            .points
            .iter()
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|&(a, b)| (a, axis.linear(to_axis(b))))
            .filter(|(_, b)| b.is_finite())
            .collect();
        let pieces: Vec<Vec<(f64, f64)>> = clip_polyline(&pts, (x0, x1), by)
            .into_iter()
            .map(|piece| {
                piece
                    .into_iter()
                    .map(|(a, b)| (a, axis.unlinear(b)))
                    .collect()
            })
            .collect();
        let anno = match l.stroke {
            Stroke::Solid if l.width > 1 => chart
                .draw_series(pieces.iter().flat_map(|piece| {
                    piece
                        .windows(2)
                        .map(move |w| PathElement::new(vec![w[0], w[1]], style))
                }))
                .map_err(err)?,
            Stroke::Solid => chart
                .draw_series(
                    pieces
                        .into_iter()
                        .map(|piece| PathElement::new(piece, style)),
                )
                .map_err(err)?,
            Stroke::Dashed | Stroke::Dotted => {
                let (dash, gap) = if l.stroke == Stroke::Dashed {
                    (8, 5)
                } else {
                    (2, 4)
                };
                let mut pieces = pieces.into_iter();
                let first = pieces.next().unwrap_or_default();
                for rest in pieces {
                    chart
                        .draw_series(DashedLineSeries::new(rest, dash, gap, style))
                        .map_err(err)?;
                }
                // The first piece last: its series carries the legend entry.
                chart
                    .draw_series(DashedLineSeries::new(first, dash, gap, style))
                    .map_err(err)?
            }
        };
        if inside && !l.label.is_empty() {
            let stroke = l.stroke;
            anno.label(l.label.clone()).legend(move |c| {
                let [a, b, d, e, f] = swatch_segments(stroke)
                    .map(|(x0, x1)| PathElement::new(vec![(x0, 0), (x1, 0)], style));
                EmptyElement::at(c) + a + b + d + e + f
            });
        }
    }
    if inside && !entries.is_empty() {
        let pos = match legend {
            Legend::UpperLeft => SeriesLabelPosition::UpperLeft,
            Legend::LowerRight => SeriesLabelPosition::LowerRight,
            Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
            _ => SeriesLabelPosition::UpperRight,
        };
        chart
            .configure_series_labels()
            .position(pos)
            .background_style(WHITE.mix(0.85))
            .border_style(colors::GREY)
            .label_font(("sans-serif", 15))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| format!("{e:?}"))?;
    let areas = root.split_evenly((fig.panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel)?;
    }
    root.present().map_err(|e| format!("{e:?}"))
}

/// A figure drawn: its name, SVG text and PNG bytes, for the caller to write (through
/// `records`: the figures crate writes no file).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Rendered {
    /// The figure's name, the file stem ([`Figure::name`]).
    pub name: String,
    /// The SVG document.
    pub svg: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
}

impl Rendered {
    /// The two files: (`<name>.svg`, its bytes) and (`<name>.png`, its bytes).
    pub fn files(&self) -> [(String, &[u8]); 2] {
        [
            (format!("{}.svg", self.name), self.svg.as_bytes()),
            (format!("{}.png", self.name), &self.png),
        ]
    }
}

/// The figure's size, if it is within 100–8000 px on each side.
fn checked_size(fig: &Figure) -> Result<(u32, u32), String> {
    let (w, h) = fig.size;
    if (100..=8000).contains(&w) && (100..=8000).contains(&h) {
        Ok((w, h))
    } else {
        Err(format!(
            "{}: size {w}×{h} px is outside 100–8000 px",
            fig.name
        ))
    }
}

/// Draws `fig` as an SVG document.
pub fn render_svg(fig: &Figure) -> Result<String, String> {
    register();
    let size = checked_size(fig)?;
    let mut svg = String::new();
    draw(
        SVGBackend::with_string(&mut svg, size).into_drawing_area(),
        fig,
    )
    .map_err(|e| format!("{}.svg: {e}", fig.name))?;
    Ok(crate::text::svg_subscripts(&svg))
}

/// Draws `fig` as a PNG file's bytes (RGB, 8 bits per channel, the `image` crate's default
/// PNG encoding: the bytes plotters' `BitMapBackend` would save).
pub fn render_png(fig: &Figure) -> Result<Vec<u8>, String> {
    use image::ImageEncoder;
    register();
    let (w, h) = checked_size(fig)?;
    let mut pixels = vec![0u8; 3 * w as usize * h as usize];
    draw(
        TextFix(BitMapBackend::with_buffer(&mut pixels, (w, h))).into_drawing_area(),
        fig,
    )
    .map_err(|e| format!("{}.png: {e}", fig.name))?;
    let mut png = Vec::with_capacity(pixels.len() / 4);
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&pixels, w, h, image::ColorType::Rgb8)
        .map_err(|e| format!("{}.png: {e}", fig.name))?;
    Ok(png)
}

/// A figure's px per inch: its size is a layout in CSS px, so the SVG, the PDF page and the
/// PNG (in its pHYs chunk) all say the same physical size, `size / 96` inches.
pub const LAYOUT_DPI: u32 = 96;
/// The resolutions [`render_png_at`] draws at, dots per inch.
pub const DPI_RANGE: std::ops::RangeInclusive<u32> = 24..=1200;
/// The most pixels of one PNG at another resolution (200 megapixels, 600 MB of RGB).
pub const MAX_PNG_PIXELS: u64 = 200_000_000;

/// The usvg options of the PDF and the rasterised PNG: the embedded DejaVu Sans only.
fn usvg_options() -> &'static svg2pdf::usvg::Options<'static> {
    use std::sync::OnceLock;
    static OPTIONS: OnceLock<svg2pdf::usvg::Options<'static>> = OnceLock::new();
    OPTIONS.get_or_init(|| {
        let mut o = svg2pdf::usvg::Options::default();
        let db = o.fontdb_mut();
        db.load_font_data(FONT_BYTES.to_vec());
        db.set_sans_serif_family("DejaVu Sans");
        o.font_family = "DejaVu Sans".into();
        o
    })
}

fn svg_tree(fig: &Figure, ext: &str) -> Result<svg2pdf::usvg::Tree, String> {
    let svg = render_svg(fig)?;
    svg2pdf::usvg::Tree::from_str(&svg, usvg_options())
        .map_err(|e| format!("{}.{ext}: the SVG does not parse: {e}", fig.name))
}

/// Draws `fig` as a one-page vector PDF: its SVG ([`render_svg`]) converted by `svg2pdf`,
/// the text set in the same embedded DejaVu Sans (glyphs embedded, subset). The page is
/// the figure's size at [`LAYOUT_DPI`] (a 960 px wide figure is 10 in, 720 pt).
pub fn render_pdf(fig: &Figure) -> Result<Vec<u8>, String> {
    let tree = svg_tree(fig, "pdf")?;
    svg2pdf::to_pdf(
        &tree,
        svg2pdf::ConversionOptions::default(),
        svg2pdf::PageOptions {
            dpi: LAYOUT_DPI as f32,
        },
    )
    .map_err(|e| format!("{}.pdf: {e}", fig.name))
}

/// Draws `fig` as a PNG at `dpi` dots per inch: at [`LAYOUT_DPI`] exactly [`render_png`]'s
/// bytes; at another resolution the same layout with `dpi / 96` as many pixels per side —
/// the figure's SVG rasterised by resvg — and the resolution in the PNG's pHYs chunk.
pub fn render_png_at(fig: &Figure, dpi: u32) -> Result<Vec<u8>, String> {
    if dpi == LAYOUT_DPI {
        return render_png(fig);
    }
    if !DPI_RANGE.contains(&dpi) {
        return Err(format!(
            "{}.png: {dpi} dpi is outside {}–{} dpi",
            fig.name,
            DPI_RANGE.start(),
            DPI_RANGE.end()
        ));
    }
    let (w, h) = checked_size(fig)?;
    let scale = dpi as f32 / LAYOUT_DPI as f32;
    let (pw, ph) = (
        (w as f32 * scale).round() as u32,
        (h as f32 * scale).round() as u32,
    );
    if u64::from(pw) * u64::from(ph) > MAX_PNG_PIXELS {
        return Err(format!(
            "{}.png: {pw}×{ph} px at {dpi} dpi is more than {MAX_PNG_PIXELS} pixels: lower --dpi or --size",
            fig.name
        ));
    }
    let tree = svg_tree(fig, "png")?;
    let mut pixmap = resvg::tiny_skia::Pixmap::new(pw, ph)
        .ok_or_else(|| format!("{}.png: cannot allocate {pw}×{ph} px", fig.name))?;
    pixmap.fill(resvg::tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // Opaque (white underneath): RGB, as render_png writes.
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::with_capacity(rgb.len() / 4);
    let mut enc = png::Encoder::new(&mut out, pw, ph);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let per_metre = (f64::from(dpi) / 0.0254).round() as u32;
    enc.set_pixel_dims(Some(png::PixelDimensions {
        xppu: per_metre,
        yppu: per_metre,
        unit: png::Unit::Meter,
    }));
    let err = |e: png::EncodingError| format!("{}.png: {e}", fig.name);
    let mut writer = enc.write_header().map_err(err)?;
    writer.write_image_data(&rgb).map_err(err)?;
    writer.finish().map_err(err)?;
    Ok(out)
}

/// Draws `fig` as SVG and PNG ([`render_svg`], [`render_png`]).
pub fn render(fig: &Figure) -> Result<Rendered, String> {
    Ok(Rendered {
        name: fig.name.clone(),
        svg: render_svg(fig)?,
        png: render_png(fig)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    thread_local! {
        /// The plot areas (pixel ranges) of the panels drawn last on this thread.
        pub(super) static PLOT_AREAS: std::cell::RefCell<Vec<(std::ops::Range<i32>, std::ops::Range<i32>)>> =
            const { std::cell::RefCell::new(Vec::new()) };
    }

    #[test]
    fn a_figure_renders_to_a_one_page_pdf_with_its_text() {
        let mut p = Panel::new("V_{max} check", "t (s)", "V (V)");
        p.lines.push(Line::new(
            "a line",
            vec![(0.0, 0.0), (1.0, 1.0)],
            colors::BLUE,
            Stroke::Solid,
            2,
        ));
        let fig = Figure {
            name: "pdf".into(),
            panels: vec![p],
            size: (600, 400),
        };
        let pdf = render_pdf(&fig).unwrap();
        assert!(pdf.starts_with(b"%PDF-"));
        let text = String::from_utf8_lossy(&pdf);
        assert_eq!(
            text.matches("/Type /Page\n").count()
                + text.matches("/Type /Page ").count()
                + text.matches("/Type /Page/").count()
                + text.matches("/Type /Page>").count(),
            1,
            "one page"
        );
        assert!(
            text.contains("FontFile2") || text.contains("FontFile3"),
            "the font is embedded"
        );
    }

    /// `--dpi`: twice the resolution is twice the pixels per side of the same drawing (the
    /// series where the 96 dpi bitmap has it, about four times the dark pixels), 192 dpi in
    /// pHYs.
    #[test]
    fn a_png_at_another_resolution_is_the_same_figure_with_more_pixels() {
        let mut p = Panel::new("y_{1} against t", "t (s)", "y (px)");
        p.lines.push(Line::new(
            "a line",
            (0..200)
                .map(|i| (i as f64, (i as f64 / 20.0).sin()))
                .collect(),
            colors::BLUE,
            Stroke::Solid,
            2,
        ));
        let fig = Figure {
            name: "dpi".into(),
            panels: vec![p],
            size: (600, 400),
        };
        assert_eq!(render_png_at(&fig, 96).unwrap(), render_png(&fig).unwrap());
        let decode = |bytes: &[u8]| {
            let d = png::Decoder::new(std::io::Cursor::new(bytes.to_vec()));
            let mut r = d.read_info().unwrap();
            let dims = r.info().pixel_dims;
            let mut buf = vec![0; r.output_buffer_size()];
            let info = r.next_frame(&mut buf).unwrap();
            (info.width, info.height, dims, buf)
        };
        let (w, h, dims, hi) = decode(&render_png_at(&fig, 192).unwrap());
        assert_eq!((w, h), (1200, 800));
        let dims = dims.expect("a pHYs chunk");
        assert_eq!((dims.xppu, dims.unit), (7559, png::Unit::Meter));
        let (_, _, _, lo) = decode(&render_png(&fig).unwrap());
        // The series' box (its blue pixels) in both, in 96 dpi px: the same place.
        let blue_box = |img: &[u8], w: usize, k: f64| {
            let mut b = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
            for (i, px) in img.chunks_exact(3).enumerate() {
                if px[2] > 120 && px[0] < 60 && px[1] < 140 && px[1] > 60 {
                    let (x, y) = ((i % w) as f64 / k, (i / w) as f64 / k);
                    b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
                }
            }
            b
        };
        let (a, b) = (blue_box(&hi, 1200, 2.0), blue_box(&lo, 600, 1.0));
        for (u, v) in [(a.0, b.0), (a.1, b.1), (a.2, b.2), (a.3, b.3)] {
            assert!(
                (u - v).abs() <= 2.0,
                "series box {a:?} at 192 dpi, {b:?} at 96"
            );
        }
        // Dark (text and axis) pixels: about four times as many at twice the resolution.
        let dark = |img: &[u8]| {
            img.chunks_exact(3)
                .filter(|p| p.iter().all(|c| *c < 80))
                .count()
        };
        let ratio = dark(&hi) as f64 / dark(&lo) as f64;
        assert!((2.5..6.0).contains(&ratio), "dark pixels ×{ratio:.2}");
        assert!(
            render_png_at(&fig, 5)
                .unwrap_err()
                .contains("outside 24–1200 dpi")
        );
        let huge = Figure {
            size: (8000, 8000),
            ..fig
        };
        assert!(
            render_png_at(&huge, 1200)
                .unwrap_err()
                .contains("lower --dpi")
        );
    }

    #[test]
    fn clipping_keeps_what_is_inside_and_ends_pieces_on_the_border() {
        let b = ((0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            clip_polyline(&[(0.5, 0.5), (1.5, 0.5), (1.5, 0.7), (0.5, 0.7)], b.0, b.1),
            vec![vec![(0.5, 0.5), (1.0, 0.5)], vec![(1.0, 0.7), (0.5, 0.7)]]
        );
        assert!(clip_polyline(&[(2.0, 2.0), (3.0, 3.0)], b.0, b.1).is_empty());
        assert_eq!(
            clip_polyline(&[(-1.0, 0.5), (2.0, 0.5)], b.0, b.1),
            vec![vec![(0.0, 0.5), (1.0, 0.5)]]
        );
    }

    /// A chattering, saturating series (the README's `camera.frame_rate=100`, k_p = 9 run
    /// looks like this) and an x range narrower than the data: in the PNG, no pixel of the
    /// series' colour lies outside its plot area (its own line width aside).
    #[test]
    fn a_chattering_series_stays_inside_its_plot_area_in_the_png() {
        let red = RGBColor(255, 0, 0);
        let n = 4000;
        let chatter: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * 10.0;
                let v = if i % 2 == 0 { 10.0 } else { -10.0 } * (t / 3.0).min(1.0);
                (t, v + 0.3 * t.sin())
            })
            .collect();
        let mut p = Panel::new("chatter", "t (s)", "V (V)");
        p.x_range = Some((2.0, 8.0));
        p.legend = Legend::Hidden;
        p.lines.push(Line::new("V", chatter, red, Stroke::Solid, 2));
        let fig = Figure {
            name: "chatter".into(),
            panels: vec![p],
            size: (900, 500),
        };
        PLOT_AREAS.with(|a| a.borrow_mut().clear());
        let png = render_png(&fig).unwrap();
        let (xr, yr) = PLOT_AREAS.with(|a| a.borrow()[0].clone());
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        let (w, h) = img.dimensions();
        let mut outside = 0;
        let mut inside = 0;
        for y in 0..h {
            for x in 0..w {
                let px = img.get_pixel(x, y).0;
                if px[0] > 200 && px[1] < 80 && px[2] < 80 {
                    let (x, y) = (x as i32, y as i32);
                    // one line width of slack
                    if x < xr.start - 2 || x > xr.end + 2 || y < yr.start - 2 || y > yr.end + 2 {
                        outside += 1;
                    } else {
                        inside += 1;
                    }
                }
            }
        }
        assert!(inside > 1000, "the series is drawn ({inside} px)");
        assert_eq!(
            outside, 0,
            "{outside} px of the series outside {xr:?} × {yr:?}"
        );
    }

    use proptest::prelude::*;

    #[test]
    fn ticks_read_as_numbers() {
        assert_eq!(tick(10.0), "10");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(0.125), "0.125");
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(512.0), "512");
        assert_eq!(tick(1e-6), "1e-6");
        // A zero made of float steps, on an axis from −1.2 to 1.2.
        assert_eq!(tick_on(-2.2e-16, 2.4), "0");
        assert_eq!(tick_on(1e-6, 1e-5), "1e-6");
    }

    #[test]
    fn log_bounds_ignore_zeros_and_stay_positive() {
        let mut p = Panel::new("c", "x", "y");
        p.log_y = true;
        p.lines.push(Line::new(
            "a",
            vec![(0.0, 0.0), (1.0, 0.01), (2.0, 50.0)],
            colors::BLUE,
            Stroke::Solid,
            1,
        ));
        let (_, (lo, hi)) = bounds(&p);
        assert!(lo > 0.0 && lo < 0.01 && hi > 50.0);
    }

    #[test]
    fn the_automatic_legend_avoids_the_data() {
        // A line along the top: the legend goes to a lower corner; rising: lower right.
        let mut p = Panel::new("c", "x", "y");
        p.lines.push(Line::new(
            "a",
            vec![(0.0, 1.0), (1.0, 1.0)],
            colors::BLUE,
            Stroke::Solid,
            1,
        ));
        let frac = |x: f64, y: f64| (x, y);
        assert!(matches!(
            auto_corner(&p, frac, (0.3, 0.3)),
            Legend::LowerRight | Legend::LowerLeft
        ));
        p.lines[0].points = vec![(0.0, 0.0), (1.0, 1.0)];
        let c = auto_corner(&p, frac, (0.3, 0.3));
        assert!(matches!(c, Legend::UpperLeft | Legend::LowerRight), "{c:?}");
        p.lines[0].points = vec![(0.0, 0.0), (0.5, 0.9), (1.0, 0.0)];
        assert!(matches!(
            auto_corner(&p, frac, (0.2, 0.2)),
            Legend::UpperRight | Legend::UpperLeft
        ));
    }

    #[test]
    fn an_explicit_x_range_wins() {
        let mut p = Panel::new("c", "x", "y");
        p.x_range = Some((0.0, 10.0));
        p.lines.push(Line::new(
            "a",
            vec![(0.0, 1.0), (9.999, 2.0)],
            colors::BLUE,
            Stroke::Solid,
            1,
        ));
        assert_eq!(bounds(&p).0, (0.0, 10.0));
    }

    proptest! {
        /// Thinning keeps the first and last points, every bucket's extremes, order in x,
        /// and at most about max_points points.
        #[test]
        fn thinning_keeps_the_envelope(ys in proptest::collection::vec(-1e3f64..1e3, 1..3000), max in 6usize..400) {
            let pts: Vec<(f64, f64)> = ys.iter().enumerate().map(|(i, y)| (i as f64, *y)).collect();
            let th = thin(&pts, max);
            prop_assert_eq!(th.first(), pts.first());
            prop_assert_eq!(th.last(), pts.last());
            prop_assert!(th.windows(2).all(|w| w[0].0 < w[1].0));
            let lo = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let hi = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(th.iter().any(|p| p.1 == lo) && th.iter().any(|p| p.1 == hi));
            if pts.len() > max { prop_assert!(th.len() <= max + 4, "{} > {}", th.len(), max); }
        }
    }

    #[test]
    fn render_gives_the_svg_and_png_bytes_of_both_files() {
        let mut p = Panel::new("a caption", "time t (s)", "y (px)");
        p.legend = Legend::Outside;
        p.lines.push(Line::new(
            "one",
            vec![(0.0, 1.0), (1.0, 2.0)],
            colors::BLUE,
            Stroke::Dashed,
            2,
        ));
        let fig = Figure {
            name: "t".into(),
            panels: vec![p],
            size: (400, 300),
        };
        let r = render(&fig).unwrap();
        assert!(r.svg.starts_with("<svg") && r.svg.contains("time t (s)"));
        assert_eq!(&r.png[1..4], b"PNG");
        // IHDR: width and height, big-endian, at bytes 16..24.
        assert_eq!(&r.png[16..24], &[0, 0, 1, 144, 0, 0, 1, 44]);
        let [(svg_name, svg), (png_name, png)] = r.files();
        assert_eq!((svg_name.as_str(), png_name.as_str()), ("t.svg", "t.png"));
        assert_eq!((svg, png), (r.svg.as_bytes(), &r.png[..]));
        // The same figure draws the same bytes.
        assert_eq!(render(&fig).unwrap(), r);
        let bad = Figure {
            size: (10, 10),
            ..fig
        };
        assert!(render(&bad).unwrap_err().contains("size"));
        assert!(render_svg(&bad).is_err() && render_png(&bad).is_err());
    }
}
