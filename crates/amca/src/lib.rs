//! # amca: the AMCA adaptive 2D visual-servoing controller
//!
//! The control law of Rivera, Bueno-López and Arteaga, "AMCA Adaptive Control for 2D
//! Visual Servoing" (spec section 2): a planar arm seen by a fixed camera is driven so that
//! the image feature y follows a desired path y_d, while the arm's dynamic parameters θ
//! are learnt on line. With Δy = y − y_d:
//!
//! ```text
//! s   = Δẏ + Λ_y Δy                 (10)     s_d = s(0) e^{−kt}            (12)
//! s1  = s − s_d                     (11)     σ̇   = K_β s1 + sign(s1)       (13)–(15)
//! ẏ_r = ẏ_d − Λ_y Δy + s_d − K_γ σ  (9)      ÿ_r = ÿ_d − Λ_y Δẏ − k s_d − K_γ σ̇   (21)
//! s_y = ẏ − ẏ_r                     (17)     q̇_r = (1/α_λ) J⁻¹ R_φ ẏ_r     (20)
//! q̈_r = (1/α_λ)[J⁻¹ R_φ ÿ_r − J⁻¹ J̇ J⁻¹ R_φ ẏ_r]                          (20)
//! s_r = (1/α_λ) J⁻¹ R_φ s_y         (16)
//! τ   = −K_p Jᵀ R_φ s_y + Y(q, q̇, q̇_r, q̈_r) θ̂                             (22)
//! θ̂̇   = −Γ Yᵀ s_r                                                         (23)
//! ```
//!
//! A control law is a [`Law`]: immutable configuration, with its state a value the caller
//! owns (Drake's `Context` pattern). [`Law::evaluate`] is pure and sans-IO in the manner of
//! quinn-proto — no clock, no I/O, no allocation: the caller passes a [`Measurement`]
//! (t, q, q̇, the latest y) and a [`Reference`] (y_d, ẏ_d, ÿ_d) and gets an [`Output`]: the
//! volts to apply and every intermediate signal; [`Law::advance`] moves the state on over
//! one control period. [`Controller`] pairs a law with its state for hardware, and
//! [`Servo`] adds the desired path ([`Task`]); the simulator owns the state itself (and,
//! for laws that are [`ContinuousLaw`]s, may integrate it with the plant).
//!
//! [`Amca`] is the paper's law; [`baselines::PdGravity`] and [`ibvs::Ibvs`] (the
//! classical kinematic image-based visual servo) are classical alternatives. Both are
//! generic over [`robot_model::ArmModel`], so they see only kinematics and the regressor's
//! structure — never the true parameters — and take the camera belief
//! ([`camera_model::ImageScaling`]), never the true camera.
//!
//! | symbol | identifier |
//! |---|---|
//! | k, K_γ, Λ_y, Γ, K_p, K_β | fields of [`Gains`] |
//! | σ, θ̂, s(0) | fields of [`State`] |
//! | Δy, s, s_d, s1, σ̇, ẏ_r, ÿ_r, s_y, q̇_r, q̈_r, s_r, θ̂̇ | fields of [`Signals`] |
//! | τ = K_a sat(V), torque/voltage mode | [`Actuation`] of the arm model's output, [`Output::volts`] |
//!
//! The output mode belongs to the arm model: [`robot_model::TwoLinkArm`] (P = 8) is torque
//! mode, V = K̂_a⁻¹ τ; [`robot_model::TwoLinkVoltageArm`] (P = 11) voltage mode.
//! The crate builds `no_std` with its `std` feature off.
//!
//! ## Example: one step at rest on the reference task
//!
//! ```
//! use amca::{Amca, Config, Controller, Measurement, Reference};
//! use camera_model::CameraParams;
//! use nalgebra::{SVector, Vector2};
//! use robot_model::TwoLinkArm;
//!
//! let camera = CameraParams::default().validate().unwrap();
//! let arm = TwoLinkArm::default();
//! let law = Amca::new(arm, Config::default(), SVector::<f64, 8>::zeros()).unwrap();
//! let mut ctl = Controller::new(law);
//! let q = Vector2::new(0.5, 1.3);
//! let y = camera.project(&arm.geometry.forward_kinematics(&q));
//! let m = Measurement { t: 0.0, q, qd: Vector2::zeros(), y, frame_time: 0.0 };
//! let r = Reference { y_d: y, y_dot_d: Vector2::zeros(), y_ddot_d: Vector2::zeros() };
//! let out = ctl.step(&m, &r).unwrap();
//! // At rest on the path with θ̂ = 0 the first command is zero: s(0) = 0 and s1 = 0.
//! assert_eq!(out.volts, Vector2::zeros());
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

pub mod baselines;
mod controller;
mod error;
mod gains;
pub mod ibvs;
mod law;

pub use controller::{
    Actuation, Amca, Config, HISTORY, SigmaTheta, SignFunction, Signals, State, VelocitySource,
};
pub use error::Error;
pub use gains::Gains;
pub use law::{
    ContinuousLaw, Controller, Integrable, Law, Measurement, Output, Reference, Servo, ServoOutput,
    SignalSet, Task,
};

/// The torque-mode AMCA law of the two-link arm (P = 8).
pub type TorqueAmca = Amca<robot_model::TwoLinkArm, { robot_model::N_THETA }>;
/// The voltage-mode AMCA law of the two-link arm (P = 11).
pub type VoltageAmca = Amca<robot_model::TwoLinkVoltageArm, { robot_model::N_THETA_VOLTAGE }>;
/// The torque-mode AMCA controller (law and state) of the two-link arm.
pub type TorqueController = Controller<TorqueAmca>;
/// The voltage-mode AMCA controller (law and state) of the two-link arm.
pub type VoltageController = Controller<VoltageAmca>;
