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
}

/// Draws the figures; prints each file written.
pub fn plot(args: &PlotArgs) -> Result<(), Failure> {
    let runs = load_all(&args.runs)?;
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
            &format!("{}: y follows y_d", one.label),
        ));
    }
    for fig in &figs {
        let drawn = figures::render(fig).map_err(output_failure)?;
        let [(svg_name, svg), (png_name, png)] = drawn.files();
        let svg = write(&args.out, &svg_name, svg)?;
        let png = write(&args.out, &png_name, png)?;
        say!("wrote {} and {}", svg.display(), png.display());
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
