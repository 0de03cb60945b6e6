//! The project's figures, drawn by one module for `cargo xtask reproduce`, `cargo xtask
//! studies` and `amca plot`.
//!
//! - [`plot`]: a small figure description ([`Figure`] of [`Panel`]s of [`Line`]s) and one
//!   renderer, [`render`] ([`render_svg`], [`render_png`]), that draws SVG and PNG bytes
//!   with an embedded font (DejaVu Sans), so PNGs look the same on a machine without font
//!   packages. The crate writes no file: its callers write the bytes (through `records`,
//!   atomically, as `<name>.svg` and `<name>.png`: [`Rendered::files`]).
//! - [`text`]: PNG text laid out and rasterised correctly (plotters' own bitmap text drops
//!   each glyph's side bearing).
//! - [`table`]: a numeric CSV read by header names (`run.csv`).
//! - [`paper`]: the paper's figure set (figs. 2–9) for one or several recorded runs.
//!
//! ```
//! use figures::{Figure, Line, Panel, Stroke, colors, render};
//! let mut p = Panel::new("a sine", "time t (s)", "y (px)");
//! p.lines.push(Line::new(
//!     "sin t",
//!     (0..100).map(|k| (k as f64 * 0.1, (k as f64 * 0.1).sin())).collect(),
//!     colors::BLUE,
//!     Stroke::Solid,
//!     2,
//! ));
//! let fig = Figure { name: "sine".into(), panels: vec![p], size: (600, 400) };
//! let drawn = render(&fig).unwrap();
//! assert!(drawn.svg.starts_with("<svg"));
//! assert_eq!(&drawn.png[1..4], b"PNG");
//! let [(svg_name, _), (png_name, _)] = drawn.files();
//! assert_eq!((svg_name.as_str(), png_name.as_str()), ("sine.svg", "sine.png"));
//! ```

pub mod paper;
pub mod plot;
pub mod table;
pub mod text;

pub use paper::{RunSeries, overview, paper_figures};
pub use plot::{
    DPI_RANGE, Figure, LAYOUT_DPI, Legend, Line, Panel, Rendered, Stroke, colors, render,
    render_pdf, render_png, render_png_at, render_svg, thin,
};
pub use table::{Table, TableError};
