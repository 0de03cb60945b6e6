//! `amca excite`: designs the Fourier path that excites the arm for identification
//! (`scenario::excite`) and writes the scenario that follows it.

use crate::Failure;
use clap::Args;
use scenario::excite::{ExciteOptions, excite as design};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct ExciteArgs {
    /// The scenario file (TOML): its arm, camera, amplifier and limits.
    scenario: PathBuf,
    /// The log's duration, s: the designed scenario's task.duration.
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Harmonics of the path (2 to 16).
    #[arg(long, default_value_t = 5)]
    harmonics: usize,
    /// The path's period, s (default: the duration in periods of about 10 s).
    #[arg(long)]
    period: Option<f64>,
    /// Random directions tried before the local search.
    #[arg(long, default_value_t = 64)]
    candidates: usize,
    /// The search's seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the scenario here (default: print it).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the design as JSON (condition numbers, ω, peaks, the path) instead of the scenario.
    #[arg(long)]
    json: bool,
    /// Override a scenario value by its TOML path first.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
}

pub fn excite(args: &ExciteArgs) -> Result<(), Failure> {
    let (file, _) =
        scenario::Scenario::load_file(&args.scenario, &args.set).map_err(Failure::input)?;
    let opts = ExciteOptions {
        duration: args.duration,
        harmonics: args.harmonics,
        period: args.period,
        candidates: args.candidates,
        seed: args.seed,
    };
    let e = design(&file, &opts)
        .map_err(|e| Failure::input(format!("{}: {e}", args.scenario.display())))?;
    eprintln!("{}", e.summary(args.duration));
    let text = e.scenario_text(&args.scenario.display().to_string(), args.duration);
    if args.json {
        crate::out(&format!("{:#}\n", e.to_json(args.duration)))?;
    }
    match &args.out {
        None if !args.json => crate::out(&text)?,
        None => {}
        Some(path) => {
            records::write_atomic(path, text.as_bytes())
                .map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}
