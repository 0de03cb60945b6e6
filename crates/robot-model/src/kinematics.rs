//! Forward kinematics f_R(q), the Jacobian J(q), its derivative J̇(q, q̇) and inverse
//! (spec 1.1, equation (2)).

use crate::Error;
use nalgebra::{Matrix2, Vector2};

/// Default singularity threshold on `|det J| = l1 l2 |sin q2|`, in m².
///
/// `1e-6` m² with the A465's links (l1 l2 ≈ 0.1 m²) means `|sin q2| < 1e-5`, i.e. the
/// elbow within 0.0006° of stretched or folded; closer than that `J⁻¹` has entries above
/// 10⁵ and the law's q̇_r is meaningless, so [`Geometry::jacobian_inverse`] refuses.
pub const SINGULARITY_THRESHOLD: f64 = 1e-6;

/// sin and cos of the joint angles the two-link model needs, computed once per q.
///
/// `s1 = sin q1`, `c12 = cos(q1 + q2)`, and so on. Kinematics, dynamics and the regressor
/// all read from one `Trig` so a controller step evaluates each transcendental once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trig {
    /// sin q1
    pub s1: f64,
    /// cos q1
    pub c1: f64,
    /// sin q2
    pub s2: f64,
    /// cos q2
    pub c2: f64,
    /// sin(q1 + q2)
    pub s12: f64,
    /// cos(q1 + q2)
    pub c12: f64,
}

impl Trig {
    /// Evaluates the six terms at `q`: two `sincos` calls, and sin, cos of q1 + q2 by the
    /// angle-addition formulas (within a few ulp of a direct evaluation, and a third
    /// cheaper than one).
    #[inline]
    pub fn new(q: &Vector2<f64>) -> Self {
        let (s1, c1) = libm::sincos(q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let s12 = s1 * c2 + c1 * s2;
        let c12 = c1 * c2 - s1 * s2;
        Self {
            s1,
            c1,
            s2,
            c2,
            s12,
            c12,
        }
    }
}

/// sin δ and cos δ for |δ| ≤ [`Trig::SHIFT_LIMIT`] by their Taylor series in Horner form
/// (multiplications only); the first omitted terms, δ⁹/9! and δ⁸/8!, are below 3e-21
/// there, far under one ulp of the results.
#[inline]
fn small_sincos(d: f64) -> (f64, f64) {
    const S3: f64 = -1.0 / 6.0;
    const S5: f64 = 1.0 / 120.0;
    const S7: f64 = -1.0 / 5040.0;
    const C4: f64 = 1.0 / 24.0;
    const C6: f64 = -1.0 / 720.0;
    let d2 = d * d;
    let s = d + d * d2 * (S3 + d2 * (S5 + d2 * S7));
    let c = 1.0 + d2 * (-0.5 + d2 * (C4 + d2 * C6));
    (s, c)
}

impl Trig {
    /// Largest joint increment |δ_i| (rad) that [`shifted`](Self::shifted) handles by
    /// series; larger ones fall back to [`Trig::new`].
    pub const SHIFT_LIMIT: f64 = 1e-2;

    /// The terms at `q + dq` from those at `q`, by angle addition with sin, cos of the small
    /// increments from their series: what an integrator needs at its intermediate stages,
    /// at a fraction of the cost of [`Trig::new`]. Agrees with `Trig::new(q + dq)` to a few
    /// ulp (tested); falls back to it when an increment exceeds [`Self::SHIFT_LIMIT`].
    #[inline]
    pub fn shifted(&self, q: &Vector2<f64>, dq: &Vector2<f64>) -> Self {
        if dq[0].abs() > Self::SHIFT_LIMIT || dq[1].abs() > Self::SHIFT_LIMIT {
            return Self::new(&(q + dq));
        }
        let (sd1, cd1) = small_sincos(dq[0]);
        let (sd2, cd2) = small_sincos(dq[1]);
        let s1 = self.s1 * cd1 + self.c1 * sd1;
        let c1 = self.c1 * cd1 - self.s1 * sd1;
        let s2 = self.s2 * cd2 + self.c2 * sd2;
        let c2 = self.c2 * cd2 - self.s2 * sd2;
        Self {
            s1,
            c1,
            s2,
            c2,
            s12: s1 * c2 + c1 * s2,
            c12: c1 * c2 - s1 * s2,
        }
    }
}

/// The link lengths of the planar two-link arm: all that kinematics needs, and all of the
/// arm a controller is allowed to know besides the regressor's structure.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Geometry {
    /// Link 1 length, m.
    pub l1: f64,
    /// Link 2 length (to the target centroid), m.
    pub l2: f64,
}

impl Geometry {
    /// x_R = f_R(q) of (2): the target centroid in the base frame, m.
    #[inline]
    pub fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.forward_kinematics_trig(&Trig::new(q))
    }

    /// f_R(q) from precomputed [`Trig`].
    #[inline]
    pub fn forward_kinematics_trig(&self, t: &Trig) -> Vector2<f64> {
        Vector2::new(
            self.l1 * t.c1 + self.l2 * t.c12,
            self.l1 * t.s1 + self.l2 * t.s12,
        )
    }

    /// J(q) = ∂f_R/∂q (spec 1.1), m/rad.
    #[inline]
    pub fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        self.jacobian_trig(&Trig::new(q))
    }

    /// J(q) from precomputed [`Trig`].
    #[inline]
    pub fn jacobian_trig(&self, t: &Trig) -> Matrix2<f64> {
        let (l1, l2) = (self.l1, self.l2);
        Matrix2::new(
            -l1 * t.s1 - l2 * t.s12,
            -l2 * t.s12,
            l1 * t.c1 + l2 * t.c12,
            l2 * t.c12,
        )
    }

    /// J̇(q, q̇) = d/dt J(q(t)), m/(rad·s).
    #[inline]
    pub fn jacobian_dot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
        self.jacobian_dot_trig(&Trig::new(q), qd)
    }

    /// J̇(q, q̇) from precomputed [`Trig`].
    #[inline]
    pub fn jacobian_dot_trig(&self, t: &Trig, qd: &Vector2<f64>) -> Matrix2<f64> {
        let (l1, l2) = (self.l1, self.l2);
        let w12 = qd[0] + qd[1];
        Matrix2::new(
            -l1 * t.c1 * qd[0] - l2 * t.c12 * w12,
            -l2 * t.c12 * w12,
            -l1 * t.s1 * qd[0] - l2 * t.s12 * w12,
            -l2 * t.s12 * w12,
        )
    }

    /// det J(q) = l1 l2 sin q2, m².
    #[inline]
    pub fn jacobian_det(&self, q: &Vector2<f64>) -> f64 {
        self.l1 * self.l2 * libm::sin(q[1])
    }

    /// J⁻¹(q), or [`Error::Singular`] when `|det J|` is below [`SINGULARITY_THRESHOLD`].
    #[inline]
    pub fn jacobian_inverse(&self, q: &Vector2<f64>) -> Result<Matrix2<f64>, Error> {
        inverse_2x2_checked(&self.jacobian(q), SINGULARITY_THRESHOLD)
    }
}

/// Closed-form inverse of a 2×2 Jacobian; [`Error::Singular`] when `|det|` is below
/// `threshold` or not finite.
#[inline]
pub fn inverse_2x2_checked(j: &Matrix2<f64>, threshold: f64) -> Result<Matrix2<f64>, Error> {
    let det = j[(0, 0)] * j[(1, 1)] - j[(0, 1)] * j[(1, 0)];
    if det.abs() < threshold || !det.is_finite() {
        return Err(Error::Singular { det, threshold });
    }
    let inv = 1.0 / det;
    Ok(Matrix2::new(
        j[(1, 1)] * inv,
        -j[(0, 1)] * inv,
        -j[(1, 0)] * inv,
        j[(0, 0)] * inv,
    ))
}
