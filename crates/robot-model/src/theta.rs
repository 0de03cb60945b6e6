//! The base parameter vector θ ∈ R⁸ of the torque-mode model, the vocabulary of the
//! dynamics, the regressor and the physical parameters.

use nalgebra::SVector;

/// Number of base parameters θ of the torque-mode model (spec 1.1).
pub const N_THETA: usize = 8;

/// The base parameter vector θ ∈ R⁸ of spec 1.1 (the model is linear in it).
pub type Theta = SVector<f64, N_THETA>;
