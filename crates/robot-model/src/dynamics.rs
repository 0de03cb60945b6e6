//! H(q), C(q, q̇), D, g(q), Ḣ(q, q̇) and the forward dynamics of (1), all as functions of
//! the base parameters θ (spec 1.1).
//!
//! ```text
//! H = [ θ1 + 2θ2 cos q2 ,  θ3 + θ2 cos q2 ;  θ3 + θ2 cos q2 ,  θ3 + θ4 ]
//! C = θ2 sin q2 [ −q̇2 , −(q̇1 + q̇2) ;  q̇1 , 0 ]
//! g = [ θ5 cos q1 + θ6 cos(q1+q2) ;  θ6 cos(q1+q2) ]
//! D = diag(θ7, θ8)
//! ```

use crate::{Error, Theta, Trig};
use nalgebra::{Matrix2, Vector2};

/// H(q), the inertia matrix (spec 1.1), kg·m².
#[inline]
pub fn mass_matrix(theta: &Theta, q: &Vector2<f64>) -> Matrix2<f64> {
    mass_matrix_trig(theta, &Trig::new(q))
}

/// H(q) from precomputed [`Trig`].
#[inline]
pub fn mass_matrix_trig(theta: &Theta, t: &Trig) -> Matrix2<f64> {
    let h12 = theta[2] + theta[1] * t.c2;
    Matrix2::new(
        theta[0] + 2.0 * theta[1] * t.c2,
        h12,
        h12,
        theta[2] + theta[3],
    )
}

/// C(q, q̇) built from the Christoffel symbols of the first kind (spec 1.1), so that
/// Ḣ − 2C is skew-symmetric (Property 2).
#[inline]
pub fn coriolis_matrix(theta: &Theta, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    coriolis_matrix_trig(theta, &Trig::new(q), qd)
}

/// C(q, q̇) from precomputed [`Trig`].
#[inline]
pub fn coriolis_matrix_trig(theta: &Theta, t: &Trig, qd: &Vector2<f64>) -> Matrix2<f64> {
    let h = theta[1] * t.s2;
    Matrix2::new(-h * qd[1], -h * (qd[0] + qd[1]), h * qd[0], 0.0)
}

/// Ḣ(q, q̇) = d/dt H(q(t)) in closed form; equals C + Cᵀ (Property 2).
#[inline]
pub fn mass_matrix_dot(theta: &Theta, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
    let d = -theta[1] * libm::sin(q[1]) * qd[1];
    Matrix2::new(2.0 * d, d, d, 0.0)
}

/// D = diag(θ7, θ8), the viscous friction matrix, N·m·s/rad.
#[inline]
pub fn friction_matrix(theta: &Theta) -> Matrix2<f64> {
    Matrix2::new(theta[6], 0.0, 0.0, theta[7])
}

/// g(q), the gravity torque (spec 1.1), N·m. Gravity acts along −y of the base frame.
#[inline]
pub fn gravity_torque(theta: &Theta, q: &Vector2<f64>) -> Vector2<f64> {
    gravity_torque_trig(theta, &Trig::new(q))
}

/// g(q) from precomputed [`Trig`].
#[inline]
pub fn gravity_torque_trig(theta: &Theta, t: &Trig) -> Vector2<f64> {
    let g2 = theta[5] * t.c12;
    Vector2::new(theta[4] * t.c1 + g2, g2)
}

/// Potential energy P(q) = θ5 sin q1 + θ6 sin(q1 + q2), J, whose gradient is g(q).
#[inline]
pub fn potential_energy(theta: &Theta, q: &Vector2<f64>) -> f64 {
    theta[4] * libm::sin(q[0]) + theta[5] * libm::sin(q[0] + q[1])
}

/// Kinetic energy ½ q̇ᵀ H(q) q̇, J.
#[inline]
pub fn kinetic_energy(theta: &Theta, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
    0.5 * qd.dot(&(mass_matrix(theta, q) * qd))
}

/// Forward dynamics of (1): q̈ = H⁻¹ (τ − τ_p − C q̇ − D q̇ − g), rad/s².
///
/// `tau` is the net joint torque τ − τ_p (N·m): the caller subtracts the external
/// perturbation of (1) (the simulator adds its disturbance torques, i.e. −τ_p). Uses the
/// closed-form 2×2 inverse; [`Error::InertiaNotPositiveDefinite`] when det H ≤ 0, which
/// only non-physical parameters produce.
#[inline]
pub fn forward_dynamics(
    theta: &Theta,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
) -> Result<Vector2<f64>, Error> {
    forward_dynamics_trig(theta, &Trig::new(q), qd, tau)
}

/// [`forward_dynamics`] from precomputed [`Trig`] (an integrator shares it between stages
/// with [`Trig::shifted`]).
#[inline]
pub fn forward_dynamics_trig(
    theta: &Theta,
    t: &Trig,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
) -> Result<Vector2<f64>, Error> {
    let t = *t;
    let h = mass_matrix_trig(theta, &t);
    // C q̇ + D q̇ + g, written out (C from the Christoffel form above).
    let hs = theta[1] * t.s2;
    let g = gravity_torque_trig(theta, &t);
    let n = Vector2::new(
        -hs * (qd[1] * qd[0] + (qd[0] + qd[1]) * qd[1]) + theta[6] * qd[0] + g[0],
        hs * qd[0] * qd[0] + theta[7] * qd[1] + g[1],
    );
    let rhs = tau - n;
    let det = h[(0, 0)] * h[(1, 1)] - h[(0, 1)] * h[(1, 0)];
    if det <= 0.0 || !det.is_finite() {
        return Err(Error::InertiaNotPositiveDefinite { det });
    }
    let inv = 1.0 / det;
    Ok(Vector2::new(
        (h[(1, 1)] * rhs[0] - h[(0, 1)] * rhs[1]) * inv,
        (h[(0, 0)] * rhs[1] - h[(1, 0)] * rhs[0]) * inv,
    ))
}

/// Inverse dynamics H a + C(q, q̇) v + D v + g, N·m — the right-hand side of (19).
#[inline]
pub fn inverse_dynamics(
    theta: &Theta,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> Vector2<f64> {
    let t = Trig::new(q);
    mass_matrix_trig(theta, &t) * a
        + coriolis_matrix_trig(theta, &t, qd) * v
        + friction_matrix(theta) * v
        + gravity_torque_trig(theta, &t)
}

/// The eigenvalue bounds λ_h, λ_H of Property 1: λ_h ‖x‖² ≤ xᵀ H(q) x ≤ λ_H ‖x‖² for all q.
///
/// H depends on q only through c = cos q2 and is affine in it, H = A + c B; λ_min of an
/// affine symmetric family is concave in c and λ_max convex, so both extremes over
/// c ∈ [−1, 1] are reached at c = ±1 and the bounds are exact, not sampled.
/// For the default parameters λ_h ≈ 0.1927 and λ_H ≈ 1.2818 kg·m² (both at q2 = 0).
pub fn inertia_bounds(theta: &Theta) -> (f64, f64) {
    let eig = |c: f64| {
        let a = theta[0] + 2.0 * theta[1] * c;
        let b = theta[2] + theta[1] * c;
        let d = theta[2] + theta[3];
        let mean = 0.5 * (a + d);
        let r = libm::sqrt(0.25 * (a - d) * (a - d) + b * b);
        let hi = mean + r;
        // λ_min = det / λ_max: mean − r cancels catastrophically when one diagonal entry
        // dwarfs the other (an inertia of 1e16 beside 0.2 would read as 0 or below).
        let lo = if hi > 0.0 {
            (a * d - b * b) / hi
        } else {
            mean - r
        };
        (lo, hi)
    };
    let (lo1, hi1) = eig(1.0);
    let (lo2, hi2) = eig(-1.0);
    (lo1.min(lo2), hi1.max(hi2))
}
