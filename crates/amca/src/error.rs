//! The crate's error type.

use core::fmt;

/// Why the controller could not produce a command, or refused a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The arm model failed at this instant (a singular Jacobian: |det J| under the
    /// threshold). The caller decides what to do; the controller state is unchanged.
    Arm {
        /// Time of the step, s.
        t: f64,
        /// The arm model's error.
        source: robot_model::Error,
    },
    /// An input of the step (measurement or reference) is NaN or infinite.
    NonFiniteInput {
        /// Time of the step, s.
        t: f64,
        /// Which input.
        what: &'static str,
    },
    /// The desired path could not be built from the first image feature (non-finite).
    Path {
        /// Time of the step, s.
        t: f64,
    },
    /// A configuration value is out of range.
    InvalidConfig {
        /// The section of the field (`gains`, `pd_gains`), or `""` for a field of the
        /// configuration itself.
        section: &'static str,
        /// The field within its section (`k_p[0]`, `v_max`, …).
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Arm { t, source } => write!(f, "at t = {t:.4} s: {source}"),
            Error::NonFiniteInput { t, what } => {
                write!(f, "at t = {t:.4} s: the {what} is not finite")
            }
            Error::Path { t } => write!(
                f,
                "at t = {t:.4} s: the desired path cannot start from a non-finite image feature"
            ),
            Error::InvalidConfig {
                section,
                name,
                value,
                reason,
            } => {
                let dot = if section.is_empty() { "" } else { "." };
                write!(
                    f,
                    "invalid controller setting {section}{dot}{name} = {value}: {reason}"
                )
            }
        }
    }
}

impl core::error::Error for Error {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Error::Arm { source, .. } => Some(source),
            _ => None,
        }
    }
}
