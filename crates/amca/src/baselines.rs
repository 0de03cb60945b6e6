//! Classical baselines to compare AMCA against, on the same [`Measurement`] /
//! [`Reference`] interface.
//!
//! The adaptive baselines (Slotine–Li without the sliding terms, fixed θ̂) are
//! configurations of [`crate::Controller`] ([`crate::Config::sliding_terms`],
//! [`crate::Config::adaptive`]). This module holds the one that is a different law.

use crate::{Error, Measurement, Reference};
use camera_model::ImageScaling;
use nalgebra::{SVector, Vector2};
use robot_model::ArmModel;

/// Output of [`PdGravity::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdOutput {
    /// The amplifier command after saturation, V.
    pub volts: Vector2<f64>,
    /// Before saturation, V.
    pub volts_unsaturated: Vector2<f64>,
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
    /// Δy = y − y_d, px.
    pub delta_y: Vector2<f64>,
    /// The torque τ, N·m.
    pub tau: Vector2<f64>,
}

/// Image-based transpose-Jacobian PD with gravity compensation, the classical
/// non-adaptive fixed-camera scheme:
///
/// ```text
/// τ = −Jᵀ R_φ K_p Δy − K_v q̇ + ĝ(q),   V = K̂_a⁻¹ τ
/// ```
///
/// with ĝ(q) = Y(q, 0, 0, 0) θ̂ from a fixed estimate θ̂. It regulates toward y_d(t) (no
/// feedforward of ẏ_d, ÿ_d), so it lags a moving reference.
#[derive(Debug, Clone)]
pub struct PdGravity<A: ArmModel<P>, const P: usize> {
    arm: A,
    camera: ImageScaling,
    k_p: Vector2<f64>,
    k_v: Vector2<f64>,
    theta_hat: SVector<f64, P>,
    inv_k_a_hat: Vector2<f64>,
    v_max: f64,
}

impl<A: ArmModel<P>, const P: usize> PdGravity<A, P> {
    /// The baseline with gains K_p (N/px), K_v (N·m·s/rad), the camera belief, the
    /// gravity estimate θ̂, the believed amplifier gains and the voltage limit.
    pub fn new(
        arm: A,
        camera: ImageScaling,
        k_p: [f64; 2],
        k_v: [f64; 2],
        theta_hat: SVector<f64, P>,
        k_a_hat: [f64; 2],
        v_max: f64,
    ) -> Result<Self, Error> {
        for (name, v) in [
            ("pd_gains.k_p[0]", k_p[0]),
            ("pd_gains.k_p[1]", k_p[1]),
            ("pd_gains.k_v[0]", k_v[0]),
            ("pd_gains.k_v[1]", k_v[1]),
            ("k_a_hat[0]", k_a_hat[0]),
            ("k_a_hat[1]", k_a_hat[1]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::InvalidConfig {
                    name,
                    value: v,
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self {
            arm,
            camera,
            k_p: Vector2::from(k_p),
            k_v: Vector2::from(k_v),
            theta_hat,
            inv_k_a_hat: Vector2::new(1.0 / k_a_hat[0], 1.0 / k_a_hat[1]),
            v_max,
        })
    }

    /// The fixed estimate θ̂ used for ĝ.
    pub fn theta_hat(&self) -> &SVector<f64, P> {
        &self.theta_hat
    }

    /// One control step: the command for this instant.
    pub fn step(&mut self, m: &Measurement, r: &Reference) -> Result<PdOutput, Error> {
        let (kin, prepared) = self
            .arm
            .kinematics(&m.q, &m.qd)
            .map_err(|source| Error::Arm { t: m.t, source })?;
        let zero = Vector2::zeros();
        let g_hat = self.arm.regressor(&prepared, &zero, &zero, &zero) * self.theta_hat;
        let delta_y = m.y - r.y_d;
        let tau = -(kin.j.transpose() * (self.camera.r_phi * self.k_p.component_mul(&delta_y)))
            - self.k_v.component_mul(&m.qd)
            + g_hat;
        let volts_unsaturated = tau.component_mul(&self.inv_k_a_hat);
        let v_max = self.v_max;
        Ok(PdOutput {
            volts: volts_unsaturated.map(|v| v.clamp(-v_max, v_max)),
            volts_unsaturated,
            saturated: [
                volts_unsaturated[0].abs() > v_max,
                volts_unsaturated[1].abs() > v_max,
            ],
            delta_y,
            tau,
        })
    }
}
