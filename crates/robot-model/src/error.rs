//! The crate's one error type.

use core::fmt;

/// What can go wrong when evaluating the arm model.
///
/// Every variant carries the numbers that caused it, so a caller can report them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// The Jacobian is singular or too close to it: `|det J| = l1 l2 |sin q2|` fell below
    /// the threshold (see [`crate::SINGULARITY_THRESHOLD`]).
    Singular {
        /// `det J(q)` in m².
        det: f64,
        /// The threshold `|det J|` was compared with, in m².
        threshold: f64,
    },
    /// The inertia matrix is not positive definite (its determinant is not positive), so
    /// the forward dynamics has no solution. Happens only with non-physical parameters.
    InertiaNotPositiveDefinite {
        /// `det H(q)` in (kg·m²)².
        det: f64,
    },
    /// A physical parameter is out of its valid range.
    InvalidParameter {
        /// The parameter's field name (e.g. `"m2"`).
        name: &'static str,
        /// The value given.
        value: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::Singular { det, threshold } => write!(
                f,
                "the arm is at or near a singularity: |det J| = {:.3e} m² is below {:.3e} m²",
                det.abs(),
                threshold
            ),
            Error::InertiaNotPositiveDefinite { det } => write!(
                f,
                "the inertia matrix is not positive definite (det H = {det:.3e})"
            ),
            Error::InvalidParameter {
                name,
                value,
                reason,
            } => write!(f, "invalid parameter {name} = {value}: {reason}"),
        }
    }
}

impl core::error::Error for Error {}
