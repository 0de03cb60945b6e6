//! Why a run stops early, and the cause as a name ([`FailureCause`]).

use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// A quantity of the loop became NaN or infinite: the first one found is named.
    #[error("at t = {t:.4} s the {what} is not finite ({value:?})")]
    NonFinite {
        /// Time, s.
        t: f64,
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: [f64; 2],
    },
    /// The scenario asks for something its parts cannot do together.
    #[error("{what}")]
    Unsupported {
        /// What.
        what: &'static str,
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
    /// The image pipeline lost the target (spec 5.2).
    #[error("at t = {t:.4} s frame {frame}: {source}")]
    TargetLost {
        /// Time of the frame, s.
        t: f64,
        /// The frame index.
        frame: u64,
        /// Why the tracker lost it.
        #[source]
        source: vision::TrackError,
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
            | SimError::NonFinite { t, .. }
            | SimError::JointSpeed { t, .. }
            | SimError::LeftFieldOfView { t, .. }
            | SimError::TargetLost { t, .. }
            | SimError::Plant { t, .. } => *t,
            SimError::Controller(e) => match e {
                amca::Error::Arm { t, .. }
                | amca::Error::NonFiniteInput { t, .. }
                | amca::Error::Path { t } => *t,
                _ => 0.0,
            },
            SimError::Unsupported { .. } => 0.0,
        }
    }

    /// The cause as a typed value (for summaries and sweep tables).
    pub fn cause(&self) -> FailureCause {
        match self {
            SimError::NonFiniteState { .. } | SimError::NonFinite { .. } => {
                FailureCause::NonFiniteState
            }
            SimError::JointSpeed { .. } => FailureCause::JointSpeed,
            SimError::LeftFieldOfView { .. } => FailureCause::LeftFieldOfView,
            SimError::Controller(amca::Error::Arm { .. }) => FailureCause::Singularity,
            SimError::Controller(_) | SimError::Unsupported { .. } => FailureCause::Controller,
            SimError::Plant { .. } => FailureCause::Plant,
            SimError::TargetLost { .. } => FailureCause::TargetLost,
        }
    }
}

/// Why a run stopped early, as a value (`failure_cause` in summary.json, kebab-case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum FailureCause {
    /// The plant state (or a quantity of the loop) became NaN or infinite.
    NonFiniteState,
    /// A joint exceeded `limits.max_joint_speed`.
    JointSpeed,
    /// The target left the camera's field of view.
    LeftFieldOfView,
    /// The controller met a singular Jacobian.
    Singularity,
    /// The controller refused for another reason.
    Controller,
    /// The plant's dynamics could not be evaluated.
    Plant,
    /// The camera pipeline lost the target.
    TargetLost,
    /// The real-time runner stopped the robot (`amca drive`; summary.json `safety_stop`).
    SafetyStop,
}

impl FailureCause {
    /// Every cause, in declaration order (held to the enum by a test).
    pub const ALL: [FailureCause; 8] = [
        FailureCause::NonFiniteState,
        FailureCause::JointSpeed,
        FailureCause::LeftFieldOfView,
        FailureCause::Singularity,
        FailureCause::Controller,
        FailureCause::Plant,
        FailureCause::TargetLost,
        FailureCause::SafetyStop,
    ];

    /// The cause named `name` (as [`FailureCause::as_str`] writes it), if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.as_str() == name)
    }

    /// The kebab-case name written in summaries and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            FailureCause::NonFiniteState => "non-finite-state",
            FailureCause::JointSpeed => "joint-speed",
            FailureCause::LeftFieldOfView => "left-field-of-view",
            FailureCause::Singularity => "singularity",
            FailureCause::Controller => "controller",
            FailureCause::Plant => "plant",
            FailureCause::TargetLost => "target-lost",
            FailureCause::SafetyStop => "safety-stop",
        }
    }
}

impl fmt::Display for FailureCause {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_failure_cause_is_listed_and_parses_back() {
        for (i, c) in FailureCause::ALL.into_iter().enumerate() {
            // Exhaustive: a new cause fails to compile here until it is in ALL.
            let k = match c {
                FailureCause::NonFiniteState => 0,
                FailureCause::JointSpeed => 1,
                FailureCause::LeftFieldOfView => 2,
                FailureCause::Singularity => 3,
                FailureCause::Controller => 4,
                FailureCause::Plant => 5,
                FailureCause::TargetLost => 6,
                FailureCause::SafetyStop => 7,
            };
            assert_eq!(k, i);
            assert_eq!(FailureCause::parse(c.as_str()), Some(c));
        }
        assert_eq!(FailureCause::parse("diverged"), None);
    }
}
