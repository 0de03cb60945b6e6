//! Errors of loading scenarios and of running them.

use crate::scenario::Issue;
use std::fmt;
use std::path::PathBuf;

/// A scenario that cannot be loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key (the message lists the valid ones) or a value of the
    /// wrong type.
    #[error("{message}")]
    Parse {
        /// The parser's message, with the line and the key.
        message: String,
    },
    /// A `--set path=value` override that cannot be applied.
    #[error("cannot apply --set {spec}: {reason}")]
    Override {
        /// The override as given.
        spec: String,
        /// Why.
        reason: String,
    },
    /// Values out of range: every problem, each with its TOML path.
    #[error("{}", InvalidList(.0))]
    Invalid(Vec<Issue>),
}

struct InvalidList<'a>(&'a [Issue]);

impl fmt::Display for InvalidList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.0.len();
        write!(
            f,
            "{n} invalid value{} in the scenario:",
            if n == 1 { "" } else { "s" }
        )?;
        for issue in self.0 {
            write!(f, "\n  {issue}")?;
        }
        Ok(())
    }
}

/// Why a run stopped before its end: the simulation diverged or the controller refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The plant state became NaN or infinite.
    #[error("at t = {t:.4} s the plant state is not finite (q = {q:?}, q̇ = {qd:?})")]
    NonFiniteState {
        /// Time, s.
        t: f64,
        /// Joint positions.
        q: [f64; 2],
        /// Joint velocities.
        qd: [f64; 2],
    },
    /// A joint moved faster than `limits.max_joint_speed`.
    #[error(
        "at t = {t:.4} s joint {joint} reached {speed:.1} rad/s, beyond the limit {limit} rad/s (blow-up)"
    )]
    JointSpeed {
        /// Time, s.
        t: f64,
        /// 1 or 2.
        joint: usize,
        /// |q̇|, rad/s.
        speed: f64,
        /// The limit, rad/s.
        limit: f64,
    },
    /// The target left the camera's field of view.
    #[error("at t = {t:.4} s the target left the field of view: y = ({:.1}, {:.1}) px", y[0], y[1])]
    LeftFieldOfView {
        /// Time, s.
        t: f64,
        /// The pixel where it would be.
        y: [f64; 2],
    },
    /// The controller refused to produce a command (e.g. a singular Jacobian).
    #[error("controller: {0}")]
    Controller(#[from] amca::Error),
    /// The plant's dynamics could not be evaluated.
    #[error("at t = {t:.4} s plant: {source}")]
    Plant {
        /// Time, s.
        t: f64,
        /// The model error.
        #[source]
        source: robot_model::Error,
    },
}

impl SimError {
    /// When it happened, s.
    pub fn time(&self) -> f64 {
        match self {
            SimError::NonFiniteState { t, .. }
            | SimError::JointSpeed { t, .. }
            | SimError::LeftFieldOfView { t, .. }
            | SimError::Plant { t, .. } => *t,
            SimError::Controller(e) => match e {
                amca::Error::Arm { t, .. } | amca::Error::NonFiniteInput { t, .. } => *t,
                _ => f64::NAN,
            },
        }
    }

    /// A short machine-readable cause (for sweep tables).
    pub fn cause(&self) -> &'static str {
        match self {
            SimError::NonFiniteState { .. } => "non-finite-state",
            SimError::JointSpeed { .. } => "joint-speed",
            SimError::LeftFieldOfView { .. } => "left-field-of-view",
            SimError::Controller(amca::Error::Arm { .. }) => "singularity",
            SimError::Controller(_) => "controller",
            SimError::Plant { .. } => "plant",
        }
    }
}
