//! # robot-model: the CRS A465 joints 2–3 as a planar two-link arm
//!
//! The arm of the AMCA paper (spec section 1.1) moving in a vertical plane, with its
//! dynamics
//!
//! ```text
//! H(q) q̈ + C(q, q̇) q̇ + D q̇ + g(q) = τ − τ_p = Y(q, q̇, q̇, q̈) θ − τ_p      (1), (19)
//! ```
//!
//! linear in the eight base parameters θ. Everything is a pure function of fixed-size
//! nalgebra types (`Vector2`, `Matrix2`, `SMatrix<f64, 2, 8>`): no heap, no panics, and the
//! crate builds `no_std` with its default `std` feature off (transcendentals come from
//! `libm`, so results are the same bits on every platform).
//!
//! | symbol | identifier | where |
//! |---|---|---|
//! | θ ∈ R⁸ | [`Theta`], [`PhysicalParams::base_parameters`] | spec 1.1 table |
//! | f_R(q), J(q), J̇, J⁻¹ | [`Geometry::forward_kinematics`], [`Geometry::jacobian`], [`Geometry::jacobian_dot`], [`Geometry::jacobian_inverse`] | (2) |
//! | H(q) | [`mass_matrix`] | spec 1.1 |
//! | C(q, q̇) (Christoffel) | [`coriolis_matrix`] | spec 1.1, Property 2 |
//! | Ḣ(q, q̇) | [`mass_matrix_dot`] | Property 2 |
//! | D | [`friction_matrix`] | (1) |
//! | g(q) | [`gravity_torque`] | spec 1.1 |
//! | q̈ = H⁻¹(τ − τ_p − Cq̇ − Dq̇ − g) | [`forward_dynamics`] | (1) |
//! | Y(q, q̇, v, a) | [`regressor`] | (19) |
//! | Y_v, θ_v (voltage mode) | [`voltage_regressor`], [`voltage_parameters`] | spec 2.1 |
//! | λ_h, λ_H | [`inertia_bounds`] | Property 1 |
//! | θ ∈ R¹¹, H, C, g, Y ∈ R^{2×11} with general centres of mass | [`PhysicalParams::general_parameters`], [`general_mass_matrix`], [`general_coriolis_matrix`], [`general_gravity_torque`], [`general_regressor`] | spec 7 |
//!
//! Two traits keep what the controller knows apart from what the world is:
//!
//! - [`ArmModel`] is what the controller (crate `amca`) is generic over: kinematics and a
//!   regressor, never the true parameters, and the unit of its output
//!   ([`Torque`] or [`Voltage`]). [`TwoLinkArm`] is its torque-mode implementation (P = 8),
//!   [`TwoLinkVoltageArm`] the voltage-mode one (P = 11), [`TwoLinkCoulombArm`] the
//!   torque-mode arm with learnable Coulomb friction (P = 10), [`TwoLinkGeneralArm`] the
//!   torque-mode arm with general centres of mass (P = 11, spec 7).
//! - [`Plant`] is the true dynamics a simulator integrates, q̈ from (q, q̇, τ);
//!   [`TwoLinkPlant`] holds the true θ, [`TwoLinkGeneralPlant`] the true θ ∈ R¹¹ of an
//!   arm whose centres of mass lie off the link axes.
//!
//! Angles: q1 is the shoulder angle from the base frame's horizontal x-axis, q2 the elbow
//! angle relative to link 1; gravity acts along −y.
//!
//! ## Example
//!
//! ```
//! use nalgebra::Vector2;
//! use robot_model::{PhysicalParams, forward_dynamics, gravity_torque, regressor};
//!
//! let params = PhysicalParams::default();
//! let theta = params.base_parameters();
//! let q = Vector2::new(0.5, 1.3);
//! let zero = Vector2::zeros();
//!
//! // Holding the arm still takes exactly the gravity torque …
//! let g = gravity_torque(&theta, &q);
//! let qdd = forward_dynamics(&theta, &q, &zero, &g).unwrap();
//! assert!(qdd.norm() < 1e-12);
//! // … which the regressor reproduces, linearly in θ (19).
//! let y = regressor(&q, &zero, &zero, &zero);
//! assert!((y * theta - g).norm() < 1e-12);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

mod arm;
mod coulomb;
mod dynamics;
mod error;
mod general;
mod kinematics;
mod model_at;
mod parameters;
mod params;
mod plant;
mod regressor;
mod theta;

pub use arm::{
    ArmModel, KinematicState, Torque, TwoLinkArm, TwoLinkVoltageArm, Voltage, two_link_kinematics,
};
pub use coulomb::{
    COULOMB_SIGN_WIDTH, N_THETA_COULOMB, TwoLinkCoulombArm, coulomb_parameters,
    coulomb_regressor_trig, smooth_sign,
};
pub use dynamics::{
    coriolis_matrix, coriolis_matrix_trig, forward_dynamics, forward_dynamics_trig,
    friction_matrix, gravity_torque, gravity_torque_trig, inertia_bounds, inverse_dynamics,
    kinetic_energy, mass_matrix, mass_matrix_dot, mass_matrix_trig, potential_energy,
};
pub use error::Error;
#[cfg(feature = "std")]
pub use general::general_consistency;
pub use general::{
    GeneralRegressor, N_THETA_GENERAL, ThetaGeneral, TwoLinkGeneralArm, TwoLinkGeneralPlant,
    general_coriolis_matrix, general_coriolis_matrix_trig, general_forward_dynamics,
    general_forward_dynamics_trig, general_friction_matrix, general_from_theta,
    general_gravity_torque, general_gravity_torque_trig, general_inertia_bounds,
    general_inverse_dynamics, general_kinetic_energy, general_mass_matrix, general_mass_matrix_dot,
    general_mass_matrix_trig, general_potential_energy, general_regressor, general_regressor_trig,
};
pub use kinematics::{Geometry, SINGULARITY_THRESHOLD, Trig, inverse_2x2_checked};
pub use model_at::ModelAt;
pub use parameters::{
    COULOMB_PARAMETERS, GENERAL_PARAMETERS, Parameter, THETA_PARAMETERS, VOLTAGE_PARAMETERS,
};
pub use params::PhysicalParams;
pub use plant::{Plant, TwoLinkPlant};
pub use regressor::{
    N_THETA_VOLTAGE, Regressor, VOLTAGE_ROW1_COLUMNS, VOLTAGE_ROW2_COLUMNS, VoltageRegressor,
    VoltageTheta, regressor, regressor_trig, voltage_parameters, voltage_regressor,
};
#[cfg(feature = "std")]
pub use theta::consistency;
pub use theta::{N_THETA, Theta, theta_with_payload};

/// Re-export of nalgebra 0.35, the version this crate's types (and those of `camera-model`,
/// `trajectory`, `amca` and `sim`) come from: `use robot_model::nalgebra::Vector2;` names
/// exactly these types, whichever nalgebra a dependent crate also depends on.
pub use nalgebra;
