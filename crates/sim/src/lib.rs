//! # sim: the closed loop, scenario files and recorded runs
//!
//! Turns the math crates into an experiment: a [`Scenario`] (validated from a TOML
//! [`ScenarioFile`]) describes the robot, the true camera and the controller's belief of
//! it, gains, amplifier, task, rates, disturbances and noise; a [`Simulation`] runs it in
//! the canonical order of spec 2.2:
//!
//! 1. t_k = k h; read q, q̇; frame n is due at the first t_k ≥ n/f_cam − 1e-9 s, when the
//!    camera samples y from the *true* plant (plus noise), delivered after the latency
//!    and held until the next;
//! 2. evaluate y_d, ẏ_d, ÿ_d (the quintic from the first received frame to the target);
//! 3. the controller computes the command from σ, θ̂ of before the step;
//! 4. θ̂ and σ advance by explicit Euler (inside [`amca::Controller::step`]);
//! 5. the plant integrates over [t_k, t_k + h] with the command held (RK4, 4 substeps by
//!    default), torque K_a sat(V) plus disturbances.
//!
//! The camera sees the true plant; the controller sees only measurements. A run is
//! deterministic for a scenario and seed: [`run`] feeds every [`StepRecord`] to a
//! [`Recorder`] ([`Series`] in memory, [`CsvRecorder`] to `run.csv`) and returns a
//! [`Summary`] of the figures of merit, also when it stops early on a divergence
//! ([`SimError`] names the time and cause).
//!
//! ## Example
//!
//! ```
//! let scenario = sim::Scenario::from_toml("").unwrap();          // the reference task
//! let outcome = sim::run(&scenario, &mut ());
//! assert!(outcome.is_ok());
//! assert!(outcome.summary.final_abs_error.iter().all(|e| *e < 1.0));
//! ```

mod camera;
mod error;
mod image_pipeline;
pub mod input;
mod laws;
pub mod model;
pub mod output;
pub mod overrides;
mod plant;
mod record;
mod report;
pub mod resolved;
pub mod runs_csv;
mod scenario;
pub mod shortest;
mod simulator;
pub mod sweep;
mod tuning_design;
pub mod verdict;
mod vision_sections;

pub use camera::{FrameLog, FramePipeline, FrameRecord, GeometricPipeline, TrueImage};
pub use error::{FailureCause, ScenarioError, SimError};
pub use image_pipeline::ImagePipeline;
pub use laws::{
    ArmModelKind, ControllerKind, ControllerSection, DynServo, GainsSection, LawTraits, Mode,
    PdGains, ServoCommand, SignKind,
};
pub use plant::{DisturbanceSection, JointState, Scheme, TruePlant, rk4};
pub use record::{
    CLAIM_FINAL_ERROR_PX, CsvRecorder, INLINE_THETA, RUN_COLUMNS, Recorder, RunColumn, RunStatus,
    Series, Span, StepRecord, Summary, SummaryAccumulator, ThetaHat, csv_header,
    csv_row_from_schema, run_columns, run_columns_help, run_columns_markdown,
};
pub use report::{Issue, Report};
pub use scenario::{
    AmplifierSection, DEFAULT_SCENARIO_TOML, DEFAULT_TARGET_OFFSET, Integrator, LimitsSection,
    MAX_STEPS, MIN_CONTROL_PERIOD, NEAR_SINGULAR_SIN_Q2, NoiseSection, RatesSection, RecordSection,
    RobotSection, Scenario, ScenarioFile, TaskSection,
};
pub use simulator::{RunError, RunOutcome, Simulation, run, run_logged, run_with_progress};
pub use verdict::{Check, Criterion, Verdict, VerdictAccumulator, VerdictContext, VerdictCriteria};
pub use vision_sections::{
    CameraSection, ImageSection, ImageSettings, MAX_IMAGE_PIXELS, MIN_TARGET_RADIUS_PX,
    PipelineKind, TargetSection, ThresholdSpec, WeightsSpec,
};

use std::io;
use std::path::Path;

/// Largest camera latency a scenario may ask for, in frames.
pub const MAX_LATENCY_FRAMES: u32 = 15;

pub use output::{OutputError, write_atomic};

/// Options of [`run_to_dir_with`].
#[derive(Debug, Clone, Copy)]
pub struct RunOptions<'a> {
    /// Write `run.csv` even when its estimate is above `max_output_bytes`.
    pub allow_large_output: bool,
    /// The largest estimated `run.csv` written without `allow_large_output`, bytes.
    pub max_output_bytes: u64,
    /// The resolved file the scenario was built from (`Scenario::load_file`): written as
    /// `scenario.toml`, commented ([`resolved`]), with the other files.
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

/// [`run_to_dir`] with a progress callback (see [`run_with_progress`]).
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
/// writer fails at once with [`OutputError::Locked`]); streams `run.csv` into a unique
/// temporary; commits the three files together with the marker `complete.json` written
/// last. On any error nothing is renamed into place and no temporary remains.
pub fn run_to_dir_with(
    scenario: &Scenario,
    dir: &Path,
    options: &RunOptions<'_>,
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
    let out = output::OutputDir::lock(dir)?;
    let io_at = |name: &str| {
        let path = dir.join(name);
        move |source: io::Error| OutputError::Io { path, source }
    };
    let csv = out.create("run.csv")?;
    let mut rec = CsvRecorder::new(csv, scenario.n_theta(), scenario.decimation());
    let outcome = run_logged(scenario, &mut rec, progress, options.frame_log);
    let outcome = match outcome.error {
        Some(RunError::Io(e)) => return Err(io_at("run.csv")(e)),
        error => RunOutcome { error, ..outcome },
    };
    let csv = rec.finish().map_err(io_at("run.csv"))?;
    let json = serde_json::to_string_pretty(&outcome.summary)
        .map_err(|e| io_at("summary.json")(io::Error::other(e)))?;
    let summary = out.create_with("summary.json", format!("{json}\n").as_bytes())?;
    let mut files = vec![csv, summary];
    if let Some(file) = options.file {
        let resolved = resolved::to_commented_toml(file);
        files.push(out.create_with("scenario.toml", resolved.as_bytes())?);
    }
    out.commit(files)?;
    Ok(outcome)
}
