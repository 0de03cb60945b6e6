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
mod laws;
pub mod model;
pub mod overrides;
mod plant;
mod record;
mod report;
mod scenario;
mod simulator;
pub mod sweep;

pub use camera::{FramePipeline, GeometricPipeline, TrueImage};
pub use error::{FailureCause, ScenarioError, SimError};
pub use image_pipeline::ImagePipeline;
pub use laws::{
    ArmModelKind, ControllerKind, ControllerSection, DynServo, Mode, PdGains, ServoCommand,
    SignKind,
};
pub use plant::{JointState, Scheme, TruePlant, rk4};
pub use record::{
    CLAIM_FINAL_ERROR_PX, CsvRecorder, MAX_THETA, Recorder, RunStatus, Series, StepRecord, Summary,
    csv_header,
};
pub use report::{Issue, Report};
pub use scenario::*;
pub use simulator::{RunError, RunOutcome, Simulation, run, run_with_progress};

use std::io::{self, Write};
use std::path::Path;

/// Largest camera latency a scenario may ask for, in frames.
pub const MAX_LATENCY_FRAMES: u32 = 15;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = io::BufWriter::new(std::fs::File::create(&tmp)?);
        f.write_all(bytes)?;
        f.flush()?;
    }
    std::fs::rename(&tmp, path)
}

/// Runs `scenario`, streaming `run.csv` into `dir` (atomically: a temporary file renamed
/// at the end, also when the run fails) and writing `summary.json`. Returns the outcome.
pub fn run_to_dir(scenario: &Scenario, dir: &Path) -> io::Result<RunOutcome> {
    run_to_dir_with_progress(scenario, dir, |_, _| {})
}

/// [`run_to_dir`] with a progress callback (see [`run_with_progress`]).
pub fn run_to_dir_with_progress(
    scenario: &Scenario,
    dir: &Path,
    progress: impl FnMut(u64, u64),
) -> io::Result<RunOutcome> {
    std::fs::create_dir_all(dir)?;
    let csv_path = dir.join("run.csv");
    let tmp = dir.join("run.csv.tmp");
    let file = io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&tmp)?);
    let mut rec = CsvRecorder::new(file, scenario.n_theta(), scenario.decimation());
    let outcome = run_with_progress(scenario, &mut rec, progress);
    rec.finish()?;
    std::fs::rename(&tmp, &csv_path)?;
    outcome.summary.write_json(&dir.join("summary.json"))?;
    Ok(outcome)
}
