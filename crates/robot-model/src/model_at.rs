//! The arm model at one state: every matrix `amca model` prints, in one place, so that the
//! CLI and the Python bindings compute exactly the same numbers.
//!
//! ```
//! use nalgebra::Vector2;
//! let params = robot_model::PhysicalParams::default();
//! let m = robot_model::ModelAt::evaluate(&params, Vector2::new(0.3, -0.2), Vector2::new(0.1, 0.0), None, None);
//! // Y(q, q̇, v, a) θ = H a + C v + D v + g, here with v = q̇ and a = 0.
//! let rhs = m.c * m.qd + m.d * m.qd + m.g;
//! assert!((m.y_theta - rhs).norm() < 1e-12);
//! ```

use crate::{
    GeneralRegressor, N_THETA, N_THETA_GENERAL, PhysicalParams, Theta, ThetaGeneral,
    general_coriolis_matrix, general_friction_matrix, general_from_theta, general_gravity_torque,
    general_mass_matrix, general_mass_matrix_dot, general_regressor,
};
use nalgebra::{Matrix2, Vector2, Vector3};

/// H, C, g, D, Ḣ, J, θ and Y(q, q̇, v, a) of the arm at one state (spec 1.1–1.3, and 7 for
/// an arm whose centres of mass lie off the link axes).
///
/// θ and Y are held with spec 7's eleven entries; the arm of spec 1.1 has
/// [`n_theta`](Self::n_theta) = 8 and θ9 … θ11 = 0 (its H, C, g are then spec 1.1's
/// exactly). [`theta`](Self::theta) and [`y`](Self::y) give the first `n_theta`.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelAt {
    /// Joint positions, rad.
    pub q: Vector2<f64>,
    /// Joint velocities, rad/s.
    pub qd: Vector2<f64>,
    /// v of Y(q, q̇, v, a) (q̇ unless given).
    pub v: Vector2<f64>,
    /// a of Y(q, q̇, v, a) (0 unless given).
    pub a: Vector2<f64>,
    /// Inertia matrix H(q).
    pub h: Matrix2<f64>,
    /// Coriolis matrix C(q, q̇).
    pub c: Matrix2<f64>,
    /// Gravity torque g(q).
    pub g: Vector2<f64>,
    /// Viscous friction D.
    pub d: Matrix2<f64>,
    /// Ḣ(q, q̇).
    pub h_dot: Matrix2<f64>,
    /// Arm Jacobian J(q).
    pub j: Matrix2<f64>,
    /// The base parameters θ ∈ R¹¹ (θ9 … θ11 = 0 for the arm of spec 1.1).
    pub theta_general: ThetaGeneral,
    /// The regressor Y(q, q̇, v, a) (2 × 11; the first 8 columns are (19)'s).
    pub y_general: GeneralRegressor,
    /// How many of θ the arm has: 8 (spec 1.1) or 11 (spec 7).
    pub n_theta: usize,
    /// Y θ = H a + C v + D v + g.
    pub y_theta: Vector2<f64>,
}

impl ModelAt {
    /// Evaluates the model of the arm `params` at (q, q̇) with v (default q̇) and a (default
    /// 0): spec 1.1's when its centres of mass lie on the link axes (b1 = b2 = 0), spec 7's
    /// otherwise.
    pub fn evaluate(
        params: &PhysicalParams,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> ModelAt {
        if !params.has_across_offsets() {
            Self::evaluate_theta(&params.base_parameters(), &params.geometry(), q, qd, v, a)
        } else {
            Self::evaluate_general(
                &params.general_parameters(),
                &params.geometry(),
                q,
                qd,
                v,
                a,
            )
        }
    }

    /// [`evaluate`](Self::evaluate) of an arm of spec 1.1 given by its base parameters θ and
    /// lengths.
    pub fn evaluate_theta(
        theta: &Theta,
        geometry: &crate::Geometry,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> ModelAt {
        let mut m = Self::evaluate_general(
            &general_from_theta(theta, &Vector3::zeros()),
            geometry,
            q,
            qd,
            v,
            a,
        );
        m.n_theta = N_THETA;
        m
    }

    /// [`evaluate`](Self::evaluate) of an arm of spec 7 given by its base parameters
    /// θ ∈ R¹¹ and lengths.
    pub fn evaluate_general(
        theta: &ThetaGeneral,
        geometry: &crate::Geometry,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> ModelAt {
        let theta = *theta;
        let v = v.unwrap_or(qd);
        let a = a.unwrap_or_else(Vector2::zeros);
        let y = general_regressor(&q, &qd, &v, &a);
        ModelAt {
            q,
            qd,
            v,
            a,
            h: general_mass_matrix(&theta, &q),
            c: general_coriolis_matrix(&theta, &q, &qd),
            g: general_gravity_torque(&theta, &q),
            d: general_friction_matrix(&theta),
            h_dot: general_mass_matrix_dot(&theta, &q, &qd),
            j: geometry.jacobian(&q),
            y_theta: y * theta,
            theta_general: theta,
            y_general: y,
            n_theta: N_THETA_GENERAL,
        }
    }

    /// The arm's base parameters θ (8 or 11 of them).
    pub fn theta(&self) -> &[f64] {
        &self.theta_general.as_slice()[..self.n_theta]
    }

    /// Y(q, q̇, v, a)'s entry (row, column), column < [`n_theta`](Self::n_theta).
    pub fn y(&self, row: usize, column: usize) -> f64 {
        self.y_general[(row, column)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{coriolis_matrix, gravity_torque, mass_matrix, regressor};

    #[test]
    fn an_arm_on_the_link_axes_is_spec_1_1_bit_for_bit() {
        let p = PhysicalParams::default();
        let (q, qd) = (Vector2::new(0.4, 1.1), Vector2::new(-0.3, 0.7));
        let m = ModelAt::evaluate(&p, q, qd, None, Some(Vector2::new(0.2, -0.1)));
        let theta = p.base_parameters();
        assert_eq!(m.n_theta, 8);
        assert_eq!(m.theta(), theta.as_slice());
        assert_eq!(m.h, mass_matrix(&theta, &q));
        assert_eq!(m.c, coriolis_matrix(&theta, &q, &qd));
        assert_eq!(m.g, gravity_torque(&theta, &q));
        let y = regressor(&q, &qd, &qd, &Vector2::new(0.2, -0.1));
        for (i, k) in (0..2).flat_map(|i| (0..8).map(move |k| (i, k))) {
            assert_eq!(m.y(i, k), y[(i, k)]);
        }
    }

    #[test]
    fn an_arm_off_the_link_axes_has_spec_7_eleven_parameters() {
        let p = PhysicalParams {
            b1: 0.05,
            b2: -0.04,
            ..PhysicalParams::default()
        };
        let (q, qd, a) = (
            Vector2::new(0.4, 1.1),
            Vector2::new(-0.3, 0.7),
            Vector2::new(0.2, -0.1),
        );
        let m = ModelAt::evaluate(&p, q, qd, None, Some(a));
        assert_eq!(m.n_theta, 11);
        assert_eq!(m.theta(), p.general_parameters().as_slice());
        let rhs = m.h * a + m.c * qd + m.d * qd + m.g;
        assert!((m.y_theta - rhs).norm() < 1e-12, "{} {}", m.y_theta, rhs);
        // θ9 … θ11 act: the model differs from spec 1.1's.
        assert!((m.g - gravity_torque(&p.base_parameters(), &q)).norm() > 1e-3);
    }
}
