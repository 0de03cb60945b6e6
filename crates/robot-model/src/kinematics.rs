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
    /// Evaluates the six terms at `q` (three `sincos` calls).
    #[inline]
    pub fn new(q: &Vector2<f64>) -> Self {
        let (s1, c1) = libm::sincos(q[0]);
        let (s2, c2) = libm::sincos(q[1]);
        let (s12, c12) = libm::sincos(q[0] + q[1]);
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

impl Default for Geometry {
    fn default() -> Self {
        crate::PhysicalParams::default().geometry()
    }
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
