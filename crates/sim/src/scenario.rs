//! Scenario files: the raw TOML form ([`ScenarioFile`], one-to-one with the file) and the
//! validated experiment ([`Scenario`]) built from it once, at load.

use crate::ScenarioError;
use amca::{Gains, OutputMode, SignFunction, VelocitySource};
use camera_model::{Calibration, Camera, CameraParams};
use nalgebra::Vector2;
use robot_model::{N_THETA, N_THETA_VOLTAGE, PhysicalParams, Theta};
use serde::{Deserialize, Serialize};
use std::fmt;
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

fn t_duration_steps(duration: f64, h: f64) -> f64 {
    if duration.is_finite() {
        duration / h
    } else {
        0.0
    }
}

/// Margin on |sin q2| under which q(0) or the target counts as near-singular (≈ 2.9°).
pub const NEAR_SINGULAR_SIN_Q2: f64 = 0.05;

/// Which controller drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The AMCA law of the paper.
    #[default]
    Amca,
    /// AMCA without the second-order sliding terms (K_γ = 0, s_d = 0): Slotine–Li style
    /// adaptive control in image coordinates.
    SlotineLi,
    /// The same law with adaptation off and θ̂ fixed at θ (1 + `theta_error`), θ of the
    /// nominal arm (without payload).
    Fixed,
    /// Image-based transpose-Jacobian PD with gravity compensation,
    /// τ = −Jᵀ R_φ K_p Δy − K_v q̇ + ĝ(q), with ĝ from the nominal θ (1 + `theta_error`).
    PdGravity,
}

/// Torque or voltage output (spec 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The law computes τ; V = K̂_a⁻¹ τ.
    #[default]
    Torque,
    /// The law computes volts with the 11-parameter row-decoupled regressor.
    Voltage,
}

/// sign(s1) or tanh(s1/ε).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SignKind {
    /// The paper's discontinuous sign.
    #[default]
    Discontinuous,
    /// tanh(s1/ε), ε = `sign_epsilon`.
    Tanh,
}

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

/// `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ControllerSection {
    pub kind: ControllerKind,
    pub mode: Mode,
    pub velocity: VelocitySource,
    pub sign: SignKind,
    pub sign_epsilon: f64,
    pub feature_prediction: bool,
    pub theta_error: f64,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Amca,
            mode: Mode::Torque,
            velocity: VelocitySource::Encoders,
            sign: SignKind::Discontinuous,
            sign_epsilon: 1.0,
            feature_prediction: false,
            theta_error: 0.0,
        }
    }
}

/// `[pd_gains]`: gains of the transpose-Jacobian PD baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdGains {
    /// diag K_p, N/px.
    pub k_p: [f64; 2],
    /// diag K_v, N·m·s/rad.
    pub k_v: [f64; 2],
}

impl Default for PdGains {
    fn default() -> Self {
        Self {
            k_p: [1.0, 1.0],
            k_v: [10.0, 6.0],
        }
    }
}

/// `[robot]`: the true plant's physical parameters (the fields of [`PhysicalParams`],
/// written flat in the table) plus `payload`.
///
/// Read through a TOML table: `payload` is taken out and the rest deserialized as
/// [`PhysicalParams`], which rejects unknown keys (serde cannot `flatten` under
/// `deny_unknown_fields`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(try_from = "toml::Table", into = "toml::Table")]
pub struct RobotSection {
    /// The arm without payload.
    pub params: PhysicalParams,
    /// Point mass at the target centroid, kg (true plant only).
    pub payload: f64,
}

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
        let params = PhysicalParams::deserialize(toml::Value::Table(table))
            .map_err(|e| crate::input::section_error("robot", &e, &["payload"]))?;
        Ok(Self { params, payload })
    }
}

impl From<RobotSection> for toml::Table {
    fn from(r: RobotSection) -> Self {
        let mut table = toml::Table::try_from(r.params).unwrap_or_default();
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
    /// Duration of the quintic, s.
    pub t_f: f64,
    /// Simulated time, s.
    pub duration: f64,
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

/// `[disturbance]`: torques added to the motor torque (the negative of τ_p in (1)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct DisturbanceSection {
    /// Constant torque, N·m.
    pub constant: [f64; 2],
    /// Amplitude of a sinusoidal torque, N·m.
    pub sine_amplitude: [f64; 2],
    /// Its frequency, Hz.
    pub sine_frequency: f64,
    /// Unmodelled Coulomb friction levels F_c, N·m: adds −F_c sign(q̇).
    pub coulomb: [f64; 2],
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
    pub robot: RobotSection,
    pub camera: CameraParams,
    pub calibration: Calibration,
    pub amplifier: AmplifierSection,
    pub task: TaskSection,
    pub rates: RatesSection,
    pub disturbance: DisturbanceSection,
    pub noise: NoiseSection,
    pub record: RecordSection,
    pub limits: LimitsSection,
}

/// One invalid value: its TOML path and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Issue {
    /// TOML path, e.g. `gains.k_p[0]`.
    pub path: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path, self.reason)
    }
}

/// The validated experiment: nalgebra types, derived quantities, all checks passed.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The file it was built from (after overrides), for reporting and `amca check`.
    pub file: ScenarioFile,
    /// The true plant's parameters, payload included.
    pub plant: PhysicalParams,
    /// The true plant's θ.
    pub theta: Theta,
    /// The true camera.
    pub camera: Camera,
    /// The controller's configuration (gains, camera belief, output mode, …).
    pub controller: amca::Config,
    /// θ̂(0) (length 8 in torque mode, 11 in voltage mode).
    pub theta_hat0: Vec<f64>,
    /// True amplifier gains.
    pub k_a: Vector2<f64>,
    /// q(0), q̇(0).
    pub q0: Vector2<f64>,
    /// q̇(0).
    pub qd0: Vector2<f64>,
    /// y(0) of the true camera, px.
    pub y0: Vector2<f64>,
    /// The target pixel y_f.
    pub target: Vector2<f64>,
    /// Number of control steps simulated (duration / h, rounded).
    pub steps: u64,
}

impl Scenario {
    /// Reads, parses and validates a scenario file, with `overrides` (`path=value`, as
    /// `amca run --set`) applied before validation.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, ScenarioError> {
        let text = crate::input::read_file(path)?;
        Self::from_toml_with(&text, overrides)
    }

    /// Parses and validates scenario text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        Self::from_toml_with(text, &[])
    }

    /// Parses scenario text, applies `path=value` overrides, validates.
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ScenarioError> {
        crate::input::check_text(text)?;
        let user: toml::Table = text.parse().map_err(crate::input::parse_error)?;
        // Check the file as written first, so unknown keys are reported against it.
        let _: ScenarioFile = toml::from_str(text).map_err(crate::input::parse_error)?;
        let mut table = crate::overrides::default_table();
        // A file that names an absolute target drops the default offset.
        if user
            .get("task")
            .and_then(|t| t.as_table())
            .is_some_and(|t| t.contains_key("target"))
            && let Some(task) = table.get_mut("task").and_then(|t| t.as_table_mut())
        {
            task.remove("target_offset");
        }
        crate::overrides::merge(&mut table, user);
        for o in overrides {
            crate::overrides::apply(&mut table, o)?;
        }
        let file: ScenarioFile = table.try_into().map_err(crate::input::parse_error)?;
        Self::try_from(file)
    }

    /// The controller's view of the arm: link lengths only.
    pub fn geometry(&self) -> robot_model::Geometry {
        self.plant.geometry()
    }

    /// The control period h, s.
    pub fn period(&self) -> f64 {
        self.controller.period
    }
}

impl TryFrom<ScenarioFile> for Scenario {
    type Error = ScenarioError;

    /// Validates every field and reports every problem at once, with its TOML path.
    fn try_from(file: ScenarioFile) -> Result<Self, ScenarioError> {
        let mut issues = Vec::new();
        let mut push = |path: String, reason: String| issues.push(Issue { path, reason });
        let f = &file;

        // [robot]
        let base = f.robot.params;
        base.check(|name, v, why| push(format!("robot.{name}"), format!("{v}: {why}")));
        if !(f.robot.payload.is_finite() && f.robot.payload >= 0.0) {
            push(
                "robot.payload".into(),
                format!("{}: must be a non-negative mass", f.robot.payload),
            );
        }
        let plant = base.with_payload(f.robot.payload.max(0.0));

        // [camera], [calibration]
        f.camera
            .check(|name, v, why| push(format!("camera.{name}"), format!("{v}: {why}")));
        let cal = &f.calibration;
        if !(cal.alpha_lambda_error.is_finite() && cal.alpha_lambda_error > -1.0) {
            push(
                "calibration.alpha_lambda_error".into(),
                format!(
                    "{}: must be finite and above −1 (a positive α_λ)",
                    cal.alpha_lambda_error
                ),
            );
        }
        if !cal.phi_error.is_finite() {
            push(
                "calibration.phi_error".into(),
                format!("{}: must be finite", cal.phi_error),
            );
        }

        // [rates]
        let r = &f.rates;
        let h = r.control_period;
        if !(h.is_finite() && h >= MIN_CONTROL_PERIOD) {
            push(
                "rates.control_period".into(),
                format!("{h}: must be at least {MIN_CONTROL_PERIOD} s (100 kHz)"),
            );
        } else if t_duration_steps(f.task.duration, h) > MAX_STEPS {
            push(
                "task.duration".into(),
                format!(
                    "{} s at h = {h} s is more than {MAX_STEPS} control steps",
                    f.task.duration
                ),
            );
        } else if f.camera.frame_rate.is_finite() && f.camera.frame_rate > 1.0 / h * (1.0 + 1e-9) {
            push(
                "camera.frame_rate".into(),
                format!(
                    "{} Hz is above the control rate {} Hz: frames would be lost",
                    f.camera.frame_rate,
                    1.0 / h
                ),
            );
        }
        if r.plant_substeps == 0 || r.plant_substeps > 1000 {
            push(
                "rates.plant_substeps".into(),
                format!("{}: must be between 1 and 1000", r.plant_substeps),
            );
        }
        if r.latency_frames > crate::MAX_LATENCY_FRAMES {
            push(
                "rates.latency_frames".into(),
                format!(
                    "{}: at most {} frames",
                    r.latency_frames,
                    crate::MAX_LATENCY_FRAMES
                ),
            );
        }

        // [controller], [gains], [amplifier]
        let c = &f.controller;
        let amp = &f.amplifier;
        let sign = match c.sign {
            SignKind::Discontinuous => SignFunction::Discontinuous,
            SignKind::Tanh => SignFunction::Tanh {
                epsilon: c.sign_epsilon,
            },
        };
        let output = match c.mode {
            Mode::Torque => OutputMode::Torque {
                k_a_hat: amp.k_a_hat,
            },
            Mode::Voltage => OutputMode::Voltage,
        };
        let kind = c.kind;
        let gains = match kind {
            ControllerKind::SlotineLi => Gains {
                k_gamma: [0.0; 2],
                k_beta: [0.0; 2],
                ..f.gains
            },
            _ => f.gains,
        };
        let controller = amca::Config {
            gains,
            camera: f.camera.believed(cal),
            output,
            v_max: amp.v_max,
            period: h,
            velocity: c.velocity,
            sign,
            sliding_terms: kind != ControllerKind::SlotineLi,
            adaptive: !matches!(kind, ControllerKind::Fixed | ControllerKind::PdGravity),
            feature_prediction: c.feature_prediction,
        };
        controller.check(|name, v, why| {
            let path = match name {
                "k_a_hat[0]" | "k_a_hat[1]" | "v_max" => format!("amplifier.{name}"),
                "period" => "rates.control_period".into(),
                "camera.alpha_lambda" => "calibration.alpha_lambda_error".into(),
                "camera.phi" => "calibration.phi_error".into(),
                "sign.epsilon" => "controller.sign_epsilon".into(),
                other => other.into(),
            };
            // Already reported above under their own paths.
            if !(path == "rates.control_period" || path.starts_with("calibration.")) {
                push(path, format!("{v}: {why}"));
            }
        });
        for (i, v) in amp.k_a.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                push(
                    format!("amplifier.k_a[{i}]"),
                    format!("{v}: must be positive"),
                );
            }
        }
        if !c.theta_error.is_finite() {
            push(
                "controller.theta_error".into(),
                format!("{}: must be finite", c.theta_error),
            );
        }
        if r.integrator == Integrator::CoupledRk4 {
            if kind == ControllerKind::PdGravity {
                push(
                    "rates.integrator".into(),
                    "coupled-rk4 integrates a controller state; pd-gravity has none (use rk4)"
                        .into(),
                );
            }
            if c.velocity != VelocitySource::Encoders || c.feature_prediction {
                push(
                    "rates.integrator".into(),
                    "coupled-rk4 needs ẏ from the encoders and no feature prediction".into(),
                );
            }
        }
        if kind == ControllerKind::PdGravity {
            if c.mode == Mode::Voltage {
                push(
                    "controller.mode".into(),
                    "the pd-gravity baseline is torque mode only".into(),
                );
            }
            for (name, v) in [
                ("pd_gains.k_p[0]", f.pd_gains.k_p[0]),
                ("pd_gains.k_p[1]", f.pd_gains.k_p[1]),
                ("pd_gains.k_v[0]", f.pd_gains.k_v[0]),
                ("pd_gains.k_v[1]", f.pd_gains.k_v[1]),
            ] {
                if !(v.is_finite() && v > 0.0) {
                    push(name.into(), format!("{v}: must be positive"));
                }
            }
        }

        // [task]
        let t = &f.task;
        let n_theta = match c.mode {
            Mode::Torque => N_THETA,
            Mode::Voltage => N_THETA_VOLTAGE,
        };
        let theta = plant.base_parameters();
        let theta_hat0 = if t.theta_hat0.is_empty() {
            match kind {
                ControllerKind::Fixed | ControllerKind::PdGravity => {
                    // The nominal arm's θ: a payload is what the fixed law does not know.
                    let th = base.base_parameters() * (1.0 + c.theta_error);
                    match c.mode {
                        Mode::Torque => th.as_slice().to_vec(),
                        Mode::Voltage => {
                            robot_model::voltage_parameters(&th, &Vector2::from(amp.k_a_hat))
                                .as_slice()
                                .to_vec()
                        }
                    }
                }
                _ => vec![0.0; n_theta],
            }
        } else {
            if t.theta_hat0.len() != n_theta {
                push(
                    "task.theta_hat0".into(),
                    format!(
                        "has {} values; {:?} mode needs {n_theta} (or leave it empty for zeros)",
                        t.theta_hat0.len(),
                        c.mode
                    ),
                );
            }
            if t.theta_hat0.iter().any(|v| !v.is_finite()) {
                push("task.theta_hat0".into(), "values must be finite".into());
            }
            t.theta_hat0.clone()
        };
        for (i, v) in t.q0.iter().enumerate() {
            if !v.is_finite() {
                push(format!("task.q0[{i}]"), format!("{v}: must be finite"));
            }
        }
        for (i, v) in t.qd0.iter().enumerate() {
            if !v.is_finite() {
                push(format!("task.qd0[{i}]"), format!("{v}: must be finite"));
            }
        }
        if t.q0[1].is_finite() && t.q0[1].sin().abs() < NEAR_SINGULAR_SIN_Q2 {
            push(
                "task.q0[1]".into(),
                format!(
                    "{}: the elbow is at or near a singularity (|sin q2| < {NEAR_SINGULAR_SIN_Q2})",
                    t.q0[1]
                ),
            );
        }
        if !(t.t_f.is_finite() && t.t_f > 0.0) {
            push("task.t_f".into(), format!("{}: must be positive", t.t_f));
        }
        if !(t.duration.is_finite() && t.duration > 0.0) {
            push(
                "task.duration".into(),
                format!("{}: must be positive", t.duration),
            );
        }
        if t.target.is_some() && t.target_offset.is_some() {
            push(
                "task.target".into(),
                "give either target (absolute) or target_offset (from y(0)), not both".into(),
            );
        }

        // [disturbance], [noise], [record], [limits]
        let d = &f.disturbance;
        for (name, v) in [
            ("disturbance.constant[0]", d.constant[0]),
            ("disturbance.constant[1]", d.constant[1]),
            ("disturbance.sine_amplitude[0]", d.sine_amplitude[0]),
            ("disturbance.sine_amplitude[1]", d.sine_amplitude[1]),
        ] {
            if !v.is_finite() {
                push(name.into(), format!("{v}: must be finite"));
            }
        }
        for (name, v) in [
            ("disturbance.sine_frequency", d.sine_frequency),
            ("disturbance.coulomb[0]", d.coulomb[0]),
            ("disturbance.coulomb[1]", d.coulomb[1]),
            ("noise.pixel_sigma", f.noise.pixel_sigma),
            ("noise.encoder_resolution", f.noise.encoder_resolution),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                push(name.into(), format!("{v}: must be finite and non-negative"));
            }
        }
        if f.record.decimation == 0 {
            push("record.decimation".into(), "must be at least 1".into());
        }
        if !(f.limits.max_joint_speed.is_finite() && f.limits.max_joint_speed > 0.0) {
            push(
                "limits.max_joint_speed".into(),
                format!("{}: must be positive", f.limits.max_joint_speed),
            );
        }

        // Geometry of the task: needs a valid camera and arm.
        let camera = f.camera.validate().ok();
        let q0 = Vector2::from(t.q0);
        let mut y0 = Vector2::zeros();
        let mut target = Vector2::zeros();
        let geometry_ok = [plant.l1, plant.l2]
            .iter()
            .all(|l| l.is_finite() && *l > 0.0);
        if let (Some(cam), true) = (camera, geometry_ok && q0.iter().all(|v| v.is_finite())) {
            let geo = plant.geometry();
            y0 = cam.project(&geo.forward_kinematics(&q0));
            if !cam.contains(&y0) {
                push(
                    "task.q0".into(),
                    format!(
                        "y(0) = ({:.1}, {:.1}) px is outside the sensor",
                        y0[0], y0[1]
                    ),
                );
            }
            let (path, yf) = match (t.target, t.target_offset) {
                (Some(abs), None) => ("task.target", Vector2::from(abs)),
                (None, Some(off)) => ("task.target_offset", y0 + Vector2::from(off)),
                (None, None) => (
                    "task.target_offset",
                    y0 + Vector2::from(DEFAULT_TARGET_OFFSET),
                ),
                (Some(abs), Some(_)) => ("task.target", Vector2::from(abs)),
            };
            target = yf;
            if !yf.iter().all(|v| v.is_finite()) {
                push(path.into(), "must be finite".into());
            } else {
                if !cam.contains(&yf) {
                    push(
                        path.into(),
                        format!(
                            "the target ({:.1}, {:.1}) px is outside the sensor",
                            yf[0], yf[1]
                        ),
                    );
                }
                // Reachable with the elbow away from singularity: the distance from the
                // shoulder must leave |sin q2| ≥ NEAR_SINGULAR_SIN_Q2.
                let x = cam.unproject(&yf);
                let dist = x.norm();
                let (l1, l2) = (plant.l1, plant.l2);
                let cos_q2 = (dist * dist - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
                if cos_q2.abs() > (1.0 - NEAR_SINGULAR_SIN_Q2 * NEAR_SINGULAR_SIN_Q2).sqrt() {
                    push(
                        path.into(),
                        format!(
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

        if !issues.is_empty() {
            return Err(ScenarioError::Invalid(issues));
        }
        let camera = camera.ok_or_else(|| {
            ScenarioError::Invalid(vec![Issue {
                path: "camera".into(),
                reason: "invalid".into(),
            }])
        })?;
        let steps = (t.duration / h).round() as u64;
        Ok(Scenario {
            plant,
            theta,
            camera,
            controller,
            theta_hat0,
            k_a: Vector2::from(amp.k_a),
            q0,
            qd0: Vector2::from(t.qd0),
            y0,
            target,
            steps,
            file,
        })
    }
}
