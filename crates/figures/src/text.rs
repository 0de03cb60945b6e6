//! Text for bitmap backends, laid out and rasterised correctly.
//!
//! plotters 0.3.7's `ab_glyph` font backend rasterises each glyph at the integer pen
//! position without the glyph's left side bearing (`px_bounds().min.x` is dropped), so
//! glyphs with a large bearing land too far left and the gaps between letters vary:
//! "time" reads "tim e" and "(px)" reads "(p x)". SVG is unaffected (the viewer lays the
//! text out). [`TextFix`] wraps a backend and draws text itself: pen advance plus pair
//! kerning for the layout, each glyph outlined at its own sub-pixel position and blended
//! by coverage.
//!
//! **Subscripts.** A label's `_{…}` is set as a subscript in both backends: here at 70 % of
//! the size, its baseline lowered by a quarter of the size; in SVG ([`svg_subscripts`]) as
//! a `<tspan>` with `baseline-shift="sub"`. A bare `_` is an underscore (run names keep
//! theirs): `y1_{d}` is y1 with subscript d, `run_a` stays `run_a`.

use ab_glyph::{Font, FontRef, Glyph, GlyphId, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};
use std::sync::OnceLock;

/// The embedded font (DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`).
pub(crate) static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok())
        .as_ref()
}

/// The horizontal layout of one line of text.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Each glyph with its pen x position, px from the left end.
    pub glyphs: Vec<(GlyphId, f32)>,
    /// Each glyph's size factor and baseline drop (1 and 0, or a subscript's), in the
    /// order of `glyphs`.
    pub shifts: Vec<(f32, f32)>,
    /// Total advance width, px.
    pub width: f32,
}

/// Size factor of a subscript.
const SUB_SCALE: f32 = 0.7;
/// Baseline drop of a subscript, in units of the size.
const SUB_DROP: f32 = 0.25;

/// `text` cut into runs of normal and subscript text (`_{…}`; an unclosed `_{` is text).
pub fn runs(text: &str) -> Vec<(&str, bool)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("_{") {
        let Some(len) = rest[at + 2..].find('}') else {
            break;
        };
        if at > 0 {
            out.push((&rest[..at], false));
        }
        out.push((&rest[at + 2..at + 2 + len], true));
        rest = &rest[at + 2 + len + 1..];
    }
    if !rest.is_empty() {
        out.push((rest, false));
    }
    out
}

/// `text` as a reader sees it: the markup `_{…}` removed (for widths and tests).
pub fn plain(text: &str) -> String {
    runs(text).into_iter().map(|(s, _)| s).collect()
}

/// Lays out `text` at `size` px (plotters' font size, which ab_glyph takes as the font's
/// ascent-to-descent height): advances plus pair kerning; `_{…}` as a subscript.
pub fn layout(text: &str, size: f32) -> Layout {
    let Some(f) = font() else {
        return Layout {
            glyphs: Vec::new(),
            shifts: Vec::new(),
            width: 0.0,
        };
    };
    let mut glyphs = Vec::with_capacity(text.len());
    let mut shifts = Vec::with_capacity(text.len());
    let mut pen = 0.0f32;
    for (run, sub) in runs(text) {
        let (k, drop) = if sub {
            (SUB_SCALE, SUB_DROP * size)
        } else {
            (1.0, 0.0)
        };
        let sf = f.as_scaled(PxScale::from(size * k));
        let mut prev: Option<GlyphId> = None;
        for c in run.chars() {
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                pen += sf.kern(p, id);
            }
            glyphs.push((id, pen));
            shifts.push((k, drop));
            pen += sf.h_advance(id);
            prev = Some(id);
        }
    }
    Layout {
        glyphs,
        shifts,
        width: pen,
    }
}

/// An SVG document with every `_{…}` of its text set as a subscript `<tspan>`.
pub fn svg_subscripts(svg: &str) -> String {
    if !svg.contains("_{") {
        return svg.to_string();
    }
    runs(svg)
        .into_iter()
        .map(|(s, sub)| {
            if sub {
                format!("<tspan baseline-shift=\"sub\" font-size=\"70%\">{s}</tspan>")
            } else {
                s.to_string()
            }
        })
        .collect()
}

/// Height of plotters' text box for a font size (its `ab_glyph` backend's convention, kept
/// so that anchors place text where plotters expects it).
fn box_height(size: f64) -> i32 {
    (size / 1.24) as i32
}

/// Rasterises `text` with its box's top-left corner at (0, 0): calls `pixel(x, y,
/// coverage)` for every covered pixel. The baseline sits so that capitals are centred in
/// the box.
pub fn rasterise(text: &str, size: f64, mut pixel: impl FnMut(i32, i32, f32)) {
    let Some(f) = font() else { return };
    let scale = PxScale::from(size as f32);
    let cap = f
        .outline_glyph(f.glyph_id('H').with_scale(scale))
        .map_or(0.6 * size as f32, |g| -g.px_bounds().min.y);
    let baseline = 0.5 * box_height(size) as f32 + 0.5 * cap;
    let l = layout(text, size as f32);
    for ((id, x), (k, drop)) in l.glyphs.into_iter().zip(l.shifts) {
        let scale = PxScale::from(scale.x * k);
        let glyph: Glyph = id.with_scale_and_position(scale, point(x, baseline + drop));
        if let Some(outline) = f.outline_glyph(glyph) {
            let b = outline.px_bounds();
            let (x0, y0) = (b.min.x as i32, b.min.y as i32);
            outline.draw(|gx, gy, c| pixel(x0 + gx as i32, y0 + gy as i32, c));
        }
    }
}

/// A backend whose text is drawn by [`rasterise`]; everything else goes to the inner one.
pub struct TextFix<B>(pub B);

impl<B: DrawingBackend> DrawingBackend for TextFix<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }
    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.ensure_prepared()
    }
    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.present()
    }
    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }
    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (iw, ih): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.0.blit_bitmap(pos, (iw, ih), src)
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let w = layout(text, style.size() as f32).width.ceil() as i32;
        let (w, h) = style.transform().transform(w, box_height(style.size()));
        Ok((w.unsigned_abs(), h.unsigned_abs()))
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let size = style.size();
        let width = layout(text, size as f32).width.ceil() as i32;
        let height = box_height(size);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        let mut result = Ok(());
        rasterise(text, size, |x, y, c| {
            if result.is_err() {
                return;
            }
            let (x, y) = trans.transform(x + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && y >= 0 && x < w as i32 && y < h as i32 {
                let c = BackendColor {
                    alpha: color.alpha * f64::from(c.clamp(0.0, 1.0)),
                    rgb: color.rgb,
                };
                result = self.0.draw_pixel((x, y), c);
            }
        });
        result
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Columns of ink of a rasterised string (any coverage above a threshold).
    fn ink_columns(text: &str, size: f64) -> Vec<bool> {
        let w = layout(text, size as f32).width.ceil() as usize + 4;
        let mut cols = vec![false; w];
        rasterise(text, size, |x, _, c| {
            if c > 0.25 && x >= 0 && (x as usize) < w {
                cols[x as usize] = true;
            }
        });
        cols
    }

    #[test]
    fn the_font_loads_and_lays_out() {
        assert!(font().is_some());
        let l = layout("time t (s)", 17.0);
        assert_eq!(l.glyphs.len(), 10);
        assert!(l.width > 50.0 && l.width < 120.0, "{}", l.width);
        // Pen positions increase.
        assert!(l.glyphs.windows(2).all(|w| w[1].1 > w[0].1));
    }

    #[test]
    fn each_glyph_starts_at_its_left_side_bearing() {
        // The bug this module fixes ("tim e", "(p x)"): plotters drew each glyph's ink at
        // the pen position, dropping the side bearing. Here the first inked column of a
        // glyph must sit at the bearing the font's metrics table gives (hmtx, read
        // independently of the outline), within a pixel of anti-aliasing.
        let size = 40.0;
        let f = font().unwrap().as_scaled(PxScale::from(size as f32));
        for c in "timepx(ilj1".chars() {
            let text = c.to_string();
            let cols = ink_columns(&text, size);
            let first = cols.iter().position(|c| *c).unwrap() as f32;
            let lsb = f.h_side_bearing(f.glyph_id(c));
            assert!(
                (first - lsb).abs() <= 1.0,
                "{c}: ink at {first}, bearing {lsb}"
            );
        }
        // And inside words, pen positions follow the advances: the second `i` of "ii" is
        // inked one advance after the first.
        let cols = ink_columns("ii", size);
        let starts: Vec<usize> = (1..cols.len())
            .filter(|&k| cols[k] && !cols[k - 1])
            .collect();
        let adv = f.h_advance(f.glyph_id('i'));
        // Each `i` is one ink run (dot and stem share columns).
        let first = cols.iter().position(|c| *c).unwrap();
        let second = starts.iter().copied().find(|&k| k > first).unwrap();
        assert!(((second - first) as f32 - adv).abs() <= 1.0);
    }

    #[test]
    fn subscripts_are_smaller_lower_and_only_where_marked() {
        assert_eq!(
            runs("y1_{d}, run_a"),
            vec![("y1", false), ("d", true), (", run_a", false)]
        );
        assert_eq!(plain("±V_{max} = 10 V"), "±V_max = 10 V".replace('_', ""));
        assert_eq!(runs("a_{b"), vec![("a_{b", false)], "unclosed: text");
        let l = layout("y_{d}", 20.0);
        assert_eq!(l.shifts, vec![(1.0, 0.0), (0.7, 5.0)]);
        assert!(l.width < layout("yd", 20.0).width);
        // The subscript's ink sits lower than the base letter's.
        let (mut y_base, mut y_sub) = (0, 0);
        let d_x = l.glyphs[1].1 as i32;
        rasterise("y_{d}", 20.0, |x, y, c| {
            if c > 0.5 {
                if x < d_x {
                    y_base = y_base.max(y);
                } else {
                    y_sub = y_sub.max(y);
                }
            }
        });
        assert!(y_sub > y_base - 6, "{y_sub} {y_base}");
        assert_eq!(
            svg_subscripts("<text>y1_{d}, desired</text>"),
            "<text>y1<tspan baseline-shift=\"sub\" font-size=\"70%\">d</tspan>, desired</text>"
        );
    }

    #[test]
    fn the_bitmap_text_fills_its_box() {
        // Ink stays inside the advance width (plus the last glyph's overhang) and the box
        // height that anchors use.
        let size = 20.0;
        let text = "Fig. 2: y1 (px)";
        let l = layout(text, size as f32);
        let (mut x_max, mut y_min, mut y_max) = (i32::MIN, i32::MAX, i32::MIN);
        rasterise(text, size, |x, y, c| {
            if c > 0.1 {
                x_max = x_max.max(x);
                y_min = y_min.min(y);
                y_max = y_max.max(y);
            }
        });
        assert!(f64::from(x_max) <= f64::from(l.width) + 2.0);
        assert!(
            y_min >= -2 && y_max <= box_height(size) + 6,
            "{y_min} {y_max}"
        );
    }
}
