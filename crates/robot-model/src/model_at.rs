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
    PhysicalParams, Theta, coriolis_matrix, friction_matrix, gravity_torque, mass_matrix,
    mass_matrix_dot, regressor,
};
use nalgebra::{Matrix2, SMatrix, Vector2};

/// H, C, g, D, Ḣ, J, θ and Y(q, q̇, v, a) of the arm at one state (spec 1.1–1.3).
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
    /// The base parameters θ.
    pub theta: Theta,
    /// The regressor Y(q, q̇, v, a) (2 × 8).
    pub y: SMatrix<f64, 2, 8>,
    /// Y θ = H a + C v + D v + g.
    pub y_theta: Vector2<f64>,
}

impl ModelAt {
    /// Evaluates the model of the arm `params` at (q, q̇) with v (default q̇) and a (default 0).
    pub fn evaluate(
        params: &PhysicalParams,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> ModelAt {
        Self::evaluate_theta(&params.base_parameters(), &params.geometry(), q, qd, v, a)
    }

    /// [`evaluate`](Self::evaluate) of an arm given by its base parameters θ and lengths.
    pub fn evaluate_theta(
        theta: &Theta,
        geometry: &crate::Geometry,
        q: Vector2<f64>,
        qd: Vector2<f64>,
        v: Option<Vector2<f64>>,
        a: Option<Vector2<f64>>,
    ) -> ModelAt {
        let theta = *theta;
        let v = v.unwrap_or(qd);
        let a = a.unwrap_or_else(Vector2::zeros);
        let y = regressor(&q, &qd, &v, &a);
        ModelAt {
            q,
            qd,
            v,
            a,
            h: mass_matrix(&theta, &q),
            c: coriolis_matrix(&theta, &q, &qd),
            g: gravity_torque(&theta, &q),
            d: friction_matrix(&theta),
            h_dot: mass_matrix_dot(&theta, &q, &qd),
            j: geometry.jacobian(&q),
            y_theta: y * theta,
            theta,
            y,
        }
    }
}
