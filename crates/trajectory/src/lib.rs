//! # trajectory: desired paths
//!
//! [`Path`] is the one interface of a desired path (y_d and its analytic derivatives);
//! [`Quintic`] (the paper's), [`Fourier`] (periodic excitation), [`Waypoints`] (quintic
//! segments stopping at each via-point) and [`Spline`] (a C² spline through sampled points,
//! with the `alloc` feature) implement it. [`PathSpec`] is what a task asks for, before the
//! first image feature y(0) is known; [`PathSpec::start`] anchors it there and gives the
//! [`TaskPath`] the law follows (`[task] path` of a scenario).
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

#[cfg(feature = "alloc")]
extern crate alloc;

#[cfg(feature = "alloc")]
mod spline;
mod task_path;

use core::fmt;
use nalgebra::SVector;
#[cfg(feature = "alloc")]
pub use spline::{MAX_SPLINE_POINTS, Spline};
pub use task_path::{PathSpec, TaskPath};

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
    /// A waypoint path needs 2 to [`MAX_WAYPOINTS`] points.
    WaypointCount {
        /// The number given.
        given: usize,
    },
    /// Waypoint times must be finite and strictly increasing.
    WaypointTime {
        /// The index of the first time that is not.
        index: usize,
    },
    /// A Fourier path has a positive, finite fundamental and at most [`MAX_HARMONICS`]
    /// harmonics.
    Harmonics {
        /// The fundamental given, rad/s.
        omega: f64,
        /// The number of harmonics given.
        given: usize,
    },
    /// A spline needs 2 to `MAX_SPLINE_POINTS` points.
    SplinePoints {
        /// The number given.
        given: usize,
    },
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
            Error::WaypointCount { given } => write!(
                f,
                "a waypoint path needs 2 to {MAX_WAYPOINTS} points, not {given}"
            ),
            Error::WaypointTime { index } => write!(
                f,
                "waypoint {index}: its time must be finite and after the previous one's"
            ),
            Error::Harmonics { omega, given } => write!(
                f,
                "a Fourier path needs a positive, finite fundamental (got {omega} rad/s) and at most {MAX_HARMONICS} harmonics (got {given})"
            ),
            Error::SplinePoints { given } => {
                write!(f, "a spline path needs 2 to 1000000 points, not {given}")
            }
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

/// A desired path y_d(t) with its analytic derivatives: what a law follows (issue #22's
/// one path interface; [`Quintic`], [`Fourier`] and [`Waypoints`] implement it).
pub trait Path<const N: usize> {
    /// y_d, ẏ_d, ÿ_d at time t, s.
    fn sample(&self, t: f64) -> Sample<N>;
    /// When the path has arrived (its last point is held after it), s; for a periodic
    /// path, one period.
    fn duration(&self) -> f64;
}

impl<const N: usize> Path<N> for Quintic<N> {
    #[inline]
    fn sample(&self, t: f64) -> Sample<N> {
        Quintic::sample(self, t)
    }
    fn duration(&self) -> f64 {
        self.t_f
    }
}

/// Most harmonics of a [`Fourier`] path.
pub const MAX_HARMONICS: usize = 16;

/// The periodic excitation path identification uses:
///
/// ```text
/// y_d(t) = y_c + Σ_{k=1..K} a_k sin(k ω t) + b_k cos(k ω t)
/// ```
///
/// with analytic ẏ_d and ÿ_d, at most [`MAX_HARMONICS`] harmonics (no heap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fourier<const N: usize> {
    centre: SVector<f64, N>,
    omega: f64,
    sin: [SVector<f64, N>; MAX_HARMONICS],
    cos: [SVector<f64, N>; MAX_HARMONICS],
    harmonics: usize,
}

impl<const N: usize> Fourier<N> {
    /// The path about `centre` with fundamental `omega` rad/s and the coefficients
    /// `(a_k, b_k)` of harmonics k = 1, 2, …; `omega` positive and finite, every value
    /// finite, at most [`MAX_HARMONICS`] pairs.
    pub fn new(
        centre: SVector<f64, N>,
        omega: f64,
        coefficients: &[(SVector<f64, N>, SVector<f64, N>)],
    ) -> Result<Self, Error> {
        if !(omega.is_finite() && omega > 0.0) || coefficients.len() > MAX_HARMONICS {
            return Err(Error::Harmonics {
                omega,
                given: coefficients.len(),
            });
        }
        let finite = |v: &SVector<f64, N>| v.iter().all(|x| x.is_finite());
        if !finite(&centre) || !coefficients.iter().all(|(a, b)| finite(a) && finite(b)) {
            return Err(Error::NonFiniteEndpoint);
        }
        let zero = SVector::<f64, N>::zeros();
        let mut sin = [zero; MAX_HARMONICS];
        let mut cos = [zero; MAX_HARMONICS];
        for (k, (a, b)) in coefficients.iter().enumerate() {
            sin[k] = *a;
            cos[k] = *b;
        }
        Ok(Self {
            centre,
            omega,
            sin,
            cos,
            harmonics: coefficients.len(),
        })
    }

    /// y_c.
    pub fn centre(&self) -> SVector<f64, N> {
        self.centre
    }

    /// ω, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The number of harmonics K.
    pub fn harmonics(&self) -> usize {
        self.harmonics
    }

    /// (a_k, b_k) of harmonic k = 1..=K (index k − 1).
    pub fn coefficients(&self, index: usize) -> Option<(SVector<f64, N>, SVector<f64, N>)> {
        (index < self.harmonics).then(|| (self.sin[index], self.cos[index]))
    }

    /// The same path with its centre moved so that y_d(0) = `y0`: y_c = y0 − Σ b_k.
    pub fn through_at_zero(&self, y0: &SVector<f64, N>) -> Result<Self, Error> {
        let mut centre = *y0;
        for b in &self.cos[..self.harmonics] {
            centre -= b;
        }
        if !centre.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFiniteEndpoint);
        }
        Ok(Self { centre, ..*self })
    }
}

impl<const N: usize> Path<N> for Fourier<N> {
    fn sample(&self, t: f64) -> Sample<N> {
        let mut s = Sample {
            position: self.centre,
            velocity: SVector::zeros(),
            acceleration: SVector::zeros(),
        };
        for k in 0..self.harmonics {
            let w = (k + 1) as f64 * self.omega;
            let (sn, cs) = (libm::sin(w * t), libm::cos(w * t));
            let (a, b) = (&self.sin[k], &self.cos[k]);
            s.position += a * sn + b * cs;
            s.velocity += (a * cs - b * sn) * w;
            s.acceleration -= (a * sn + b * cs) * (w * w);
        }
        s
    }

    fn duration(&self) -> f64 {
        2.0 * core::f64::consts::PI / self.omega
    }
}

/// Most points of a [`Waypoints`] path.
pub const MAX_WAYPOINTS: usize = 64;

/// Via-points (t_i, y_i) joined by quintic segments that stop at each point (zero velocity
/// and acceleration there): C² everywhere, the arm at rest at every point. Before t_0 it
/// holds y_0, after the last point its y. At most [`MAX_WAYPOINTS`] points (no heap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoints<const N: usize> {
    times: [f64; MAX_WAYPOINTS],
    points: [SVector<f64, N>; MAX_WAYPOINTS],
    len: usize,
}

impl<const N: usize> Waypoints<N> {
    /// The path through `points` (time s, position), at least two, times strictly
    /// increasing and finite, positions finite.
    pub fn new(points: &[(f64, SVector<f64, N>)]) -> Result<Self, Error> {
        if points.len() < 2 || points.len() > MAX_WAYPOINTS {
            return Err(Error::WaypointCount {
                given: points.len(),
            });
        }
        let mut times = [0.0; MAX_WAYPOINTS];
        let mut ys = [SVector::<f64, N>::zeros(); MAX_WAYPOINTS];
        for (i, (t, y)) in points.iter().enumerate() {
            if !t.is_finite() || (i > 0 && *t <= points[i - 1].0) {
                return Err(Error::WaypointTime { index: i });
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFiniteEndpoint);
            }
            times[i] = *t;
            ys[i] = *y;
        }
        Ok(Self {
            times,
            points: ys,
            len: points.len(),
        })
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a waypoint path has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Point i as (t_i, y_i); `i` below [`len`](Self::len).
    pub fn point(&self, i: usize) -> (f64, SVector<f64, N>) {
        let i = i.min(self.len - 1);
        (self.times[i], self.points[i])
    }
}

impl<const N: usize> Path<N> for Waypoints<N> {
    fn sample(&self, t: f64) -> Sample<N> {
        let n = self.len;
        // The segment [t_i, t_{i+1}) holding t (the first before t_0, the last after).
        let i = match self.times[..n].iter().rposition(|&ti| ti <= t) {
            None => 0,
            Some(i) => i.min(n - 2),
        };
        let (t0, t1) = (self.times[i], self.times[i + 1]);
        // A segment of positive duration between finite points: always constructible.
        match Quintic::new(self.points[i], self.points[i + 1], t1 - t0) {
            Ok(q) => q.sample(t - t0),
            Err(_) => Sample {
                position: self.points[i],
                velocity: SVector::zeros(),
                acceleration: SVector::zeros(),
            },
        }
    }

    fn duration(&self) -> f64 {
        self.times[self.len - 1]
    }
}
