//! `amca plot RUN_DIR... [--out DIR]`: the paper's figure set (figs. 2–9) for any run
//! folders, overlaid with a legend entry per run, as SVG and PNG, drawn by the `figures`
//! crate (the same code as `cargo xtask reproduce`).

use crate::Failure;
use crate::rundir::{load_all, output_failure};
use std::path::PathBuf;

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
    std::fs::create_dir_all(&args.out)
        .map_err(|e| output_failure(format!("cannot create {}: {e}", args.out.display())))?;
    let mut figs = figures::paper_figures(&series);
    if let [one] = series.as_slice() {
        figs.push(figures::overview(
            one,
            "fig0-overview",
            &format!("{}: y follows y_d", one.label),
        ));
    }
    for fig in &figs {
        let [svg, png] = figures::render(fig, &args.out).map_err(output_failure)?;
        println!("wrote {} and {}", svg.display(), png.display());
    }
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
