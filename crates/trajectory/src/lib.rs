//! # trajectory: the quintic point-to-point path
//!
//! The desired path of spec 1.3: a fifth-order polynomial from a start point to an end
//! point over a duration t_f, with zero velocity and acceleration at both ends,
//!
//! ```text
//! τ = t / t_f,   y_d(t) = y0 + (y_f − y0) (10τ³ − 15τ⁴ + 6τ⁵),   0 ≤ t ≤ t_f
//! ```
//!
//! holding y0 for t < 0 and y_f for t ≥ t_f. It is generic over the dimension N (the
//! paper uses N = 2, a pixel point), allocation-free and `no_std`.
//!
//! | symbol | identifier |
//! |---|---|
//! | y0, y_f, t_f | [`Quintic::new`] arguments |
//! | y_d, ẏ_d, ÿ_d | fields of [`Sample`] from [`Quintic::sample`] |
//! | max ‖ẏ_d‖ = 1.875 ‖Δ‖/t_f | [`Quintic::peak_velocity`] |
//! | max ‖ÿ_d‖ = (10/√3) ‖Δ‖/t_f² | [`Quintic::peak_acceleration`] |
//!
//! ## Example
//!
//! ```
//! use nalgebra::Vector2;
//! use trajectory::Quintic;
//!
//! let path = Quintic::new(Vector2::new(536.0, 360.0), Vector2::new(486.0, 440.0), 3.0).unwrap();
//! let mid = path.sample(1.5);
//! assert!((mid.position - Vector2::new(511.0, 400.0)).norm() < 1e-9); // symmetric
//! assert_eq!(path.sample(5.0).velocity, Vector2::zeros());           // holds the end
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

use core::fmt;
use nalgebra::SVector;

/// Invalid path parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// t_f must be positive and finite.
    InvalidDuration {
        /// The t_f given, s.
        t_f: f64,
    },
    /// An endpoint coordinate is NaN or infinite.
    NonFiniteEndpoint,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::InvalidDuration { t_f } => {
                write!(
                    f,
                    "the path duration t_f = {t_f} s must be positive and finite"
                )
            }
            Error::NonFiniteEndpoint => write!(f, "a path endpoint is not finite"),
        }
    }
}

impl core::error::Error for Error {}

/// Position, velocity and acceleration of the path at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<const N: usize> {
    /// y_d(t).
    pub position: SVector<f64, N>,
    /// ẏ_d(t).
    pub velocity: SVector<f64, N>,
    /// ÿ_d(t).
    pub acceleration: SVector<f64, N>,
}

/// The quintic point-to-point path of spec 1.3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic<const N: usize> {
    start: SVector<f64, N>,
    delta: SVector<f64, N>,
    t_f: f64,
}

impl<const N: usize> Quintic<N> {
    /// The path from `start` to `end` over `t_f` seconds; `t_f` must be positive and
    /// finite and the endpoints finite.
    pub fn new(start: SVector<f64, N>, end: SVector<f64, N>, t_f: f64) -> Result<Self, Error> {
        if !(t_f.is_finite() && t_f > 0.0) {
            return Err(Error::InvalidDuration { t_f });
        }
        if start.iter().chain(end.iter()).any(|v| !v.is_finite()) {
            return Err(Error::NonFiniteEndpoint);
        }
        Ok(Self {
            start,
            delta: end - start,
            t_f,
        })
    }

    /// The start point y0.
    pub fn start(&self) -> SVector<f64, N> {
        self.start
    }

    /// The end point y_f.
    pub fn end(&self) -> SVector<f64, N> {
        self.start + self.delta
    }

    /// The duration t_f, s.
    pub fn duration(&self) -> f64 {
        self.t_f
    }

    /// y_d, ẏ_d, ÿ_d at time t (spec 1.3); the start for t < 0 and the end for t ≥ t_f,
    /// with zero velocity and acceleration outside [0, t_f).
    #[inline]
    pub fn sample(&self, t: f64) -> Sample<N> {
        let zero = SVector::<f64, N>::zeros();
        if t.is_nan() || t < 0.0 {
            return Sample {
                position: self.start,
                velocity: zero,
                acceleration: zero,
            };
        }
        if t >= self.t_f {
            return Sample {
                position: self.end(),
                velocity: zero,
                acceleration: zero,
            };
        }
        let tau = t / self.t_f;
        let tau2 = tau * tau;
        let tau3 = tau2 * tau;
        // p(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its τ-derivatives, in Horner form.
        let p = tau3 * (10.0 + tau * (-15.0 + 6.0 * tau));
        let dp = tau2 * (30.0 + tau * (-60.0 + 30.0 * tau));
        let ddp = tau * (60.0 + tau * (-180.0 + 120.0 * tau));
        let inv = 1.0 / self.t_f;
        Sample {
            position: self.start + self.delta * p,
            velocity: self.delta * (dp * inv),
            acceleration: self.delta * (ddp * inv * inv),
        }
    }

    /// max over t of ‖ẏ_d(t)‖ = 1.875 ‖y_f − y0‖ / t_f, reached at t = t_f / 2.
    pub fn peak_velocity(&self) -> f64 {
        1.875 * self.delta.norm() / self.t_f
    }

    /// max over t of ‖ÿ_d(t)‖ = (10/√3) ‖y_f − y0‖ / t_f², reached at
    /// τ = 1/2 ± √3/6.
    pub fn peak_acceleration(&self) -> f64 {
        // 10/√3, from p''(τ) = 60τ − 180τ² + 120τ³ at τ = 1/2 − √3/6.
        const TEN_OVER_SQRT3: f64 = 5.773_502_691_896_258;
        TEN_OVER_SQRT3 * self.delta.norm() / (self.t_f * self.t_f)
    }
}
