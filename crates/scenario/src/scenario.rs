//! Scenario files: the raw TOML form ([`ScenarioFile`], one-to-one with the file) and the
//! validated experiment ([`Scenario`]) built from it once, at load.

use crate::error::ScenarioError;
use crate::laws::{
    ArmModelKind, ControllerKind, ControllerSection, DynServo, IbvsGains, LawContext, LawSections,
    LawSpec, Mode, PdGains, ServoBuilder,
};
use crate::report::{Issue, Report};
use crate::runtime::RuntimeSection;
use crate::task_path::{FourierSection, PathKind};
use crate::vision_sections::{
    CameraSection, ImageSection, ImageSettings, PipelineKind, TargetSection, build_image_settings,
};
use amca::Gains;
use camera_model::{Calibration, Camera};
use nalgebra::Vector2;
use robot_model::{PhysicalParams, Theta, ThetaGeneral};
use serde::{Deserialize, Serialize};
use sim::{
    DisturbanceSection, FramePipeline, GeometricPipeline, ImagePipeline, LawInLoop, LoopBuilder,
    LoopSetup, MAX_LATENCY_FRAMES, Scheme, SimError, Simulation, SummaryAccumulator, TruePlant,
    VerdictContext, VerdictCriteria,
};
use std::path::Path;

/// The reference experiment written out in full, with comments (what `amca scenario`
/// prints; `scenarios/paper.toml` is the same file).
pub const DEFAULT_SCENARIO_TOML: &str = include_str!("default.toml");

/// The spec's target offset from y(0), px, used when the file names no target.
pub const DEFAULT_TARGET_OFFSET: [f64; 2] = [-50.0, 80.0];

/// The shortest control period a scenario may ask for, s.
pub const MIN_CONTROL_PERIOD: f64 = 1e-5;

/// The most control steps one run may take (10⁹: 11.6 days at 1 kHz).
pub const MAX_STEPS: f64 = 1e9;

pub use crate::task_path::NEAR_SINGULAR_SIN_Q2;

/// Plant integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Classical fourth-order Runge–Kutta (the default of spec 2.2).
    #[default]
    Rk4,
    /// Explicit Euler (for studies of the discretisation only).
    Euler,
    /// Plant and controller state [q, q̇, σ, θ̂] integrated together by RK4, the law
    /// re-evaluated at every stage from its continuous-time rates (σ̇, θ̂̇) with the camera
    /// frame held: the continuous-time controller of the paper's analysis, sampled only by
    /// the camera. An option for studying the discretisation, never the default.
    CoupledRk4,
}

/// `[robot]`: the true arm, by its physical parameters (the fields of [`PhysicalParams`],
/// written flat in the table) or by its base parameters `theta` in the parameterisation of
/// `controller.model` (with `l1`, `l2` and optionally `g0`, which only a payload uses), plus
/// `payload`.
///
/// Read through a TOML table: `payload` and `theta` are taken out and the rest deserialized
/// as [`PhysicalParams`], which rejects unknown keys (serde cannot `flatten` under
/// `deny_unknown_fields`). `theta` beside a mass, inertia or friction key is an error
/// naming both.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "toml::Table", into = "toml::Table")]
pub struct RobotSection {
    /// The arm without payload (with `theta`, only its l1, l2 and g0 are the arm's).
    pub params: PhysicalParams,
    /// Point mass at the target centroid, kg (true plant only).
    pub payload: f64,
    /// The base parameters θ of the arm without payload, instead of its masses.
    pub theta: Option<Vec<f64>>,
}

/// The `[robot]` keys that `theta` replaces (every physical parameter but l1, l2, g0).
pub const ROBOT_MASS_KEYS: [&str; 12] = [
    "lc1", "lc2", "b1", "b2", "m1", "m2", "i1", "i2", "jm1", "jm2", "d1", "d2",
];

impl TryFrom<toml::Table> for RobotSection {
    type Error = String;

    fn try_from(mut table: toml::Table) -> Result<Self, String> {
        let payload = match table.remove("payload") {
            None => 0.0,
            Some(toml::Value::Float(v)) => v,
            Some(toml::Value::Integer(v)) => v as f64,
            Some(other) => {
                return Err(format!(
                    "robot.payload: expected a number, found {}",
                    other.type_str()
                ));
            }
        };
        let theta = match table.remove("theta") {
            None => None,
            Some(toml::Value::Array(values)) => {
                let mut theta = Vec::with_capacity(values.len().min(64));
                for (i, v) in values.iter().enumerate() {
                    match v {
                        toml::Value::Float(x) => theta.push(*x),
                        toml::Value::Integer(x) => theta.push(*x as f64),
                        other => {
                            return Err(format!(
                                "robot.theta[{i}]: expected a number, found {}",
                                other.type_str()
                            ));
                        }
                    }
                }
                let masses: Vec<&str> = ROBOT_MASS_KEYS
                    .iter()
                    .copied()
                    .filter(|k| table.contains_key(*k))
                    .collect();
                if !masses.is_empty() {
                    return Err(format!(
                        "robot.theta and robot.{} are given together: give the arm by its base parameters θ (with l1, l2) or by its masses and inertias, not both",
                        masses.join(", robot.")
                    ));
                }
                Some(theta)
            }
            Some(other) => {
                return Err(format!(
                    "robot.theta: expected an array of numbers, found {}",
                    other.type_str()
                ));
            }
        };
        let params = PhysicalParams::deserialize(toml::Value::Table(table))
            .map_err(|e| crate::input::section_error("robot", &e, &["payload", "theta"]))?;
        Ok(Self {
            params,
            payload,
            theta,
        })
    }
}

impl From<RobotSection> for toml::Table {
    fn from(r: RobotSection) -> Self {
        let mut table = toml::Table::try_from(r.params).unwrap_or_default();
        if let Some(theta) = r.theta {
            for k in ROBOT_MASS_KEYS {
                table.remove(k);
            }
            table.insert(
                "theta".into(),
                toml::Value::Array(theta.into_iter().map(toml::Value::Float).collect()),
            );
        }
        table.insert("payload".into(), toml::Value::Float(r.payload));
        table
    }
}

/// `[amplifier]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AmplifierSection {
    /// True gains diag K_a, N·m/V.
    pub k_a: [f64; 2],
    /// The controller's belief K̂_a, N·m/V.
    pub k_a_hat: [f64; 2],
    /// Input limit, V.
    pub v_max: f64,
}

impl Default for AmplifierSection {
    fn default() -> Self {
        Self {
            k_a: [4.0, 2.5],
            k_a_hat: [4.0, 2.5],
            v_max: 10.0,
        }
    }
}

/// `[task]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TaskSection {
    /// q(0), rad.
    pub q0: [f64; 2],
    /// q̇(0), rad/s.
    pub qd0: [f64; 2],
    /// θ̂(0); empty means zeros.
    pub theta_hat0: Vec<f64>,
    /// Target as an offset from y(0), px. When neither this nor `target` is given, the
    /// spec's offset (−50, 80) px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target_offset: Option<[f64; 2]>,
    /// Target as an absolute pixel.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<[f64; 2]>,
    /// Duration of the quintic, s (the quintic's only).
    pub t_f: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// The desired path: `quintic` (the paper's, from y(0) to the target over t_f),
    /// `waypoints`, `fourier` or `file`.
    pub path: PathKind,
    /// `path = "waypoints"`: [t, u, v] per point (s, px, px), t > 0 increasing; the path
    /// starts at y(0) at t = 0 and stops at each point.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<[f64; 3]>>,
    /// `path = "fourier"`: its coefficients.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fourier: Option<FourierSection>,
    /// `path = "file"`: a CSV `t,y1,y2` (s, px, px), relative to the scenario file's folder.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

impl Default for TaskSection {
    fn default() -> Self {
        Self {
            q0: [0.5, 1.3],
            qd0: [0.0, 0.0],
            theta_hat0: Vec::new(),
            target_offset: None,
            target: None,
            t_f: 3.0,
            duration: 10.0,
            path: PathKind::Quintic,
            waypoints: None,
            fourier: None,
            file: None,
        }
    }
}

/// `[rates]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RatesSection {
    /// Control period h, s.
    pub control_period: f64,
    /// Camera delay in frames.
    pub latency_frames: u32,
    /// Plant integration substeps per control period.
    pub plant_substeps: u32,
    /// Plant integrator.
    pub integrator: Integrator,
}

impl Default for RatesSection {
    fn default() -> Self {
        Self {
            control_period: 1e-3,
            latency_frames: 0,
            plant_substeps: 4,
            integrator: Integrator::Rk4,
        }
    }
}

/// `[noise]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseSection {
    /// Standard deviation of Gaussian pixel noise, px.
    pub pixel_sigma: f64,
    /// Round each frame to whole pixels.
    pub pixel_quantization: bool,
    /// Encoder quantisation step of q, rad (0 = exact).
    pub encoder_resolution: f64,
}

/// `[record]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordSection {
    /// Keep every n-th control step in the CSV.
    pub decimation: u32,
}

impl Default for RecordSection {
    fn default() -> Self {
        Self { decimation: 1 }
    }
}

/// `[limits]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LimitsSection {
    /// |q̇_i| above this stops the run as a blow-up, rad/s.
    pub max_joint_speed: f64,
}

impl Default for LimitsSection {
    fn default() -> Self {
        Self {
            max_joint_speed: 100.0,
        }
    }
}

/// A scenario file exactly as written (P8: raw input first). Every section and field has
/// the spec's default, so an empty file is the reference experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ScenarioFile {
    pub seed: u64,
    pub controller: ControllerSection,
    pub gains: Gains,
    pub pd_gains: PdGains,
    pub ibvs_gains: IbvsGains,
    pub robot: RobotSection,
    pub camera: CameraSection,
    pub target: TargetSection,
    pub image: ImageSection,
    pub calibration: Calibration,
    pub amplifier: AmplifierSection,
    pub task: TaskSection,
    pub rates: RatesSection,
    pub disturbance: DisturbanceSection,
    pub noise: NoiseSection,
    pub record: RecordSection,
    pub limits: LimitsSection,
    pub verdict: VerdictCriteria,
    pub runtime: RuntimeSection,
}

impl ScenarioFile {
    /// Makes the files the scenario names (`task.file`) absolute, a relative one taken from
    /// `folder` (the scenario file's): the resolved scenario of a run then names them
    /// wherever it is read.
    pub fn resolve_paths(&mut self, folder: &Path) {
        if let Some(f) = &mut self.task.file {
            let p = Path::new(f.as_str());
            let joined = if p.is_absolute() {
                p.to_path_buf()
            } else {
                folder.join(p)
            };
            let abs = std::path::absolute(&joined).unwrap_or(joined);
            *f = abs.to_string_lossy().into_owned();
        }
    }

    /// The default scenario as a TOML table (with the spec's `task.target_offset` written
    /// out, so that it can be indexed by an override).
    pub fn default_table() -> toml::Table {
        let mut table = toml::Table::try_from(ScenarioFile::default()).unwrap_or_default();
        if let Some(task) = table.get_mut("task").and_then(toml::Value::as_table_mut) {
            let offset = DEFAULT_TARGET_OFFSET;
            task.insert(
                "target_offset".into(),
                toml::Value::Array(offset.iter().map(|v| toml::Value::Float(*v)).collect()),
            );
        }
        table
    }

    /// Parses scenario text over the defaults and applies `path=value` overrides (as
    /// `amca run --set`); the values are not validated yet (see [`Scenario::build`]). A
    /// problem of the file as written is reported against it: every unknown key and every
    /// value of the wrong type at once, each at its line (`file_problems`).
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        crate::input::check_text(text)?;
        let user: toml::Table = text.parse().map_err(crate::input::parse_error)?;
        Self::from_user(user, Some(text), overrides)
    }

    /// [`from_toml_with`](Self::from_toml_with) of a table built in code (Python's dict
    /// scenarios): its problems are named by their paths, there being no text to point into.
    pub fn from_table_with(user: toml::Table, overrides: &[String]) -> Result<Self, ScenarioError> {
        Self::from_user(user, None, overrides)
    }

    fn from_user(
        user: toml::Table,
        text: Option<&str>,
        overrides: &[String],
    ) -> Result<Self, ScenarioError> {
        let parse = crate::input::parse_error;
        // The file as written is checked alone only when something failed (the file, once
        // merged over the defaults, deserialises in one pass otherwise).
        let file_error = |user: &toml::Table| {
            let (problems, more) = crate::file_problems::problems::<ScenarioFile>(user);
            if let Some(message) =
                crate::file_problems::render(&problems, more, text).filter(|_| !problems.is_empty())
            {
                return Some(ScenarioError::Parse { message });
            }
            match text {
                Some(t) => toml::from_str::<ScenarioFile>(t).err().map(parse),
                None => ScenarioFile::deserialize(toml::Value::Table(user.clone()))
                    .err()
                    .map(parse),
            }
        };
        let mut table = Self::default_table();
        // A file that names an absolute target drops the default offset.
        if user
            .get("task")
            .and_then(|t| t.as_table())
            .is_some_and(|t| t.contains_key("target"))
            && let Some(task) = table.get_mut("task").and_then(|t| t.as_table_mut())
        {
            task.remove("target_offset");
        }
        // A file that gives the arm by θ drops the default masses (θ and masses given
        // together by the file are an error that names both).
        if user
            .get("robot")
            .and_then(|t| t.as_table())
            .is_some_and(|t| t.contains_key("theta"))
            && let Some(robot) = table.get_mut("robot").and_then(|t| t.as_table_mut())
        {
            for k in ROBOT_MASS_KEYS {
                robot.remove(k);
            }
        }
        let file = user.clone();
        crate::overrides::merge(&mut table, user);
        for o in overrides {
            if let Err(e) = crate::overrides::apply(&mut table, o) {
                return Err(file_error(&file).unwrap_or(e));
            }
        }
        table.clone().try_into().map_err(|e| {
            file_error(&file).unwrap_or_else(|| {
                // The file is fine; an override made the problem: named by path, each
                // problem of the merged table at once.
                let (problems, more) = crate::file_problems::problems::<ScenarioFile>(&table);
                match crate::file_problems::render(&problems, more, None) {
                    Some(message) if !problems.is_empty() => ScenarioError::Parse { message },
                    _ => parse(e),
                }
            })
        })
    }
}

/// The validated experiment: every section checked and built into its part. It keeps no
/// raw file and exposes its parts read-only, so it cannot be made inconsistent.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    seed: u64,
    physical: Option<PhysicalParams>,
    payload: f64,
    /// The loop's part: plant, camera, clocks, start, task, limits, true θ.
    setup: LoopSetup,
    law: LawSpec,
    pixel_sigma: f64,
    pixel_quantization: bool,
    pipeline: PipelineKind,
    image: Option<ImageSettings>,
    y0: Vector2<f64>,
    duration: f64,
    integrator: Integrator,
    decimation: u32,
    verdict: VerdictCriteria,
    runtime: RuntimeSection,
    path_kind: PathKind,
    path_warnings: Vec<String>,
}

impl Scenario {
    /// Reads, parses and validates a scenario file, with `overrides` (`path=value`, as
    /// `amca run --set`) applied before validation.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        Self::load_file(path, overrides).map(|(_, s)| s)
    }

    /// [`load`](Self::load), also returning the resolved file (every default filled in).
    pub fn load_file(
        path: &Path,
        overrides: &[String],
    ) -> Result<(ScenarioFile, Self), ScenarioError> {
        let text = crate::input::read_file(path)?;
        let mut file = ScenarioFile::from_toml_with(&text, overrides)?;
        file.resolve_paths(path.parent().unwrap_or(Path::new("")));
        let sc = Self::build(&file)?;
        Ok((file, sc))
    }

    /// Parses and validates scenario text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, &[])
    }

    /// Parses scenario text, applies `path=value` overrides, validates.
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        Self::build(&ScenarioFile::from_toml_with(text, overrides)?)
    }

    /// Validates every section of `f` — each under its own path — and builds its part;
    /// reports every problem at once.
    pub fn build(f: &ScenarioFile) -> Result<Self, ScenarioError> {
        let mut issues = Vec::new();
        let built = build(f, &mut Report::root(&mut issues));
        match built {
            Some(sc) if issues.is_empty() => Ok(sc),
            _ => {
                if issues.is_empty() {
                    issues.push(Issue {
                        path: String::new(),
                        reason: "the scenario is invalid".into(),
                    });
                }
                Err(ScenarioError::Invalid(issues))
            }
        }
    }

    /// The seed of the scenario's random numbers (pixel noise).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The true arm's physical parameters, payload included; `None` when `[robot]` gives
    /// the arm by its base parameters θ (then [`theta`](Self::theta) and
    /// [`geometry`](Self::geometry) are all there is).
    pub fn physical_params(&self) -> Option<&PhysicalParams> {
        self.physical.as_ref()
    }

    /// The payload at the target centroid, kg (true plant only).
    pub fn payload(&self) -> f64 {
        self.payload
    }

    /// The true plant: θ, K_a and the disturbances.
    pub fn plant(&self) -> &TruePlant {
        &self.setup.plant
    }

    /// The true base parameters θ.
    pub fn theta(&self) -> &Theta {
        self.setup.plant.theta()
    }

    /// The true amplifier gains K_a, N·m/V.
    pub fn k_a(&self) -> Vector2<f64> {
        self.setup.plant.k_a()
    }

    /// The true camera.
    pub fn camera(&self) -> &Camera {
        &self.setup.camera
    }

    /// The true arm's model at one state (`amca model --scenario`, Python's `amca.model`):
    /// spec 7's with eleven θ when its centres of mass lie off the link axes, spec 1.1's
    /// otherwise.
    pub fn model_at(
        &self,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> robot_model::ModelAt {
        match self.setup.plant.arm() {
            sim::TrueArm::General(_) => robot_model::ModelAt::evaluate_general(
                &self.setup.plant.general_theta(),
                &self.setup.geometry,
                q,
                qd,
                v,
                a,
            ),
            sim::TrueArm::TwoLink(_) => robot_model::ModelAt::evaluate_theta(
                self.theta(),
                &self.setup.geometry,
                q,
                qd,
                v,
                a,
            ),
        }
    }

    /// The controller's view of the arm: link lengths only.
    pub fn geometry(&self) -> robot_model::Geometry {
        self.setup.geometry
    }

    /// Which law drives the arm.
    pub fn controller_kind(&self) -> ControllerKind {
        self.law.kind()
    }

    /// Torque or voltage output (spec 2.1).
    pub fn mode(&self) -> Mode {
        self.law.mode()
    }

    /// The law's configuration (gains, camera belief, amplifier belief, options).
    pub fn controller_config(&self) -> &amca::Config {
        self.law.config()
    }

    /// θ̂(0) (length [`n_theta`](Self::n_theta)).
    pub fn theta_hat0(&self) -> &[f64] {
        self.law.theta_hat0()
    }

    /// What each parameter of θ̂ (and of the true θ in the law's parameterisation) is:
    /// name, unit, meaning, from the arm model (`robot_model::ArmModel::PARAMETERS`).
    pub fn parameters(&self) -> &'static [robot_model::Parameter] {
        self.law.parameters()
    }

    /// summary.json's `parameters`: what each θ̂ entry is, in order — its run.csv column
    /// (`theta1` …), name, unit and meaning ([`Scenario::parameters`]). Every summary writer
    /// (`amca run`, `amca drive`, Python's `Run.summary`) adds it.
    pub fn parameters_json(&self) -> serde_json::Value {
        serde_json::Value::Array(
            self.parameters()
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    serde_json::json!({
                        "column": format!("theta{}", i + 1),
                        "name": p.name,
                        "unit": p.unit,
                        "what": p.what,
                    })
                })
                .collect(),
        )
    }

    /// A run's summary as summary.json holds it: [`sim::Summary`] and `parameters`.
    pub fn summary_json(&self, summary: &sim::Summary) -> serde_json::Value {
        let mut v = serde_json::to_value(summary).unwrap_or(serde_json::Value::Null);
        if let Some(o) = v.as_object_mut() {
            o.insert("parameters".into(), self.parameters_json());
        }
        v
    }

    /// Number of parameters the law estimates (8 torque, 11 voltage, …).
    pub fn n_theta(&self) -> usize {
        self.law.n_theta()
    }

    /// The true parameters in the law's parameterisation (θ, or θ_v with the true K_a).
    pub fn true_parameters(&self) -> Vec<f64> {
        self.setup.true_theta.clone()
    }

    /// The amplifier limit V_max, V.
    pub fn v_max(&self) -> f64 {
        self.law.config().v_max
    }

    /// The control period h, s.
    pub fn period(&self) -> f64 {
        self.setup.period
    }

    /// Plant substeps per control period.
    pub fn substeps(&self) -> u32 {
        self.setup.substeps
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Camera frames per second.
    pub fn frame_rate(&self) -> f64 {
        self.setup.frame_rate
    }

    /// Camera latency, frames.
    pub fn latency_frames(&self) -> u32 {
        self.setup.latency_frames
    }

    /// Encoder quantisation step, rad (0 = exact).
    pub fn encoder_resolution(&self) -> f64 {
        self.setup.encoder_resolution
    }

    /// q(0), rad.
    pub fn q0(&self) -> Vector2<f64> {
        self.setup.q0
    }

    /// q̇(0), rad/s.
    pub fn qd0(&self) -> Vector2<f64> {
        self.setup.qd0
    }

    /// y(0) of the true camera, px.
    pub fn y0(&self) -> Vector2<f64> {
        self.y0
    }

    /// The target pixel y_f: where the path ends (the quintic's target; the last point of
    /// waypoints or a file; a Fourier path's y_d at the run's end).
    pub fn target(&self) -> Vector2<f64> {
        self.setup.target
    }

    /// When the path ends, s: the quintic's t_f, the last point's time, or one period of a
    /// Fourier path.
    pub fn t_f(&self) -> f64 {
        self.setup.t_f
    }

    /// Which path the task follows (`[task] path`).
    pub fn path_kind(&self) -> PathKind {
        self.path_kind
    }

    /// The path the task asks for, before it is anchored at y(0).
    pub fn path_spec(&self) -> &trajectory::PathSpec<2> {
        &self.setup.path
    }

    /// Whether the task tracks a path (any but the quintic): the verdict then judges the
    /// tracking error ‖y_true − y_d‖ (`sim::VerdictContext::tracking`).
    pub fn tracking(&self) -> bool {
        self.path_kind != PathKind::Quintic
    }

    /// What following the path may cost that does not stop the run: each peak feedforward
    /// voltage above V_max, with its time (`amca check` prints them).
    pub fn path_warnings(&self) -> &[String] {
        &self.path_warnings
    }

    /// Simulated time, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Number of control steps simulated (duration / h, rounded).
    pub fn steps(&self) -> u64 {
        self.setup.steps
    }

    /// Keep every n-th step in run.csv.
    pub fn decimation(&self) -> u32 {
        self.decimation
    }

    /// |q̇_i| beyond which a run is stopped as a blow-up, rad/s.
    pub fn max_joint_speed(&self) -> f64 {
        self.setup.max_joint_speed
    }

    /// The runner's safety limits, watchdogs and real-time setup (`[runtime]`; used when
    /// the scenario drives a robot, `amca drive`, not by a simulation).
    pub fn runtime(&self) -> &RuntimeSection {
        &self.runtime
    }

    /// The thresholds of the task verdict (`[verdict]`).
    pub fn verdict_criteria(&self) -> &VerdictCriteria {
        &self.verdict
    }

    /// What the verdict needs to know about a run of this scenario besides its records.
    pub fn verdict_context(&self) -> VerdictContext {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let target = self.target();
        VerdictContext {
            target: [target[0], target[1]],
            t_f: self.t_f(),
            duration: self.duration(),
            period: self.period(),
            v_max: self.v_max(),
            theta_norm: norm(&self.true_parameters()),
            theta_hat0_norm: norm(self.theta_hat0()),
            measured_position: false,
            tracking: self.tracking(),
        }
    }

    /// The scenario's controller for use outside the simulator (a real robot, Python, the
    /// real-time runner): its law, state and desired path to the target.
    pub fn servo(&self) -> Result<Box<dyn DynServo>, amca::Error> {
        self.law.dispatch(ServoBuilder {
            task: amca::Task::following(self.setup.path.clone()),
        })
    }

    /// The law inside the closed loop for this scenario's integrator.
    pub fn law_in_loop(&self) -> Result<Box<dyn LawInLoop>, SimError> {
        let coupled = self.integrator == Integrator::CoupledRk4;
        self.law
            .dispatch(LoopBuilder { coupled })?
            .ok_or(SimError::Unsupported {
                what: "the coupled-rk4 integrator needs a law with a continuous state; this law has none (use rk4)",
            })
    }

    /// The plant's scheme under a held command.
    pub fn scheme(&self) -> Scheme {
        self.setup.scheme
    }

    /// The closed loop's part of the scenario: plant, camera, clocks, start, task, limits.
    pub fn loop_setup(&self) -> &LoopSetup {
        &self.setup
    }

    /// The closed loop of this scenario at t = 0: its setup, its law, its camera pipeline.
    pub fn simulation(&self) -> Result<Simulation<'_>, SimError> {
        self.simulation_with(self.frame_pipeline()?)
    }

    /// [`simulation`](Self::simulation) whose frames are measured by `pipeline` (on the
    /// scenario's camera clock: its rate and latency) instead of the scenario's own: a seam
    /// for other cameras, and for observing the frames (`amca render` wraps the scenario's).
    pub fn simulation_with(
        &self,
        pipeline: Box<dyn FramePipeline>,
    ) -> Result<Simulation<'_>, SimError> {
        Ok(Simulation::new(&self.setup, self.law_in_loop()?, pipeline))
    }

    /// The accumulator of a run's summary and verdict for this scenario (its target, t_f,
    /// `[verdict]` and [`verdict_context`](Self::verdict_context)).
    pub fn summary_accumulator(&self) -> SummaryAccumulator {
        let target = self.target();
        SummaryAccumulator::new(self.t_f(), [target[0], target[1]])
            .tracking(self.tracking())
            .with_verdict(self.verdict, self.verdict_context())
    }

    /// Which camera pipeline measures the frames (`camera.pipeline`).
    pub fn pipeline_kind(&self) -> PipelineKind {
        self.pipeline
    }

    /// The renderer's and tracker's settings from `[target]` and `[image]` (the seed is the
    /// scenario's, ρ = α_λ r_t of the true camera); `None` when those sections are invalid
    /// for this camera (only possible with the geometric pipeline, which does not use them).
    pub fn image_settings(&self) -> Option<&ImageSettings> {
        self.image.as_ref()
    }

    /// A fresh camera pipeline of this scenario (the first frame is frame 0): the geometric
    /// one, or the image pipeline of `[target]` and `[image]` (its frame buffers are
    /// allocated here, once).
    pub fn frame_pipeline(&self) -> Result<Box<dyn FramePipeline>, SimError> {
        Ok(match (self.pipeline, &self.image) {
            (PipelineKind::Image, Some(settings)) => Box::new(
                ImagePipeline::new(settings.render, settings.track).map_err(|_| {
                    SimError::Unsupported {
                        what: "the image pipeline's settings (validated at load)",
                    }
                })?,
            ),
            (PipelineKind::Image, None) => {
                return Err(SimError::Unsupported {
                    what: "the image pipeline without valid [target] and [image] settings",
                });
            }
            (PipelineKind::Geometric, _) => Box::new(GeometricPipeline::new(
                self.pixel_sigma,
                self.pixel_quantization,
                self.seed,
            )),
        })
    }

    /// The first control step at t = 0, as a run would take it: whatever fails at t = 0
    /// fails here (`amca check` calls it).
    pub fn dry_run(&self) -> Result<(), SimError> {
        let mut sim = self.simulation()?;
        sim.step().map(|_| ())
    }
}

impl TryFrom<ScenarioFile> for Scenario {
    type Error = ScenarioError;

    /// [`Scenario::build`].
    fn try_from(file: ScenarioFile) -> Result<Self, ScenarioError> {
        Scenario::build(&file)
    }
}

/// Upper bound on pixel noise, as a fraction of the sensor's smaller side.
const MAX_PIXEL_SIGMA_FRACTION: f64 = 0.05;

/// `robot.theta`: as many values as `controller.model`'s torque form has base parameters
/// (two-link: θ1 … θ8, two-link-general: θ1 … θ11), finite, and of a physical arm
/// ([`robot_model::consistency`], [`robot_model::general_consistency`]); each problem
/// reported. The θ ∈ R¹¹ of spec 7 when valid (θ9 … θ11 = 0 for two-link).
fn check_robot_theta(
    theta: &[f64],
    model: ArmModelKind,
    rr: &mut Report<'_>,
) -> Option<ThetaGeneral> {
    let n = match model {
        ArmModelKind::TwoLink => robot_model::N_THETA,
        ArmModelKind::TwoLinkGeneral => robot_model::N_THETA_GENERAL,
        ArmModelKind::TwoLinkCoulomb => {
            rr.bad(
                "theta",
                "is read for controller.model = \"two-link\" or \"two-link-general\"; for \"two-link-coulomb\" give the arm by its masses (its true arm has no Coulomb friction to give)",
            );
            return None;
        }
    };
    if theta.len() != n {
        rr.bad(
            "theta",
            format_args!(
                "has {} values; the {} model has {n} base parameters θ1…θ{n} (`amca check` lists them)",
                theta.len(),
                crate::laws::model_name(model),
            ),
        );
        return None;
    }
    let mut general = ThetaGeneral::zeros();
    general.rows_mut(0, n).copy_from_slice(theta);
    let why = robot_model::general_consistency(&general);
    for w in &why {
        rr.bad("theta", format_args!("no physical arm has this θ: {w}"));
    }
    why.is_empty().then_some(general)
}

/// Validates and builds; `None` when a part could not be built.
fn build(f: &ScenarioFile, r: &mut Report) -> Option<Scenario> {
    // [robot]
    let base = f.robot.params;
    let payload = f.robot.payload.max(0.0);
    let (robot_ok, nominal_theta, true_arm) = {
        let mut rr = r.section("robot");
        let n = base.check(rr.forward());
        let payload_ok = rr.non_negative("payload", f.robot.payload);
        match &f.robot.theta {
            None => (
                payload_ok && n == 0,
                base.general_parameters(),
                sim::TrueArm::of(&base.with_payload(payload)),
            ),
            Some(theta) => {
                let given = check_robot_theta(theta, f.controller.model, &mut rr);
                let ok = given.is_some();
                let nominal = given.unwrap_or_else(|| base.general_parameters());
                let mut with = nominal;
                with.fixed_rows_mut::<8>(0)
                    .copy_from(&robot_model::theta_with_payload(
                        &nominal.fixed_rows::<8>(0).into_owned(),
                        base.l1,
                        base.l2,
                        payload,
                        base.g0,
                    ));
                (
                    ok && payload_ok && n == 0,
                    nominal,
                    sim::TrueArm::from_theta(&with),
                )
            }
        }
    };
    let physical = base.with_payload(payload);
    let physical_given = f.robot.theta.is_none().then_some(physical);

    // [camera], [calibration]: the true camera and the controller's belief of it.
    let camera_ok = f.camera.check(r.section("camera").forward()) == 0;
    let cal = &f.calibration;
    let cal_ok = {
        let mut rc = r.section("calibration");
        let ok_a = if !(cal.alpha_lambda_error.is_finite() && cal.alpha_lambda_error > -1.0) {
            rc.bad(
                "alpha_lambda_error",
                format_args!(
                    "{}: must be finite and above −1 (a positive α_λ)",
                    cal.alpha_lambda_error
                ),
            );
            false
        } else {
            true
        };
        rc.finite("phi_error", cal.phi_error) && ok_a
    };
    let camera = if camera_ok {
        match f.camera.validate() {
            Ok(c) => Some(c),
            Err(e) => {
                r.section("camera").bad("", e);
                None
            }
        }
    } else {
        None
    };
    let belief = f.camera.believed(cal);
    if let (Some(cam), true) = (&camera, cal_ok) {
        if !(belief.alpha_lambda.is_finite() && belief.alpha_lambda > 0.0) {
            r.section("calibration").bad(
                "alpha_lambda_error",
                format_args!(
                    "{}: the believed α_λ = α λ / (λ + Z) (1 + alpha_lambda_error) = {} px/m is not finite",
                    cal.alpha_lambda_error, belief.alpha_lambda
                ),
            );
        }
        if !cam.scaling.alpha_lambda.is_finite() {
            r.section("camera").bad(
                "alpha",
                format_args!(
                    "α_λ = α λ / (λ + Z) = {} px/m from camera.alpha, camera.lambda and camera.z is not finite",
                    cam.scaling.alpha_lambda
                ),
            );
        }
        if !belief.phi.is_finite() {
            r.section("calibration")
                .bad("phi_error", "the believed φ = φ + phi_error is not finite");
        }
    }

    // [rates]
    let rt = &f.rates;
    let h = rt.control_period;
    {
        let mut rr = r.section("rates");
        if !(h.is_finite() && h >= MIN_CONTROL_PERIOD) {
            rr.bad(
                "control_period",
                format_args!("{h}: must be at least {MIN_CONTROL_PERIOD} s (100 kHz)"),
            );
        }
        if rt.plant_substeps == 0 || rt.plant_substeps > 1000 {
            rr.bad(
                "plant_substeps",
                format_args!("{}: must be between 1 and 1000", rt.plant_substeps),
            );
        }
        if rt.latency_frames > MAX_LATENCY_FRAMES {
            rr.bad(
                "latency_frames",
                format_args!(
                    "{}: at most {} frames",
                    rt.latency_frames, MAX_LATENCY_FRAMES
                ),
            );
        }
    }
    let h_ok = h.is_finite() && h >= MIN_CONTROL_PERIOD;
    let t = &f.task;
    if h_ok {
        if t.duration.is_finite() && t.duration / h > MAX_STEPS {
            r.section("task").bad(
                "duration",
                format_args!(
                    "{} s at h = {h} s is more than {MAX_STEPS} control steps",
                    t.duration
                ),
            );
        }
        if f.camera.frame_rate.is_finite() && f.camera.frame_rate > 1.0 / h * (1.0 + 1e-9) {
            r.section("camera").bad(
                "frame_rate",
                format_args!(
                    "{} Hz is above the control rate {} Hz: frames would be lost",
                    f.camera.frame_rate,
                    1.0 / h
                ),
            );
        }
    }

    // [amplifier]
    let amp = &f.amplifier;
    {
        let mut ra = r.section("amplifier");
        ra.positive_each("k_a", &amp.k_a);
        ra.positive_each("k_a_hat", &amp.k_a_hat);
        if amp.v_max.is_nan() || amp.v_max <= 0.0 {
            ra.bad(
                "v_max",
                format_args!("{}: must be positive (or +inf for no limit)", amp.v_max),
            );
        }
    }

    // [controller], its gains, θ̂(0).
    let law = LawSpec::build(
        LawSections {
            controller: &f.controller,
            gains: &f.gains,
            pd_gains: &f.pd_gains,
            ibvs_gains: &f.ibvs_gains,
            theta_hat0: &f.task.theta_hat0,
        },
        &LawContext {
            nominal_theta,
            geometry: base.geometry(),
            camera: belief,
            k_a_hat: amp.k_a_hat,
            v_max: amp.v_max,
            period: h,
        },
        r,
    );

    // [task]
    let q0 = Vector2::from(t.q0);
    let qd0 = Vector2::from(t.qd0);
    {
        let mut rt = r.section("task");
        let q_ok = rt.finite_each("q0", &t.q0);
        rt.finite_each("qd0", &t.qd0);
        if q_ok && t.q0[1].sin().abs() < NEAR_SINGULAR_SIN_Q2 {
            rt.bad(
                "q0[1]",
                format_args!(
                    "{}: the elbow is at or near a singularity (|sin q2| < {NEAR_SINGULAR_SIN_Q2})",
                    t.q0[1]
                ),
            );
        }
        let limit = f.limits.max_joint_speed;
        for (i, v) in t.qd0.iter().enumerate() {
            if v.is_finite() && limit.is_finite() && v.abs() > limit {
                rt.bad_at(
                    "qd0",
                    i,
                    format_args!(
                        "{v} rad/s is beyond limits.max_joint_speed = {limit} rad/s: the run would stop at once"
                    ),
                );
            }
        }
        if !(t.t_f.is_finite() && t.t_f > 0.0) {
            rt.bad("t_f", format_args!("{}: must be positive", t.t_f));
        } else if h_ok && t.t_f < h {
            rt.bad(
                "t_f",
                format_args!(
                    "{} s is shorter than one control period ({h} s): the path cannot be followed",
                    t.t_f
                ),
            );
        }
        if !(t.duration.is_finite() && t.duration > 0.0) {
            rt.bad("duration", format_args!("{}: must be positive", t.duration));
        } else if h_ok && (t.duration / h).round() < 1.0 {
            rt.bad(
                "duration",
                format_args!(
                    "{} s is less than one control period ({h} s): no step would run",
                    t.duration
                ),
            );
        }
        if t.target.is_some() && t.target_offset.is_some() {
            rt.bad(
                "target",
                "give either target (absolute) or target_offset (from y(0)), not both",
            );
        }
    }

    // [disturbance], [noise], [record], [limits]
    {
        let d = &f.disturbance;
        let mut rd = r.section("disturbance");
        rd.finite_each("constant", &d.constant);
        rd.finite_each("sine_amplitude", &d.sine_amplitude);
        rd.non_negative("sine_frequency", d.sine_frequency);
        rd.non_negative_each("coulomb", &d.coulomb);
    }
    {
        let n = &f.noise;
        let mut rn = r.section("noise");
        if rn.non_negative("pixel_sigma", n.pixel_sigma) {
            let side = f64::from(f.camera.resolution[0].min(f.camera.resolution[1]));
            let max = MAX_PIXEL_SIGMA_FRACTION * side;
            if n.pixel_sigma > max {
                rn.bad(
                    "pixel_sigma",
                    format_args!(
                        "{} px is more than {MAX_PIXEL_SIGMA_FRACTION} of the sensor's {side} px: frames would land anywhere on it (at most {max} px)",
                        n.pixel_sigma
                    ),
                );
            }
        }
        let e = n.encoder_resolution;
        if rn.non_negative("encoder_resolution", e) && e != 0.0 && !(1e-9..=0.1).contains(&e) {
            rn.bad(
                "encoder_resolution",
                format_args!("{e} rad: must be 0 (exact) or between 1e-9 and 0.1 rad"),
            );
        }
    }
    if f.record.decimation == 0 {
        r.section("record").bad("decimation", "must be at least 1");
    }

    // camera.pipeline, [target], [image]: checked whenever the pipeline is the image one;
    // with the geometric pipeline they are still built when valid (for `amca render`).
    let alpha_lambda = camera.as_ref().map(|c| c.scaling.alpha_lambda);
    let image_camera = alpha_lambda
        .filter(|a| a.is_finite())
        .map(|a| (&f.camera.params, a));
    let pipeline = f.camera.pipeline;
    let image = if pipeline == PipelineKind::Image {
        let image = build_image_settings(&f.target, &f.image, image_camera, f.seed, r);
        let mut rn = r.section("noise");
        if f.noise.pixel_sigma != 0.0 {
            rn.bad(
                "pixel_sigma",
                "applies to the geometric pipeline: with camera.pipeline = \"image\" the sensor's noise is image.read_noise and image.gain",
            );
        }
        if f.noise.pixel_quantization {
            rn.bad(
                "pixel_quantization",
                "applies to the geometric pipeline: with camera.pipeline = \"image\" the tracker's centroid is sub-pixel",
            );
        }
        if image.is_none() && r.count() == 0 {
            r.section("camera").bad(
                "pipeline",
                "the image pipeline needs a valid camera, [target] and [image]",
            );
        }
        image
    } else {
        let mut scratch = Vec::new();
        build_image_settings(
            &f.target,
            &f.image,
            image_camera,
            f.seed,
            &mut Report::root(&mut scratch),
        )
    };
    r.section("limits")
        .positive("max_joint_speed", f.limits.max_joint_speed);
    validate_verdict(&f.verdict, &mut r.section("verdict"));
    f.runtime.validate(&mut r.section("runtime"));

    // The task's geometry: needs a valid camera and arm.
    let mut y0 = Vector2::zeros();
    let mut target = Vector2::zeros();
    let geometry_ok = robot_ok
        || [physical.l1, physical.l2]
            .iter()
            .all(|l| l.is_finite() && *l > 0.0);
    if let (Some(cam), true) = (&camera, geometry_ok && q0.iter().all(|v| v.is_finite())) {
        let geo = physical.geometry();
        y0 = cam.project(&geo.forward_kinematics(&q0));
        let mut rt = r.section("task");
        if !cam.contains(&y0) {
            rt.bad(
                "q0",
                format_args!(
                    "y(0) = ({:.1}, {:.1}) px is outside the {}×{} px sensor (α_λ = α λ / (λ + Z) = {:.6} px/m from camera.alpha, camera.lambda, camera.z; the optical axis at camera.optical_center)",
                    y0[0],
                    y0[1],
                    f.camera.resolution[0],
                    f.camera.resolution[1],
                    cam.scaling.alpha_lambda
                ),
            );
        }
        let quintic = t.path == PathKind::Quintic;
        let (key, yf) = match (t.target, t.target_offset) {
            (Some(abs), _) => ("target", Vector2::from(abs)),
            (None, Some(off)) => ("target_offset", y0 + Vector2::from(off)),
            (None, None) => ("target_offset", y0 + Vector2::from(DEFAULT_TARGET_OFFSET)),
        };
        target = yf;
        if !quintic {
            // Another path: the quintic's target (and t_f) are not used.
        } else if !yf.iter().all(|v| v.is_finite()) {
            rt.bad(key, "must be finite");
        } else {
            if !cam.contains(&yf) {
                rt.bad(
                    key,
                    format_args!(
                        "the target ({:.1}, {:.1}) px is outside the sensor",
                        yf[0], yf[1]
                    ),
                );
            }
            // Reachable with the elbow away from singularity: the distance from the
            // shoulder must leave |sin q2| ≥ NEAR_SINGULAR_SIN_Q2.
            let x = cam.unproject(&yf);
            let dist = x.norm();
            let (l1, l2) = (physical.l1, physical.l2);
            let cos_q2 = (dist * dist - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
            let reachable =
                cos_q2.abs() <= (1.0 - NEAR_SINGULAR_SIN_Q2 * NEAR_SINGULAR_SIN_Q2).sqrt();
            if !reachable {
                rt.bad(
                    key,
                    format_args!(
                        "the target ({:.1}, {:.1}) px is {dist:.3} m from the shoulder: outside the arm's reach ({:.3}–{:.3} m) or at its singular edge",
                        yf[0],
                        yf[1],
                        (l1 - l2).abs(),
                        l1 + l2
                    ),
                );
            }
        }
    }

    // [task] path: the path asked for, then what following it takes.
    let spec = {
        let inside = camera
            .as_ref()
            .map(|c| move |y: &Vector2<f64>| c.contains(y));
        crate::task_path::build_spec(
            &crate::task_path::PathFields {
                kind: t.path,
                waypoints: t.waypoints.as_deref(),
                fourier: t.fourier.as_ref(),
                file: t.file.as_deref(),
            },
            (target, t.t_f),
            inside.as_ref().map(|f| f as &dyn Fn(&Vector2<f64>) -> bool),
            &mut r.section("task"),
        )
    };
    let camera = camera?;
    let law = law?;
    let spec = spec?;
    let started = spec.start(&y0).ok()?;
    let (target, t_f) = crate::task_path::path_end(&started, t.duration);
    let mut path_warnings = Vec::new();
    if geometry_ok && t.duration.is_finite() && t.duration > 0.0 {
        let (errors, warnings) = crate::task_path::check_path(
            &started,
            &crate::task_path::Feasibility {
                camera: &camera,
                geometry: physical.geometry(),
                theta: true_arm.general_theta(),
                k_a: amp.k_a,
                v_max: amp.v_max,
                max_joint_speed: f.limits.max_joint_speed,
                q0,
                duration: t.duration,
                near_singular: NEAR_SINGULAR_SIN_Q2,
            },
        );
        let mut rt = r.section("task");
        for e in errors {
            rt.bad("path", e);
        }
        path_warnings = warnings;
    }
    let plant = TruePlant::new(true_arm, Vector2::from(amp.k_a), f.disturbance);
    let sc = Scenario {
        seed: f.seed,
        physical: physical_given,
        payload: f.robot.payload,
        setup: LoopSetup {
            true_theta: law.true_parameters(&plant),
            plant,
            geometry: physical.geometry(),
            camera,
            period: h,
            steps: (t.duration / h).round() as u64,
            substeps: rt.plant_substeps,
            scheme: match rt.integrator {
                Integrator::Euler => Scheme::Euler,
                Integrator::Rk4 | Integrator::CoupledRk4 => Scheme::Rk4,
            },
            frame_rate: f.camera.frame_rate,
            latency_frames: rt.latency_frames,
            encoder_resolution: f.noise.encoder_resolution,
            q0,
            qd0,
            path: spec,
            target,
            t_f,
            max_joint_speed: f.limits.max_joint_speed,
        },
        path_kind: t.path,
        path_warnings,
        law,
        pixel_sigma: f.noise.pixel_sigma,
        pixel_quantization: f.noise.pixel_quantization,
        pipeline,
        image,
        y0,
        duration: t.duration,
        integrator: rt.integrator,
        decimation: f.record.decimation,
        verdict: f.verdict,
        runtime: f.runtime.clone(),
    };
    // Validate by construction: the law must build, and build for this integrator.
    if let Err(e) = sc.law_in_loop() {
        let key = match e {
            SimError::Unsupported { .. } => "rates.integrator",
            _ => "controller",
        };
        r.bad(key, e);
        return None;
    }
    Some(sc)
}

/// Checks every threshold of `[verdict]` under `r` (the scenario's `verdict` section).
fn validate_verdict(v: &VerdictCriteria, r: &mut Report<'_>) {
    r.positive("tolerance", v.tolerance);
    r.non_negative("hold", v.hold);
    r.non_negative("max_overshoot", v.max_overshoot);
    for (key, v) in [
        ("max_saturated_fraction", v.max_saturated_fraction),
        ("chatter_deadband", v.chatter_deadband),
        ("max_chatter_fraction", v.max_chatter_fraction),
    ] {
        if r.non_negative(key, v) && v > 1.0 {
            r.bad(key, format_args!("{v} is a fraction: at most 1"));
        }
    }
    if r.positive("drift_ratio", v.drift_ratio) && v.drift_ratio < 1.0 {
        r.bad(
            "drift_ratio",
            format_args!(
                "{}: below 1 the initial estimate itself would count as drift",
                v.drift_ratio
            ),
        );
    }
}
