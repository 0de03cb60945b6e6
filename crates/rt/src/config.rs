//! The `[runtime]` section: safety limits, watchdogs and the real-time setup of the runner.

use serde::{Deserialize, Serialize};

/// The `[runtime]` section of a scenario (every field optional; defaults below).
///
/// Every limit, when violated, makes the runner command zero volts (the safe hold), stop
/// and record the cause ([`crate::StopCause`]); `amca drive` then exits with code 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeConfig {
    /// |V_i| the law may command, V (none: the scenario's `amplifier.v_max`).
    pub max_volts: Option<f64>,
    /// |V_i(t_k) − V_i(t_{k−1})| / h allowed, V/s.
    pub max_slew: f64,
    /// Lower joint position limits, rad.
    pub q_min: [f64; 2],
    /// Upper joint position limits, rad.
    pub q_max: [f64; 2],
    /// |q̇_i| allowed, rad/s.
    pub max_joint_speed: f64,
    /// Camera watchdog: a frame older than this many camera periods (beyond the scenario's
    /// latency) stops the run.
    pub camera_timeout_frames: f64,
    /// Hardware watchdog: this many control periods without a new joint reading stop the run.
    pub hardware_timeout_periods: u64,
    /// Singularity guard: |sin q₂| below this stops the run (the Jacobian loses rank at 0).
    pub min_abs_sin_q2: f64,
    /// Try SCHED_FIFO, mlockall and CPU pinning (each recorded as granted or refused).
    pub realtime: bool,
    /// SCHED_FIFO priority (1–99).
    pub priority: i32,
    /// CPU to pin the control thread to (none: the last CPU the process may use).
    pub cpu: Option<usize>,
    /// The final busy-wait before each deadline, µs (the rest is slept).
    pub spin_us: u64,
    /// How long to wait for the first state of the robot, s.
    pub connect_timeout: f64,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            max_volts: None,
            max_slew: 20_000.0,
            q_min: [-3.2, -3.2],
            q_max: [3.2, 3.2],
            max_joint_speed: 10.0,
            camera_timeout_frames: 5.0,
            hardware_timeout_periods: 5,
            min_abs_sin_q2: 0.05,
            realtime: true,
            priority: 80,
            cpu: None,
            spin_us: 150,
            connect_timeout: 2.0,
        }
    }
}

/// A `[runtime]` section that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// Not TOML, or a bad key/value in `[runtime]`.
    #[error("{0}")]
    Parse(String),
    /// A value out of range, with its TOML path.
    #[error("runtime.{field}: {reason}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// Why.
        reason: String,
    },
}

impl RuntimeConfig {
    /// Checks ranges; every problem names its field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |field, reason: &str| {
            Err(ConfigError::Invalid {
                field,
                reason: reason.to_string(),
            })
        };
        if let Some(v) = self.max_volts
            && !(v.is_finite() && v > 0.0)
        {
            return bad("max_volts", "must be finite and > 0");
        }
        if self.max_slew.is_nan() || self.max_slew <= 0.0 {
            return bad("max_slew", "must be > 0");
        }
        for i in 0..2 {
            if !(self.q_min[i].is_finite() && self.q_max[i].is_finite())
                || self.q_min[i] >= self.q_max[i]
            {
                return bad(
                    "q_min/q_max",
                    "each q_min must be finite and below its q_max",
                );
            }
        }
        if self.max_joint_speed.is_nan() || self.max_joint_speed <= 0.0 {
            return bad("max_joint_speed", "must be > 0");
        }
        if !(self.camera_timeout_frames.is_finite() && self.camera_timeout_frames >= 1.0) {
            return bad("camera_timeout_frames", "must be finite and >= 1");
        }
        if self.hardware_timeout_periods < 1 || self.hardware_timeout_periods > 10_000 {
            return bad("hardware_timeout_periods", "must be in 1..=10000");
        }
        if !(0.0..1.0).contains(&self.min_abs_sin_q2) {
            return bad("min_abs_sin_q2", "must be in [0, 1)");
        }
        if !(1..=99).contains(&self.priority) {
            return bad("priority", "must be in 1..=99");
        }
        if self.spin_us > 10_000 {
            return bad("spin_us", "must be <= 10000");
        }
        if !(self.connect_timeout.is_finite()
            && self.connect_timeout > 0.0
            && self.connect_timeout <= 600.0)
        {
            return bad("connect_timeout", "must be in (0, 600] s");
        }
        Ok(())
    }
}

/// Splits a scenario text into its `[runtime]` section (parsed and validated; defaults when
/// absent) and the rest, re-serialised as TOML for [`scenario::Scenario::from_toml_with`].
///
/// ```
/// let (rt, rest) = rt::split_runtime("[runtime]\nmax_joint_speed = 3.0\n[task]\nt_f = 2.0\n").unwrap();
/// assert_eq!(rt.max_joint_speed, 3.0);
/// assert!(!rest.contains("runtime"));
/// ```
pub fn split_runtime(text: &str) -> Result<(RuntimeConfig, String), ConfigError> {
    let mut table: toml::Table =
        toml::from_str(text).map_err(|e| ConfigError::Parse(e.to_string()))?;
    let config = match table.remove("runtime") {
        None => RuntimeConfig::default(),
        Some(v) => {
            let s = toml::to_string(&v).map_err(|e| ConfigError::Parse(e.to_string()))?;
            toml::from_str::<RuntimeConfig>(&s)
                .map_err(|e| ConfigError::Parse(format!("in [runtime]: {e}")))?
        }
    };
    config.validate()?;
    let rest = toml::to_string(&table).map_err(|e| ConfigError::Parse(e.to_string()))?;
    Ok((config, rest))
}

/// A scenario with its `[runtime]` section.
#[derive(Debug, Clone)]
pub struct Loaded {
    /// The `[runtime]` section.
    pub runtime: RuntimeConfig,
    /// The scenario file as resolved (without `[runtime]`).
    pub file: scenario::ScenarioFile,
    /// The validated scenario.
    pub scenario: scenario::Scenario,
}

/// Why a scenario with a `[runtime]` section could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The `[runtime]` section.
    #[error(transparent)]
    Runtime(#[from] ConfigError),
    /// The rest of the scenario.
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
}

impl Loaded {
    /// Parses scenario text with an optional `[runtime]` section and `--set` overrides
    /// (which apply to the scenario, not to `[runtime]`).
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, LoadError> {
        let (runtime, rest) = split_runtime(text)?;
        let file = scenario::ScenarioFile::from_toml_with(&rest, overrides)?;
        let scenario = scenario::Scenario::build(&file)?;
        Ok(Self {
            runtime,
            file,
            scenario,
        })
    }

    /// The scenario's camera pipeline (`camera.pipeline`: geometric, or rendered frames
    /// tracked by the image pipeline).
    pub fn pipeline(&self) -> Result<Box<dyn sim::FramePipeline>, sim::SimError> {
        self.scenario.frame_pipeline()
    }
}
