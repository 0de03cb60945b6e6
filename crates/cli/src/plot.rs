//! `amca plot RUN_DIR... [--out DIR]`: the paper's figure set (figs. 2–9) for any run
//! folders, overlaid with a legend entry per run, as SVG and PNG, drawn by the `figures`
//! crate (the same code as `cargo xtask reproduce`) and written through `records`: the
//! folder locked while written (one writer at a time), each file atomically.

use crate::Failure;
use crate::rundir::{load_all, output_failure};
use std::path::{Path, PathBuf};

/// Arguments of `amca plot`.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// Run folders (each with run.csv and summary.json, as `amca run --out DIR` writes).
    #[arg(required = true, value_name = "RUN_DIR")]
    runs: Vec<PathBuf>,
    /// Output folder for the figures.
    #[arg(long, default_value = "plots")]
    out: PathBuf,
    /// Which files to write: svg, png, pdf (vector), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "svg,png")]
    format: Vec<Format>,
    /// Only these figures, by number or name (fig0 … fig9, e.g. --only fig6,fig8).
    #[arg(long, value_delimiter = ',', value_name = "FIG")]
    only: Vec<String>,
    /// A run's name in the legends: --label out/paper=AMCA (default: the folder's name).
    #[arg(long = "label", value_name = "DIR=NAME")]
    labels: Vec<String>,
    /// No titles above the plots (for a paper, whose captions carry them).
    #[arg(long)]
    no_titles: bool,
    /// Every figure's size in px, WxH (100–8000 each; default: each figure's own): its
    /// layout, at 96 px per inch (the SVG's size; the PDF page is the same size in inches).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// The PNG's resolution in dots per inch (24–1200): the same layout with N/96 as many
    /// pixels per side, N dpi in the file (e.g. --size 672x420 --dpi 300 is a 7 in wide
    /// figure of 2100 px).
    #[arg(long, value_name = "N", default_value_t = figures::LAYOUT_DPI, value_parser = parse_dpi)]
    dpi: u32,
}

fn parse_dpi(s: &str) -> Result<u32, String> {
    let r = figures::DPI_RANGE;
    match s.trim().parse::<u32>() {
        Ok(n) if r.contains(&n) => Ok(n),
        Ok(n) => Err(format!("{n} dpi is outside {}–{}", r.start(), r.end())),
        Err(_) => Err(format!("`{s}`: expected a whole number of dots per inch")),
    }
}

/// The files `amca plot` can write.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// SVG (vector).
    Svg,
    /// PNG (raster, the figure's size in px at 96 dpi, or --dpi).
    Png,
    /// PDF (vector, one page of the figure's size at 96 px per inch, the font embedded).
    Pdf,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("`{s}`: expected WxH, e.g. 1200x700"))?;
    let px = |v: &str| -> Result<u32, String> {
        let n: u32 = v
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: `{v}` is not a whole number of px"))?;
        if (100..=8000).contains(&n) {
            Ok(n)
        } else {
            Err(format!("`{s}`: {n} px is outside 100–8000"))
        }
    };
    Ok((px(w)?, px(h)?))
}

/// Applies `--label DIR=NAME` to the runs (matched by the folder as given).
fn apply_labels(runs: &mut [crate::rundir::RunDir], labels: &[String]) -> Result<(), Failure> {
    for spec in labels {
        let (dir, name) = spec
            .split_once('=')
            .ok_or_else(|| Failure::input(format!("--label {spec}: expected DIR=NAME")))?;
        let wanted = Path::new(dir);
        let run = runs
            .iter_mut()
            .find(|r| r.dir == wanted || r.dir.canonicalize().ok() == wanted.canonicalize().ok())
            .ok_or_else(|| {
                Failure::input(format!(
                    "--label {spec}: {dir} is not one of the run folders given"
                ))
            })?;
        run.label = name.to_string();
    }
    Ok(())
}

/// Whether figure `name` (`fig6-voltage-v1`) is selected by `--only` (`fig6`, or its name).
fn selected(name: &str, only: &[String]) -> bool {
    only.is_empty()
        || only
            .iter()
            .any(|o| name == o || name.split('-').next() == Some(o.as_str()))
}

/// Draws the figures; prints each file written.
pub fn plot(args: &PlotArgs) -> Result<(), Failure> {
    let mut runs = load_all(&args.runs)?;
    apply_labels(&mut runs, &args.labels)?;
    let series = runs
        .iter()
        .map(|r| r.series())
        .collect::<Result<Vec<_>, _>>()?;
    // One writer at a time (as `amca render`'s frames); not committed with a complete.json,
    // which would replace a run's own marker when `--out` is the run's folder.
    let lock = records::OutputDir::lock(&args.out).map_err(output_failure)?;
    let mut figs = figures::paper_figures(&series);
    if let [one] = series.as_slice() {
        figs.push(figures::overview(
            one,
            "fig0-overview",
            &format!("{}: y follows y_{{d}}", one.label),
        ));
    }
    let names: Vec<String> = figs.iter().map(|f| f.name.clone()).collect();
    for o in &args.only {
        if !names.iter().any(|n| selected(n, std::slice::from_ref(o))) {
            return Err(Failure::input(format!(
                "--only {o}: no such figure here; the figures: {}",
                names.join(", ")
            )));
        }
    }
    for fig in figs.iter_mut().filter(|f| selected(&f.name, &args.only)) {
        if args.no_titles {
            for p in &mut fig.panels {
                p.caption.clear();
            }
        }
        if let Some(size) = args.size {
            fig.size = size;
        }
        let mut wrote = Vec::new();
        if args.format.contains(&Format::Svg) {
            let svg = figures::render_svg(fig).map_err(output_failure)?;
            wrote.push(write(
                &args.out,
                &format!("{}.svg", fig.name),
                svg.as_bytes(),
            )?);
        }
        if args.format.contains(&Format::Png) {
            let png = figures::render_png_at(fig, args.dpi).map_err(output_failure)?;
            wrote.push(write(&args.out, &format!("{}.png", fig.name), &png)?);
        }
        if args.format.contains(&Format::Pdf) {
            let pdf = figures::render_pdf(fig).map_err(output_failure)?;
            wrote.push(write(&args.out, &format!("{}.pdf", fig.name), &pdf)?);
        }
        let list: Vec<String> = wrote.iter().map(|p| p.display().to_string()).collect();
        say!("wrote {}", list.join(" and "));
    }
    drop(lock);
    for r in &runs {
        if !r.meta.from_file {
            eprintln!(
                "note: {} has no scenario.toml; V_max = {} V is the default's",
                r.dir.display(),
                r.meta.v_max
            );
        }
    }
    Ok(())
}

/// Writes `dir/name` atomically; returns its path.
fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<PathBuf, Failure> {
    let path = dir.join(name);
    records::write_atomic(&path, bytes)
        .map_err(|e| output_failure(format!("cannot write {}: {e}", path.display())))?;
    Ok(path)
}
