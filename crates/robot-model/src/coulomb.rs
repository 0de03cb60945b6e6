//! The two-link arm with Coulomb friction the controller can learn: the regressor of (19)
//! extended by two columns, so that
//!
//! ```text
//! Y_c(q, q̇, v, a) θ_c = H(q) a + C(q, q̇) v + D v + g(q) + F_c sgn_ε(v),
//! θ_c = [θ1 … θ8, F_c1, F_c2] ∈ R¹⁰,   sgn_ε(v) = tanh(v / ε)  (ε = 0: sign(v))
//! ```
//!
//! Evaluated at v = q̇ (the plant's own velocity) and ε → 0 it is the dynamics of an arm
//! with Coulomb friction F_c sign(q̇) at each joint; in the law, v = q̇_r. The smooth sign
//! keeps the command continuous where q̇_r changes sign (the start and end of a move).

use crate::arm::two_link_kinematics;
use crate::kinematics::{Geometry, Trig};
use crate::regressor::regressor_trig;
use crate::{ArmModel, Error, KinematicState, Theta, Torque};
use nalgebra::{SMatrix, SVector, Vector2};

/// Number of parameters of the two-link model with Coulomb friction.
pub const N_THETA_COULOMB: usize = 10;

/// The default width ε of the smooth sign tanh(v/ε), rad/s: 1 % of the reference task's
/// peak joint speed (about 1 rad/s), so the friction estimate acts at full strength over
/// nearly the whole move.
pub const COULOMB_SIGN_WIDTH: f64 = 0.01;

/// sgn_ε(x) = tanh(x/ε); sign(x) (with sign(0) = 0) for ε = 0.
#[inline]
pub fn smooth_sign(x: f64, width: f64) -> f64 {
    if width > 0.0 {
        libm::tanh(x / width)
    } else if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// θ_c = [θ, F_c1, F_c2].
pub fn coulomb_parameters(theta: &Theta, f_c: &Vector2<f64>) -> SVector<f64, N_THETA_COULOMB> {
    let mut th = SVector::<f64, N_THETA_COULOMB>::zeros();
    th.fixed_rows_mut::<8>(0).copy_from(theta);
    th[8] = f_c[0];
    th[9] = f_c[1];
    th
}

/// Y_c(q, q̇, v, a) ∈ R^{2×10} from precomputed [`Trig`]: (19)'s columns, then
/// diag(sgn_ε(v1), sgn_ε(v2)).
#[inline]
pub fn coulomb_regressor_trig(
    t: &Trig,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
    width: f64,
) -> SMatrix<f64, 2, N_THETA_COULOMB> {
    let y = regressor_trig(t, qd, v, a);
    let mut yc = SMatrix::<f64, 2, N_THETA_COULOMB>::zeros();
    yc.fixed_columns_mut::<8>(0).copy_from(&y);
    yc[(0, 8)] = smooth_sign(v[0], width);
    yc[(1, 9)] = smooth_sign(v[1], width);
    yc
}

/// The two-link arm in torque mode with learnable Coulomb friction: regressor
/// Y_c ∈ R^{2×10}. Like [`crate::TwoLinkArm`] it holds only what the controller may know:
/// the link lengths and the smooth sign's width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkCoulombArm {
    /// Link lengths.
    pub geometry: Geometry,
    /// ε of sgn_ε, rad/s (0: the discontinuous sign).
    pub sign_width: f64,
}

impl TwoLinkCoulombArm {
    /// An arm with these link lengths and the default sign width.
    pub fn new(geometry: Geometry) -> Self {
        Self {
            geometry,
            sign_width: COULOMB_SIGN_WIDTH,
        }
    }
}

impl Default for TwoLinkCoulombArm {
    fn default() -> Self {
        Self::new(Geometry::default())
    }
}

impl ArmModel<N_THETA_COULOMB> for TwoLinkCoulombArm {
    const PARAMETERS: [crate::Parameter; N_THETA_COULOMB] = crate::COULOMB_PARAMETERS;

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
    ) -> SMatrix<f64, 2, N_THETA_COULOMB> {
        coulomb_regressor_trig(t, qd, v, a, self.sign_width)
    }

    #[inline]
    fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.geometry.forward_kinematics(q)
    }
}
