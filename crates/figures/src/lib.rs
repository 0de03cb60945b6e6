//! The project's figures, drawn by one module for `cargo xtask reproduce`, `cargo xtask
//! studies` and `amca plot`.
//!
//! - [`plot`]: a small figure description ([`Figure`] of [`Panel`]s of [`Line`]s) and one
//!   renderer, [`render`], that writes SVG and PNG with an embedded font (DejaVu Sans), so
//!   PNGs look the same on a machine without font packages.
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
//! let dir = std::env::temp_dir().join(format!("figures-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let [svg, png] = render(&fig, &dir).unwrap();
//! assert!(svg.is_file() && png.is_file());
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

pub mod paper;
pub mod plot;
pub mod table;
pub mod text;

pub use paper::{RunSeries, overview, paper_figures};
pub use plot::{Figure, Legend, Line, Panel, Stroke, colors, render, thin};
pub use table::{Table, TableError};
