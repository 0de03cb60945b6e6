//! What a task asks for ([`PathSpec`], known before the run) and the path it follows once
//! the first image feature y(0) is known ([`TaskPath`]): the one value the law and the loop
//! sample, whatever the kind.

#[cfg(feature = "alloc")]
use crate::Spline;
use crate::{Error, Fourier, Path, Quintic, Sample, Waypoints};
use nalgebra::SVector;

/// A task's path before it starts: each kind says how it is anchored at the first feature
/// y(0) (see [`PathSpec::start`]).
///
/// The fixed-capacity kinds (waypoints, Fourier) are held inline, so that the crate needs
/// no allocator: the value is built once per run and is a few kB at most.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum PathSpec<const N: usize> {
    /// The paper's quintic from y(0) to `target` over `t_f` (spec 1.3).
    Quintic {
        /// y_f.
        target: SVector<f64, N>,
        /// t_f, s.
        t_f: f64,
    },
    /// Via-points started from y(0): quintic segments that stop at each point. Its first
    /// point's position is a placeholder, replaced by y(0) at the start (a scenario puts
    /// (0, ·) before the points it gives).
    Waypoints(Waypoints<N>),
    /// A Fourier path; when `anchored`, its centre is moved so that y_d(0) = y(0) (the
    /// given centre is ignored), else it is followed as given.
    Fourier {
        /// The path as given.
        path: Fourier<N>,
        /// Whether it starts at y(0).
        anchored: bool,
    },
    /// A spline through given points (absolute: followed as given).
    #[cfg(feature = "alloc")]
    Spline(Spline<N>),
}

/// A started path: one of the kinds, sampled by one match (held inline like
/// [`PathSpec`]'s kinds: no allocator, one branch per sample).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum TaskPath<const N: usize> {
    /// [`Quintic`].
    Quintic(Quintic<N>),
    /// [`Waypoints`].
    Waypoints(Waypoints<N>),
    /// [`Fourier`].
    Fourier(Fourier<N>),
    /// [`Spline`].
    #[cfg(feature = "alloc")]
    Spline(Spline<N>),
}

impl<const N: usize> PathSpec<N> {
    /// The path started at the first feature `y0`: the quintic from `y0`; the waypoints
    /// with their first point at `y0`; an anchored
    /// Fourier path recentred so that it passes `y0` at t = 0; a spline as it is.
    pub fn start(&self, y0: &SVector<f64, N>) -> Result<TaskPath<N>, Error> {
        Ok(match self {
            PathSpec::Quintic { target, t_f } => {
                TaskPath::Quintic(Quintic::new(*y0, *target, *t_f)?)
            }
            PathSpec::Waypoints(w) => TaskPath::Waypoints(w.with_first_point(y0)?),
            PathSpec::Fourier { path, anchored } => TaskPath::Fourier(if *anchored {
                path.through_at_zero(y0)?
            } else {
                *path
            }),
            #[cfg(feature = "alloc")]
            PathSpec::Spline(s) => TaskPath::Spline(s.clone()),
        })
    }

    /// The kind's name as a scenario writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            PathSpec::Quintic { .. } => "quintic",
            PathSpec::Waypoints(_) => "waypoints",
            PathSpec::Fourier { .. } => "fourier",
            #[cfg(feature = "alloc")]
            PathSpec::Spline(_) => "file",
        }
    }
}

impl<const N: usize> Path<N> for TaskPath<N> {
    #[inline]
    fn sample(&self, t: f64) -> Sample<N> {
        match self {
            TaskPath::Quintic(p) => p.sample(t),
            TaskPath::Waypoints(p) => p.sample(t),
            TaskPath::Fourier(p) => p.sample(t),
            #[cfg(feature = "alloc")]
            TaskPath::Spline(p) => p.sample(t),
        }
    }

    fn duration(&self) -> f64 {
        match self {
            TaskPath::Quintic(p) => Path::duration(p),
            TaskPath::Waypoints(p) => p.duration(),
            TaskPath::Fourier(p) => p.duration(),
            #[cfg(feature = "alloc")]
            TaskPath::Spline(p) => p.duration(),
        }
    }
}

impl<const N: usize> TaskPath<N> {
    /// The quintic, when the path is one.
    pub fn as_quintic(&self) -> Option<&Quintic<N>> {
        match self {
            TaskPath::Quintic(q) => Some(q),
            _ => None,
        }
    }
}

impl<const N: usize> Waypoints<N> {
    /// The same path with its first point's position replaced by `y0` (finite).
    pub fn with_first_point(&self, y0: &SVector<f64, N>) -> Result<Self, Error> {
        if !y0.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFiniteEndpoint);
        }
        let mut w = *self;
        w.points[0] = *y0;
        Ok(w)
    }
}
