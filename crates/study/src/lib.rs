//! # study: runs and sweeps written to folders
//!
//! One run of a scenario committed into a folder ([`run_to_dir`]: `run.csv`,
//! `summary.json`, the resolved `scenario.toml`, through the one writer, [`records`]), and
//! sweeps ([`sweep`]): a scenario varied along axes, planned, run in parallel, summarised
//! (`runs.csv`, whose columns are [`runs_csv::FIGURES`], and `summary.md`), sharded and
//! merged.
//!
//! ```
//! let sc = scenario::Scenario::from_toml("task.duration = 0.5").unwrap();
//! let dir = std::env::temp_dir().join(format!("amca-study-doc-{}", std::process::id()));
//! let outcome = study::run_to_dir(&sc, &dir).unwrap();
//! assert!(outcome.is_ok());
//! assert!(dir.join("complete.json").is_file());
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

pub mod engine;
pub mod output;
pub mod runs_csv;
pub mod sweep;

pub use output::OutputError;
use scenario::{Scenario, ScenarioFile};
use sim::{CsvRecorder, FrameLog, RunError, RunOutcome, csv_header};
use std::io;
use std::path::Path;

/// Options of [`run_to_dir_with`].
#[derive(Debug, Clone, Copy)]
pub struct RunOptions<'a> {
    /// Write `run.csv` even when its estimate is above `max_output_bytes`.
    pub allow_large_output: bool,
    /// The largest estimated `run.csv` written without `allow_large_output`, bytes.
    pub max_output_bytes: u64,
    /// The resolved file the scenario was built from (`Scenario::load_file`): written as
    /// `scenario.toml`, commented ([`scenario::resolved`]), with the other files.
    pub file: Option<&'a ScenarioFile>,
    /// Log the camera's frames here (`amca render`).
    pub frame_log: Option<&'a FrameLog>,
}

impl Default for RunOptions<'_> {
    fn default() -> Self {
        Self {
            allow_large_output: false,
            max_output_bytes: output::MAX_OUTPUT_BYTES,
            file: None,
            frame_log: None,
        }
    }
}

/// Bytes per value of `run.csv` assumed by [`estimate_csv`] (the paper run averages 18.3
/// per float column, 2 per flag; a sign, 17 digits, a point and a comma are 20).
const CSV_BYTES_PER_VALUE: u64 = 20;

/// The rows and an estimate of the bytes of the `run.csv` that [`run_to_dir`] writes for
/// `scenario` (every `record.decimation`-th control step, plus the header).
pub fn estimate_csv(scenario: &Scenario) -> (u64, u64) {
    let decimation = u64::from(scenario.decimation().max(1));
    let rows = scenario.steps().div_ceil(decimation);
    let columns = csv_header(scenario.n_theta()).split(',').count() as u64;
    (rows, rows.saturating_mul(columns * CSV_BYTES_PER_VALUE))
}

/// Runs `scenario` into `dir` with the default [`RunOptions`]: `run.csv` and
/// `summary.json` (and `scenario.toml` when [`RunOptions::file`] is given), committed together (see [`output`]). Returns the outcome, also
/// when the simulation stopped early (the files then hold everything up to the failure).
pub fn run_to_dir(scenario: &Scenario, dir: &Path) -> Result<RunOutcome, OutputError> {
    run_to_dir_with(scenario, dir, &RunOptions::default(), |_, _| {})
}

/// [`run_to_dir`] with a progress callback (see [`scenario::run_with_progress`]).
pub fn run_to_dir_with_progress(
    scenario: &Scenario,
    dir: &Path,
    progress: impl FnMut(u64, u64),
) -> Result<RunOutcome, OutputError> {
    run_to_dir_with(scenario, dir, &RunOptions::default(), progress)
}

/// [`run_to_dir`] with options and a progress callback.
///
/// Refuses (before creating anything) a `run.csv` estimated ([`estimate_csv`]) above
/// `options.max_output_bytes` unless `options.allow_large_output`; locks `dir` (a second
/// writer fails at once: [`OutputError::is_locked`]); streams `run.csv` into a unique
/// temporary; commits the three files together with the marker `complete.json` written
/// last. On any error nothing is renamed into place and no temporary remains.
pub fn run_to_dir_with(
    scenario: &Scenario,
    dir: &Path,
    options: &RunOptions<'_>,
    progress: impl FnMut(u64, u64),
) -> Result<RunOutcome, OutputError> {
    run_to_dir_recording(scenario, dir, options, &mut (), progress)
}

/// [`run_to_dir_with`], every control step also handed to `also` (which decimates for
/// itself: `amca run --mcap`'s log). An error of `also` stops the run as one writing
/// run.csv would.
pub fn run_to_dir_recording(
    scenario: &Scenario,
    dir: &Path,
    options: &RunOptions<'_>,
    also: &mut dyn sim::Recorder,
    progress: impl FnMut(u64, u64),
) -> Result<RunOutcome, OutputError> {
    let (rows, estimate) = estimate_csv(scenario);
    if !options.allow_large_output && estimate > options.max_output_bytes {
        let decimation = u64::from(scenario.decimation().max(1));
        let per_row = estimate / rows.max(1);
        let fits = (options.max_output_bytes / per_row.max(1)).max(1);
        return Err(OutputError::TooLarge {
            estimate,
            rows,
            limit: options.max_output_bytes,
            suggested_decimation: (scenario.steps().div_ceil(fits)).max(decimation + 1),
        });
    }
    let out = records::OutputDir::lock(dir)?;
    let io_at = |name: &str| {
        let path = dir.join(name);
        move |source: io::Error| OutputError::Records(records::OutputError::Io { path, source })
    };
    let csv = out.create("run.csv")?;
    let mut rec = CsvRecorder::new(csv, scenario.n_theta(), scenario.decimation());
    let outcome =
        scenario::run_logged(scenario, &mut (&mut rec, also), progress, options.frame_log);
    let outcome = match outcome.error {
        Some(RunError::Io(e)) => return Err(io_at("run.csv")(e)),
        error => RunOutcome { error, ..outcome },
    };
    let csv = rec.finish().map_err(io_at("run.csv"))?;
    let json = serde_json::to_string_pretty(&scenario.summary_json(&outcome.summary))
        .map_err(|e| io_at("summary.json")(io::Error::other(e)))?;
    let summary = out.create_with("summary.json", format!("{json}\n").as_bytes())?;
    let mut files = vec![csv, summary];
    if let Some(file) = options.file {
        let resolved = scenario::resolved::to_commented_toml(file);
        files.push(out.create_with("scenario.toml", resolved.as_bytes())?);
    }
    out.commit(files)?;
    Ok(outcome)
}
