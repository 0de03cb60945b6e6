//! The classical kinematic image-based visual servo (the ViSP-style IBVS law), driven
//! through a joint-velocity loop with gravity compensation: a baseline for AMCA.
//!
//! ```text
//! q̇_d = (α̂_λ R_φ̂ J(q))⁻¹ (ẏ_d − λ Δy) = (1/α̂_λ) J⁻¹ R_φ̂ (ẏ_d − λ Δy)   (R_φ⁻¹ = R_φ)
//! τ   = K_v (q̇_d − q̇) + ĝ(q),   ĝ(q) = Y(q, 0, 0, 0) θ̂ (the nominal gravity model)
//! V   = K̂_a⁻¹ τ
//! ```
//!
//! The image error then obeys Δẏ = −λ Δy wherever the velocity loop keeps up; unlike
//! AMCA it has no dynamic model beyond gravity and learns nothing.

use crate::baselines::{positive, torque_output};
use crate::{Error, Law, Measurement, Output, Reference, SignalSet};
use camera_model::ImageScaling;
use nalgebra::{SVector, Vector2};
use robot_model::{ArmModel, Torque};

/// The signals of [`Ibvs`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IbvsSignals {
    /// Δy = y − y_d, px.
    pub delta_y: Vector2<f64>,
    /// q̇_d = (1/α̂_λ) J⁻¹ R_φ̂ (ẏ_d − λ Δy), rad/s.
    pub q_dot_d: Vector2<f64>,
    /// ĝ(q), N·m.
    pub g_hat: Vector2<f64>,
    /// τ = K_v (q̇_d − q̇) + ĝ(q), N·m.
    pub tau: Vector2<f64>,
}

impl SignalSet for IbvsSignals {
    fn visit(&self, f: &mut dyn FnMut(&'static str, &[f64])) {
        f("delta_y", self.delta_y.as_slice());
        f("q_dot_d", self.q_dot_d.as_slice());
        f("g_hat", self.g_hat.as_slice());
        f("tau", self.tau.as_slice());
    }
}

/// The kinematic IBVS law with a joint-velocity loop (module docs). A torque-mode law with
/// an empty state.
#[derive(Debug, Clone)]
pub struct Ibvs<A: ArmModel<P, Output = Torque>, const P: usize> {
    arm: A,
    camera: ImageScaling,
    lambda: Vector2<f64>,
    k_v: Vector2<f64>,
    theta_hat: SVector<f64, P>,
    inv_k_a_hat: Vector2<f64>,
    v_max: f64,
}

impl<A: ArmModel<P, Output = Torque>, const P: usize> Ibvs<A, P> {
    /// The law with image gain λ (1/s, per axis), velocity-loop gain K_v (N·m·s/rad), the
    /// camera belief, the gravity estimate θ̂, the believed amplifier gains and the limit.
    pub fn new(
        arm: A,
        camera: ImageScaling,
        lambda: [f64; 2],
        k_v: [f64; 2],
        theta_hat: SVector<f64, P>,
        k_a_hat: [f64; 2],
        v_max: f64,
    ) -> Result<Self, Error> {
        positive(
            "ibvs_gains",
            &[
                ("lambda[0]", lambda[0]),
                ("lambda[1]", lambda[1]),
                ("k_v[0]", k_v[0]),
                ("k_v[1]", k_v[1]),
            ],
        )?;
        positive("", &[("camera.alpha_lambda", camera.alpha_lambda)])?;
        let inv_k_a_hat = torque_output(&k_a_hat, v_max, theta_hat.as_slice())?;
        Ok(Self {
            arm,
            camera,
            lambda: Vector2::from(lambda),
            k_v: Vector2::from(k_v),
            theta_hat,
            inv_k_a_hat,
            v_max,
        })
    }
}

impl<A: ArmModel<P, Output = Torque>, const P: usize> Law for Ibvs<A, P> {
    type State = ();
    type Signals = IbvsSignals;

    fn initial_state(&self) {}

    #[inline]
    fn evaluate(
        &self,
        _: &(),
        m: &Measurement,
        r: &Reference,
    ) -> Result<Output<IbvsSignals>, Error> {
        let (kin, prepared) = self
            .arm
            .kinematics(&m.q, &m.qd)
            .map_err(|source| Error::Arm { t: m.t, source })?;
        let delta_y = m.y - r.y_d;
        let y_dot_cmd = r.y_dot_d - self.lambda.component_mul(&delta_y);
        let q_dot_d = kin.j_inv * (self.camera.r_phi * y_dot_cmd) / self.camera.alpha_lambda;
        let zero = Vector2::zeros();
        let g_hat = self.arm.regressor(&prepared, &zero, &zero, &zero) * self.theta_hat;
        let tau = self.k_v.component_mul(&(q_dot_d - m.qd)) + g_hat;
        Ok(Output::saturating(
            tau.component_mul(&self.inv_k_a_hat),
            self.v_max,
            IbvsSignals {
                delta_y,
                q_dot_d,
                g_hat,
                tau,
            },
        ))
    }

    #[inline]
    fn advance(&self, _: &mut (), _: &Measurement, _: &Output<IbvsSignals>) {}

    fn parameters<'a>(&'a self, _: &'a ()) -> &'a [f64] {
        self.theta_hat.as_slice()
    }
}
