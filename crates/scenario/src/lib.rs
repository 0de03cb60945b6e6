//! # scenario: the experiment as a file
//!
//! A TOML scenario describes the robot, the true camera and the controller's belief of it,
//! gains, amplifier, task, rates, disturbances, noise, the image pipeline and the verdict's
//! thresholds. [`ScenarioFile`] is the file one-to-one (every field has the spec's default,
//! so an empty file is the reference experiment); [`Scenario::build`] validates every
//! section under its own path — every problem at once ([`ScenarioError::Invalid`]) — and
//! builds its part: the loop's [`sim::LoopSetup`], the law (the one dispatch over arm model
//! × law kind, `LawSpec`), the camera pipeline and the verdict's criteria.
//! Input is bounded before parsing ([`input`]); `--set path=value` overrides are applied to
//! the table before validation ([`overrides`]); the resolved file is written back commented
//! ([`resolved`]).
//!
//! [`run`] runs the closed loop of [`sim`] built from those parts; a scenario also builds
//! the hardware-facing controller ([`Scenario::servo`]) and the tuning crate's view of it
//! ([`Scenario::design`]).
//!
//! ## Example
//!
//! ```
//! let scenario = scenario::Scenario::from_toml("").unwrap(); // the reference task
//! let outcome = scenario::run(&scenario, &mut ());
//! assert!(outcome.is_ok());
//! assert!(outcome.summary.final_abs_error.iter().all(|e| *e < 1.0));
//! ```

mod error;
pub mod excite;
pub mod file_problems;
pub mod input;
mod laws;
pub mod overrides;
mod report;
pub mod resolved;
mod run;
mod runtime;
mod scenario;
pub mod task_path;
mod tuning_design;
mod vision_sections;

pub use error::ScenarioError;
pub use laws::{
    ArmModelKind, ControllerKind, ControllerSection, DynServo, GainsSection, IbvsGains, LawTraits,
    Mode, PdGains, ServoCommand, SignKind,
};
pub use report::{Issue, Report};
pub use run::{run, run_logged, run_with_progress};
pub use runtime::RuntimeSection;
pub use scenario::{
    AmplifierSection, DEFAULT_SCENARIO_TOML, DEFAULT_TARGET_OFFSET, Integrator, LimitsSection,
    MAX_STEPS, MIN_CONTROL_PERIOD, NEAR_SINGULAR_SIN_Q2, NoiseSection, RatesSection, RecordSection,
    RobotSection, Scenario, ScenarioFile, TaskSection,
};
pub use tuning_design::{TuneError, Tuned, margins_json, tune};
pub use vision_sections::{
    CameraSection, ImageSection, ImageSettings, MAX_IMAGE_PIXELS, MIN_TARGET_RADIUS_PX,
    PipelineKind, TargetSection, ThresholdSpec, WeightsSpec,
};
