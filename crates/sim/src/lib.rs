//! # sim: the closed loop
//!
//! The loop of spec 2.2 and nothing else: the true plant integrated by RK4, the camera on
//! its own clock, the law in the loop, the record of each step, the summary and verdict
//! accumulators. No files, no TOML: a scenario (crate `scenario`) builds a [`LoopSetup`],
//! a law in the loop ([`LawInLoop`], through [`WithLaw`]) and a camera pipeline
//! ([`FramePipeline`]), and a [`Simulation`] runs them in the canonical order:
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
//! deterministic for its setup and seed: [`run_loop`] feeds every [`StepRecord`] to a
//! [`Recorder`] ([`Series`] in memory, [`CsvRecorder`] to a `run.csv` writer) and to a
//! [`SummaryAccumulator`], and returns the [`Summary`] of the figures of merit, also when
//! it stops early on a divergence ([`SimError`] names the time and cause).
//!
//! ## Example
//!
//! The loop from its parts (a scenario builds the same from a file: `scenario::run`):
//!
//! ```
//! use nalgebra::{SVector, Vector2};
//! use robot_model::{PhysicalParams, TwoLinkArm, TwoLinkPlant};
//! use sim::WithLaw;
//!
//! let arm = PhysicalParams::default();
//! let camera = camera_model::CameraParams::default().validate().unwrap();
//! let q0 = Vector2::new(0.5, 1.3);
//! let y0 = camera.project(&arm.geometry().forward_kinematics(&q0));
//! let setup = sim::LoopSetup {
//!     plant: sim::TruePlant::new(
//!         TwoLinkPlant { theta: arm.base_parameters() },
//!         Vector2::new(4.0, 2.5),
//!         sim::DisturbanceSection::default(),
//!     ),
//!     geometry: arm.geometry(),
//!     camera,
//!     period: 1e-3,
//!     steps: 5000,
//!     substeps: 4,
//!     scheme: sim::Scheme::Rk4,
//!     frame_rate: 33.0,
//!     latency_frames: 0,
//!     encoder_resolution: 0.0,
//!     q0,
//!     qd0: Vector2::zeros(),
//!     path: trajectory::PathSpec::Quintic { target: y0 + Vector2::new(-50.0, 80.0), t_f: 3.0 },
//!     target: y0 + Vector2::new(-50.0, 80.0),
//!     t_f: 3.0,
//!     max_joint_speed: 100.0,
//!     true_theta: arm.base_parameters().as_slice().to_vec(),
//! };
//! // The paper's law on the two-link arm, θ̂(0) = 0, in the discrete loop.
//! let law = amca::Amca::new(TwoLinkArm::new(arm.geometry()), amca::Config::default(), SVector::<f64, 8>::zeros()).unwrap();
//! let law = sim::LoopBuilder { coupled: false }.with(law).unwrap();
//! let camera = Box::new(sim::GeometricPipeline::new(0.0, false, 1));
//! let acc = sim::SummaryAccumulator::new(setup.t_f, [setup.target[0], setup.target[1]]);
//! let start = Ok(sim::Simulation::new(&setup, law, camera));
//! let outcome = sim::run_loop(start, &setup, acc, &mut (), |_, _| {});
//! assert!(outcome.is_ok());
//! assert!(outcome.summary.final_abs_error.iter().all(|e| *e < 1.0));
//! ```

mod camera;
mod error;
mod image_pipeline;
mod law_loop;
mod plant;
mod random;
mod record;
pub mod shortest;
mod simulator;
mod summary;
pub mod verdict;

pub use camera::{
    FrameLog, FramePipeline, FrameRecord, GeometricPipeline, MAX_LATENCY_FRAMES, TrueImage,
};
pub use error::{FailureCause, SimError};
pub use image_pipeline::ImagePipeline;
pub use law_loop::{
    Command, Coupled, Discrete, LawInLoop, LoopBuilder, LoopLaw, OutputKind, Truth, WithLaw,
};
pub use plant::{DisturbanceSection, JointState, Scheme, TrueArm, TruePlant, rk4};
pub use random::stream;
pub use record::{
    CsvRecorder, INLINE_THETA, RUN_COLUMNS, Recorder, RunColumn, Series, Span, StepRecord,
    ThetaHat, csv_header, csv_row_from_schema, run_columns, run_columns_help, run_columns_markdown,
};
pub use simulator::{LoopSetup, RunError, RunOutcome, Simulation, run_loop};
pub use summary::{CLAIM_FINAL_ERROR_PX, RunStatus, Summary, SummaryAccumulator};
pub use verdict::{Check, Criterion, Verdict, VerdictAccumulator, VerdictContext, VerdictCriteria};
