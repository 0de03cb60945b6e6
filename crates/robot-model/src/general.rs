//! The planar two-link arm with general centres of mass (spec 7, arm model
//! `two-link-general`): link i's centre of mass at (a_i, b_i) in its link frame — a_i
//! along the link (the `lci` of [`PhysicalParams`](crate::PhysicalParams)), b_i across it
//! (`bi`, positive at +90° from the link's axis) — so that the base parameters gain
//! θ9 = m2 l1 b2, θ10 = m1 b1 g0, θ11 = m2 b2 g0 and
//!
//! ```text
//! H = [ θ1 + 2(θ2 c2 − θ9 s2) ,  θ3 + θ2 c2 − θ9 s2 ;  θ3 + θ2 c2 − θ9 s2 ,  θ3 + θ4 ]
//! C = β [ −q̇2 , −(q̇1 + q̇2) ;  q̇1 , 0 ],   β = θ2 s2 + θ9 c2     (Christoffel, first kind)
//! g = [ θ5 c1 + θ6 c12 − θ10 s1 − θ11 s12 ;  θ6 c12 − θ11 s12 ]
//! D = diag(θ7, θ8)
//! ```
//!
//! With θ9 = θ10 = θ11 = 0 this is spec 1.1: the regressor's first eight columns are
//! (19)'s, exactly ([`general_regressor_trig`] builds them with [`regressor_trig`]).
//! The coupling ρ(q2) = θ2 c2 − θ9 s2 has ∂ρ/∂q2 = −β, which is all the Christoffel
//! symbols need.

use crate::arm::two_link_kinematics;
use crate::kinematics::{Geometry, Trig};
use crate::regressor::regressor_trig;
use crate::{ArmModel, Error, KinematicState, N_THETA, Plant, Torque};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};

/// Number of base parameters of the arm with general centres of mass (spec 7).
pub const N_THETA_GENERAL: usize = 11;

/// The base parameters θ ∈ R¹¹ of spec 7 (θ1 … θ8 those of spec 1.1 with lc_i² replaced
/// by lc_i² + b_i², then θ9 … θ11).
pub type ThetaGeneral = SVector<f64, N_THETA_GENERAL>;

/// The 2×11 regressor of the arm with general centres of mass.
pub type GeneralRegressor = SMatrix<f64, 2, N_THETA_GENERAL>;

/// θ ∈ R¹¹ from spec 1.1's θ ∈ R⁸ and θ9 … θ11 (zeros: the arm of spec 1.1).
pub fn general_from_theta(theta: &crate::Theta, across: &nalgebra::Vector3<f64>) -> ThetaGeneral {
    let mut th = ThetaGeneral::zeros();
    th.fixed_rows_mut::<N_THETA>(0).copy_from(theta);
    th.fixed_rows_mut::<3>(N_THETA).copy_from(across);
    th
}

/// What no physical arm with general centres of mass has, one sentence each (empty when
/// consistent): [`consistency`](crate::consistency) of θ1 … θ8 with θ2 replaced by
/// √(θ2² + θ9²) — the amplitude of H's coupling θ2 c2 − θ9 s2 over q2, and m2 l1 √(lc2² + b2²)
/// against θ1 − θ3 ≥ m2 l1² and θ3 ≥ m2 (lc2² + b2²). Like `consistency`, it does not
/// ask θ1 … θ11 to share one set of masses and lengths exactly (θ9 g0 = θ11 l1, say): an
/// identified θ never does.
#[cfg(feature = "std")]
pub fn general_consistency(theta: &ThetaGeneral) -> std::vec::Vec<std::string::String> {
    use std::format;
    if let Some(k) = theta.iter().position(|v| !v.is_finite()) {
        return std::vec![format!("θ{} = {} is not finite", k + 1, theta[k])];
    }
    let mut reduced: crate::Theta = theta.fixed_rows::<N_THETA>(0).into_owned();
    reduced[1] = theta[1].hypot(theta[8]);
    let mut out = crate::consistency(&reduced);
    if theta[8] != 0.0 {
        for w in &mut out {
            *w = format!("{w} (θ2 taken as √(θ2² + θ9²) = {:.4e})", reduced[1]);
        }
    }
    out
}

/// ρ = θ2 c2 − θ9 s2 (the coupling term of H) and β = θ2 s2 + θ9 c2 = −∂ρ/∂q2.
#[inline]
fn coupling(theta: &ThetaGeneral, t: &Trig) -> (f64, f64) {
    (
        theta[1] * t.c2 - theta[8] * t.s2,
        theta[1] * t.s2 + theta[8] * t.c2,
    )
}

/// H(q) of spec 7, kg·m².
#[inline]
pub fn general_mass_matrix(theta: &ThetaGeneral, q: &Vector2<f64>) -> Matrix2<f64> {
    general_mass_matrix_trig(theta, &Trig::new(q))
}

/// H(q) of spec 7 from precomputed [`Trig`].
#[inline]
pub fn general_mass_matrix_trig(theta: &ThetaGeneral, t: &Trig) -> Matrix2<f64> {
    let (rho, _) = coupling(theta, t);
    let h12 = theta[2] + rho;
    Matrix2::new(theta[0] + 2.0 * rho, h12, h12, theta[2] + theta[3])
}

/// C(q, q̇) of spec 7 (Christoffel symbols of the first kind), so that Ḣ − 2C is
/// skew-symmetric.
#[inline]
pub fn general_coriolis_matrix(
    theta: &ThetaGeneral,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
) -> Matrix2<f64> {
    general_coriolis_matrix_trig(theta, &Trig::new(q), qd)
}

/// C(q, q̇) of spec 7 from precomputed [`Trig`].
#[inline]
pub fn general_coriolis_matrix_trig(
    theta: &ThetaGeneral,
    t: &Trig,
    qd: &Vector2<f64>,
) -> Matrix2<f64> {
    let (_, beta) = coupling(theta, t);
    Matrix2::new(-beta * qd[1], -beta * (qd[0] + qd[1]), beta * qd[0], 0.0)
}

/// Ḣ(q, q̇) of spec 7 in closed form: −β q̇2 [2, 1; 1, 0]; equals C + Cᵀ.
#[inline]
pub fn general_mass_matrix_dot(
    theta: &ThetaGeneral,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
) -> Matrix2<f64> {
    let (_, beta) = coupling(theta, &Trig::new(q));
    let d = -beta * qd[1];
    Matrix2::new(2.0 * d, d, d, 0.0)
}

/// D = diag(θ7, θ8), N·m·s/rad.
#[inline]
pub fn general_friction_matrix(theta: &ThetaGeneral) -> Matrix2<f64> {
    Matrix2::new(theta[6], 0.0, 0.0, theta[7])
}

/// g(q) of spec 7, N·m (gravity along −y of the base frame).
#[inline]
pub fn general_gravity_torque(theta: &ThetaGeneral, q: &Vector2<f64>) -> Vector2<f64> {
    general_gravity_torque_trig(theta, &Trig::new(q))
}

/// g(q) of spec 7 from precomputed [`Trig`].
#[inline]
pub fn general_gravity_torque_trig(theta: &ThetaGeneral, t: &Trig) -> Vector2<f64> {
    let g2 = theta[5] * t.c12 - theta[10] * t.s12;
    Vector2::new(theta[4] * t.c1 - theta[9] * t.s1 + g2, g2)
}

/// Potential energy P(q) = θ5 s1 + θ10 c1 + θ6 s12 + θ11 c12, J, whose gradient is g(q).
#[inline]
pub fn general_potential_energy(theta: &ThetaGeneral, q: &Vector2<f64>) -> f64 {
    let t = Trig::new(q);
    theta[4] * t.s1 + theta[9] * t.c1 + theta[5] * t.s12 + theta[10] * t.c12
}

/// Kinetic energy ½ q̇ᵀ H(q) q̇, J.
#[inline]
pub fn general_kinetic_energy(theta: &ThetaGeneral, q: &Vector2<f64>, qd: &Vector2<f64>) -> f64 {
    0.5 * qd.dot(&(general_mass_matrix(theta, q) * qd))
}

/// Inverse dynamics H a + C(q, q̇) v + D v + g of spec 7, N·m.
#[inline]
pub fn general_inverse_dynamics(
    theta: &ThetaGeneral,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> Vector2<f64> {
    let t = Trig::new(q);
    general_mass_matrix_trig(theta, &t) * a
        + general_coriolis_matrix_trig(theta, &t, qd) * v
        + general_friction_matrix(theta) * v
        + general_gravity_torque_trig(theta, &t)
}

/// Forward dynamics of spec 7: q̈ = H⁻¹ (τ − C q̇ − D q̇ − g), rad/s²; `tau` is the net
/// joint torque (as [`crate::forward_dynamics`]). [`Error::InertiaNotPositiveDefinite`]
/// when det H ≤ 0 (non-physical parameters only).
#[inline]
pub fn general_forward_dynamics(
    theta: &ThetaGeneral,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
) -> Result<Vector2<f64>, Error> {
    general_forward_dynamics_trig(theta, &Trig::new(q), qd, tau)
}

/// [`general_forward_dynamics`] from precomputed [`Trig`].
#[inline]
pub fn general_forward_dynamics_trig(
    theta: &ThetaGeneral,
    t: &Trig,
    qd: &Vector2<f64>,
    tau: &Vector2<f64>,
) -> Result<Vector2<f64>, Error> {
    let h = general_mass_matrix_trig(theta, t);
    let (_, beta) = coupling(theta, t);
    let g = general_gravity_torque_trig(theta, t);
    // C q̇ + D q̇ + g, written out.
    let n = Vector2::new(
        -beta * (qd[1] * qd[0] + (qd[0] + qd[1]) * qd[1]) + theta[6] * qd[0] + g[0],
        beta * qd[0] * qd[0] + theta[7] * qd[1] + g[1],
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

/// The eigenvalue bounds λ_h, λ_H of H(q) over every q (Property 1) for spec 7's H.
///
/// H depends on q only through ρ = θ2 c2 − θ9 s2 = R cos(q2 + φ), R = √(θ2² + θ9²), and is
/// affine in ρ ∈ [−R, R]; as in [`crate::inertia_bounds`] the extremes are at ρ = ±R, so the
/// bounds are exact.
pub fn general_inertia_bounds(theta: &ThetaGeneral) -> (f64, f64) {
    let r = libm::hypot(theta[1], theta[8]);
    let eig = |rho: f64| {
        let a = theta[0] + 2.0 * rho;
        let b = theta[2] + rho;
        let d = theta[2] + theta[3];
        let mean = 0.5 * (a + d);
        let s = libm::sqrt(0.25 * (a - d) * (a - d) + b * b);
        let hi = mean + s;
        let lo = if hi > 0.0 {
            (a * d - b * b) / hi
        } else {
            mean - s
        };
        (lo, hi)
    };
    let (lo1, hi1) = eig(r);
    let (lo2, hi2) = eig(-r);
    (lo1.min(lo2), hi1.max(hi2))
}

/// Y(q, q̇, v, a) ∈ R^{2×11} of spec 7: Y θ = H a + C(q, q̇) v + D v + g for all arguments.
#[inline]
pub fn general_regressor(
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> GeneralRegressor {
    general_regressor_trig(&Trig::new(q), qd, v, a)
}

/// [`general_regressor`] from precomputed [`Trig`]: (19)'s eight columns, then
///
/// row 1: `[−(2a1 + a2) s2 − c2 (q̇2 v1 + (q̇1 + q̇2) v2), −s1, −s12]`;
/// row 2: `[−s2 a1 + c2 q̇1 v1, 0, −s12]`.
#[inline]
pub fn general_regressor_trig(
    t: &Trig,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> GeneralRegressor {
    let (a1, a2, v1, v2) = (a[0], a[1], v[0], v[1]);
    let mut y = GeneralRegressor::zeros();
    y.fixed_columns_mut::<N_THETA>(0)
        .copy_from(&regressor_trig(t, qd, v, a));
    y[(0, 8)] = -(2.0 * a1 + a2) * t.s2 - t.c2 * (qd[1] * v1 + (qd[0] + qd[1]) * v2);
    y[(1, 8)] = -t.s2 * a1 + t.c2 * qd[0] * v1;
    y[(0, 9)] = -t.s1;
    y[(0, 10)] = -t.s12;
    y[(1, 10)] = -t.s12;
    y
}

/// The two-link arm with general centres of mass in torque mode (arm model
/// `two-link-general`): regressor Y ∈ R^{2×11} of spec 7. Holds only the link lengths.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoLinkGeneralArm {
    /// Link lengths.
    pub geometry: Geometry,
}

impl TwoLinkGeneralArm {
    /// An arm with these link lengths.
    pub fn new(geometry: Geometry) -> Self {
        Self { geometry }
    }
}

impl ArmModel<N_THETA_GENERAL> for TwoLinkGeneralArm {
    const PARAMETERS: [crate::Parameter; N_THETA_GENERAL] = crate::GENERAL_PARAMETERS;

    type Prepared = Trig;
    type Output = Torque;

    #[inline]
    fn kinematics(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(KinematicState, Trig), Error> {
        two_link_kinematics(&self.geometry, q, qd)
    }

    #[inline]
    fn regressor(
        &self,
        t: &Trig,
        qd: &Vector2<f64>,
        v: &Vector2<f64>,
        a: &Vector2<f64>,
    ) -> GeneralRegressor {
        general_regressor_trig(t, qd, v, a)
    }

    #[inline]
    fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.geometry.forward_kinematics(q)
    }
}

/// The arm of spec 7 with its true base parameters θ ∈ R¹¹.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkGeneralPlant {
    /// The true θ (payload included).
    pub theta: ThetaGeneral,
}

impl Plant for TwoLinkGeneralPlant {
    type Configuration = Trig;

    #[inline(always)]
    fn configure(&self, q: &Vector2<f64>) -> Trig {
        Trig::new(q)
    }

    #[inline(always)]
    fn shifted(&self, at_q: &Trig, q: &Vector2<f64>, dq: &Vector2<f64>) -> Trig {
        at_q.shifted(q, dq)
    }

    #[inline(always)]
    fn acceleration(
        &self,
        configuration: &Trig,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, Error> {
        general_forward_dynamics_trig(&self.theta, configuration, qd, tau)
    }
}
