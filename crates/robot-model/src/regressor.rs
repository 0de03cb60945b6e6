//! The parameter-linear regressor Y of (19) and its row-decoupled voltage form (spec 2.1).

use crate::{N_THETA, Theta, Trig};
use nalgebra::{SMatrix, SVector, Vector2};

/// Number of parameters of the row-decoupled voltage-mode model (spec 2.1).
pub const N_THETA_VOLTAGE: usize = 11;

/// The 2×8 torque-mode regressor Y(q, q̇, v, a).
pub type Regressor = SMatrix<f64, 2, N_THETA>;

/// The 2×11 row-decoupled voltage-mode regressor Y_v.
pub type VoltageRegressor = SMatrix<f64, 2, N_THETA_VOLTAGE>;

/// The 11 voltage-mode parameters θ_v = K_a⁻¹-weighted, row-decoupled θ (spec 2.1).
pub type VoltageTheta = SVector<f64, N_THETA_VOLTAGE>;

/// Columns of Y that row 1 of the voltage regressor keeps (0-based: spec's 1,2,3,5,6,7).
pub const VOLTAGE_ROW1_COLUMNS: [usize; 6] = [0, 1, 2, 4, 5, 6];
/// Columns of Y that row 2 of the voltage regressor keeps (0-based: spec's 2,3,4,6,8).
pub const VOLTAGE_ROW2_COLUMNS: [usize; 5] = [1, 2, 3, 5, 7];

/// Y(q, q̇, v, a) ∈ R^{2×8} of (19): Y θ = H(q) a + C(q, q̇) v + D v + g(q) for all
/// arguments. The controller evaluates it at (q, q̇, q̇_r, q̈_r).
#[inline]
pub fn regressor(
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> Regressor {
    regressor_trig(&Trig::new(q), qd, v, a)
}

/// Y(q, q̇, v, a) from precomputed [`Trig`].
///
/// Row 1: `[a1, (2a1 + a2) c2 − s2 (q̇2 v1 + (q̇1 + q̇2) v2), a2, 0, c1, c12, v1, 0]`;
/// row 2: `[0, c2 a1 + s2 q̇1 v1, a1 + a2, a2, 0, c12, 0, v2]`.
#[inline]
pub fn regressor_trig(
    t: &Trig,
    qd: &Vector2<f64>,
    v: &Vector2<f64>,
    a: &Vector2<f64>,
) -> Regressor {
    let (a1, a2, v1, v2) = (a[0], a[1], v[0], v[1]);
    let mut y = Regressor::zeros();
    y[(0, 0)] = a1;
    y[(0, 1)] = (2.0 * a1 + a2) * t.c2 - t.s2 * (qd[1] * v1 + (qd[0] + qd[1]) * v2);
    y[(0, 2)] = a2;
    y[(0, 4)] = t.c1;
    y[(0, 5)] = t.c12;
    y[(0, 6)] = v1;
    y[(1, 1)] = t.c2 * a1 + t.s2 * qd[0] * v1;
    y[(1, 2)] = a1 + a2;
    y[(1, 3)] = a2;
    y[(1, 5)] = t.c12;
    y[(1, 7)] = v2;
    y
}

/// The row-decoupled voltage regressor Y_v ∈ R^{2×11} of spec 2.1: row 1 holds Y's
/// columns 1,2,3,5,6,7 in parameters 1–6, row 2 its columns 2,3,4,6,8 in parameters 7–11,
/// so each parameter acts on one joint only and can absorb that joint's amplifier gain.
#[inline]
pub fn voltage_regressor(y: &Regressor) -> VoltageRegressor {
    let mut yv = VoltageRegressor::zeros();
    for (k, &col) in VOLTAGE_ROW1_COLUMNS.iter().enumerate() {
        yv[(0, k)] = y[(0, col)];
    }
    for (k, &col) in VOLTAGE_ROW2_COLUMNS.iter().enumerate() {
        yv[(1, VOLTAGE_ROW1_COLUMNS.len() + k)] = y[(1, col)];
    }
    yv
}

/// The voltage-mode parameters for amplifier gains `k_a` = (k_a1, k_a2) N·m/V:
/// θ_v = [θ1, θ2, θ3, θ5, θ6, θ7]/k_a1 ++ [θ2, θ3, θ4, θ6, θ8]/k_a2, so that
/// Y_v θ_v = K_a⁻¹ Y θ for every argument of Y (the columns dropped from each row are
/// identically zero in that row).
pub fn voltage_parameters(theta: &Theta, k_a: &Vector2<f64>) -> VoltageTheta {
    let mut tv = VoltageTheta::zeros();
    for (k, &col) in VOLTAGE_ROW1_COLUMNS.iter().enumerate() {
        tv[k] = theta[col] / k_a[0];
    }
    for (k, &col) in VOLTAGE_ROW2_COLUMNS.iter().enumerate() {
        tv[VOLTAGE_ROW1_COLUMNS.len() + k] = theta[col] / k_a[1];
    }
    tv
}
