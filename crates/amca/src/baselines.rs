//! Classical baselines to compare AMCA against, as [`Law`]s on the same [`Measurement`] /
//! [`Reference`] interface.
//!
//! The adaptive baselines (Slotine–Li without the sliding terms, fixed θ̂) are
//! configurations of [`crate::Amca`] ([`crate::Config::sliding_terms`],
//! [`crate::Config::adaptive`]). This module holds the one that is a different law.

use crate::{Error, Law, Measurement, Output, Reference, SignalSet};
use camera_model::ImageScaling;
use nalgebra::{SVector, Vector2};
use robot_model::{ArmModel, Torque};

/// Checks that every `(name, value)` of `section` is positive and finite.
pub(crate) fn positive(section: &'static str, items: &[(&'static str, f64)]) -> Result<(), Error> {
    for &(name, value) in items {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::InvalidConfig {
                section,
                name,
                value,
                reason: "must be positive and finite",
            });
        }
    }
    Ok(())
}

/// The output stage of a torque-mode law with a fixed estimate: checks K̂_a, V_max and θ̂,
/// returns K̂_a⁻¹.
pub(crate) fn torque_output(
    k_a_hat: &[f64; 2],
    v_max: f64,
    theta_hat: &[f64],
) -> Result<Vector2<f64>, Error> {
    positive(
        "",
        &[("k_a_hat[0]", k_a_hat[0]), ("k_a_hat[1]", k_a_hat[1])],
    )?;
    if v_max.is_nan() || v_max <= 0.0 {
        return Err(Error::InvalidConfig {
            section: "",
            name: "v_max",
            value: v_max,
            reason: "must be positive (or +inf for no limit)",
        });
    }
    if theta_hat.iter().any(|v| !v.is_finite()) {
        return Err(Error::InvalidConfig {
            section: "",
            name: "theta_hat0",
            value: f64::NAN,
            reason: "must be finite",
        });
    }
    Ok(Vector2::new(1.0 / k_a_hat[0], 1.0 / k_a_hat[1]))
}

/// The signals of [`PdGravity`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PdSignals {
    /// Δy = y − y_d, px.
    pub delta_y: Vector2<f64>,
    /// ĝ(q) = Y(q, 0, 0, 0) θ̂, N·m.
    pub g_hat: Vector2<f64>,
    /// The torque τ, N·m.
    pub tau: Vector2<f64>,
}

impl SignalSet for PdSignals {
    fn visit(&self, f: &mut dyn FnMut(&'static str, &[f64])) {
        f("delta_y", self.delta_y.as_slice());
        f("g_hat", self.g_hat.as_slice());
        f("tau", self.tau.as_slice());
    }
}

/// Image-based transpose-Jacobian PD with gravity compensation, the classical
/// non-adaptive fixed-camera scheme:
///
/// ```text
/// τ = −Jᵀ R_φ K_p Δy − K_v q̇ + ĝ(q),   V = K̂_a⁻¹ τ
/// ```
///
/// with ĝ(q) = Y(q, 0, 0, 0) θ̂ from a fixed estimate θ̂. It regulates toward y_d(t) (no
/// feedforward of ẏ_d, ÿ_d), so it lags a moving reference. A torque-mode law: its arm
/// model's output is [`Torque`]. Its state is empty.
#[derive(Debug, Clone)]
pub struct PdGravity<A: ArmModel<P, Output = Torque>, const P: usize> {
    arm: A,
    camera: ImageScaling,
    k_p: Vector2<f64>,
    k_v: Vector2<f64>,
    theta_hat: SVector<f64, P>,
    inv_k_a_hat: Vector2<f64>,
    v_max: f64,
}

impl<A: ArmModel<P, Output = Torque>, const P: usize> PdGravity<A, P> {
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
        positive(
            "pd_gains",
            &[
                ("k_p[0]", k_p[0]),
                ("k_p[1]", k_p[1]),
                ("k_v[0]", k_v[0]),
                ("k_v[1]", k_v[1]),
            ],
        )?;
        Ok(Self {
            arm,
            camera,
            k_p: Vector2::from(k_p),
            k_v: Vector2::from(k_v),
            theta_hat,
            inv_k_a_hat: torque_output(&k_a_hat, v_max, theta_hat.as_slice())?,
            v_max,
        })
    }

    /// The fixed estimate θ̂ used for ĝ.
    pub fn theta_hat(&self) -> &SVector<f64, P> {
        &self.theta_hat
    }
}

impl<A: ArmModel<P, Output = Torque>, const P: usize> Law for PdGravity<A, P> {
    type State = ();
    type Signals = PdSignals;

    fn initial_state(&self) {}

    /// The command for this instant.
    #[inline]
    fn evaluate(&self, _: &(), m: &Measurement, r: &Reference) -> Result<Output<PdSignals>, Error> {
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
        Ok(Output::saturating(
            volts_unsaturated,
            self.v_max,
            PdSignals {
                delta_y,
                g_hat,
                tau,
            },
        ))
    }

    #[inline]
    fn advance(&self, _: &mut (), _: &Measurement, _: &Output<PdSignals>) {}

    fn parameters<'a>(&'a self, _: &'a ()) -> &'a [f64] {
        self.theta_hat.as_slice()
    }
}
