//! Why a scenario cannot be loaded.

use crate::report::Issue;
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
    /// A `path=value` override (`--set`, Python's overrides, a sweep's `set`) that cannot
    /// be applied.
    #[error("cannot apply the override `{spec}`: {reason}")]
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
