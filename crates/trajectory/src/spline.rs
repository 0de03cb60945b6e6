//! A C² cubic spline through sampled points: the `[task] path = "file"` path.

use crate::{Error, Path, Sample};
use alloc::{sync::Arc, vec::Vec};
use nalgebra::SVector;

/// Most points of a [`Spline`] (its storage is sized before it is allocated).
pub const MAX_SPLINE_POINTS: usize = 1_000_000;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Knot<const N: usize> {
    t: f64,
    y: SVector<f64, N>,
    /// The second derivative at the knot.
    m: SVector<f64, N>,
}

/// The cubic spline through points (t_i, y_i) with zero velocity at both ends (clamped):
/// C² on [t_0, t_n], at rest at its ends, holding y_0 before t_0 and y_n after t_n (there
/// the acceleration steps to zero: the path is C¹ at its ends). The knots are shared
/// (cloning is cheap) and [`Path::sample`] does not allocate (a binary search for the
/// segment).
#[derive(Debug, Clone, PartialEq)]
pub struct Spline<const N: usize> {
    knots: Arc<[Knot<N>]>,
}

impl<const N: usize> Spline<N> {
    /// The spline through `points` (time s, position): 2 to [`MAX_SPLINE_POINTS`] points,
    /// times finite and strictly increasing, positions finite.
    pub fn new(points: &[(f64, SVector<f64, N>)]) -> Result<Self, Error> {
        let n = points.len();
        if !(2..=MAX_SPLINE_POINTS).contains(&n) {
            return Err(Error::SplinePoints { given: n });
        }
        for (i, (t, y)) in points.iter().enumerate() {
            if !t.is_finite() || (i > 0 && *t <= points[i - 1].0) {
                return Err(Error::WaypointTime { index: i });
            }
            if !y.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFiniteEndpoint);
            }
        }
        // The tridiagonal system of the second derivatives M_i (clamped: y'(t_0) = y'(t_n)
        // = 0), solved by the Thomas algorithm: c' and d' in place.
        let zero = SVector::<f64, N>::zeros();
        let h = |i: usize| points[i + 1].0 - points[i].0;
        let slope = |i: usize| (points[i + 1].1 - points[i].1) / h(i);
        let mut c = Vec::with_capacity(n);
        let mut d: Vec<SVector<f64, N>> = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b, cc, r) = if i == 0 {
                (0.0, 2.0 * h(0), h(0), slope(0) * 6.0)
            } else if i == n - 1 {
                (h(i - 1), 2.0 * h(i - 1), 0.0, -slope(i - 1) * 6.0)
            } else {
                (
                    h(i - 1),
                    2.0 * (h(i - 1) + h(i)),
                    h(i),
                    (slope(i) - slope(i - 1)) * 6.0,
                )
            };
            let (cp, dp) = if i == 0 {
                (0.0, zero)
            } else {
                (c[i - 1], d[i - 1])
            };
            let denom = b - a * cp;
            c.push(cc / denom);
            d.push((r - dp * a) / denom);
        }
        let mut m = d;
        for i in (0..n - 1).rev() {
            let next = m[i + 1];
            m[i] -= next * c[i];
        }
        let knots: Arc<[Knot<N>]> = points
            .iter()
            .zip(m)
            .map(|(&(t, y), m)| Knot { t, y, m })
            .collect();
        Ok(Self { knots })
    }

    /// The number of points.
    pub fn len(&self) -> usize {
        self.knots.len()
    }

    /// Always false: a spline has at least two points.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The first point's time, s.
    pub fn start_time(&self) -> f64 {
        self.knots[0].t
    }

    /// The point (t_i, y_i).
    pub fn point(&self, i: usize) -> Option<(f64, SVector<f64, N>)> {
        self.knots.get(i).map(|k| (k.t, k.y))
    }
}

impl<const N: usize> Path<N> for Spline<N> {
    fn sample(&self, t: f64) -> Sample<N> {
        let k = &self.knots;
        let n = k.len();
        let hold = |y: SVector<f64, N>| Sample {
            position: y,
            velocity: SVector::zeros(),
            acceleration: SVector::zeros(),
        };
        if t.is_nan() || t < k[0].t {
            return hold(k[0].y);
        }
        if t >= k[n - 1].t {
            return hold(k[n - 1].y);
        }
        // The segment [t_i, t_{i+1}) holding t.
        let i = k.partition_point(|p| p.t <= t).saturating_sub(1).min(n - 2);
        let (p, q) = (&k[i], &k[i + 1]);
        let h = q.t - p.t;
        let a = (q.t - t) / h;
        let b = (t - p.t) / h;
        Sample {
            position: p.y * a
                + q.y * b
                + (p.m * (a * a * a - a) + q.m * (b * b * b - b)) * (h * h / 6.0),
            velocity: (q.y - p.y) / h - p.m * ((3.0 * a * a - 1.0) * h / 6.0)
                + q.m * ((3.0 * b * b - 1.0) * h / 6.0),
            acceleration: p.m * a + q.m * b,
        }
    }

    fn duration(&self) -> f64 {
        self.knots[self.knots.len() - 1].t
    }
}
