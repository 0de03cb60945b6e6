//! The [`Plant`] trait: the true dynamics a simulator integrates, apart from
//! [`ArmModel`](crate::ArmModel) (what a controller knows).

use crate::{Error, Theta, Trig, forward_dynamics_trig};
use nalgebra::Vector2;

/// The true dynamics of a two-degree-of-freedom arm, (1) solved for the acceleration:
///
/// ```text
/// q̈ = H(q)⁻¹ (τ − C(q, q̇) q̇ − D q̇ − g(q))
/// ```
///
/// `Configuration` is whatever the plant precomputes from q (for the two-link arm, sines and
/// cosines). An integrator asks for it once per step with [`configure`](Self::configure)
/// and for its stages with [`shifted`](Self::shifted), which may use a series in the small
/// increment instead of new transcendentals.
pub trait Plant {
    /// Configuration-dependent terms of one q.
    type Configuration: Copy;

    /// The terms at q.
    fn configure(&self, q: &Vector2<f64>) -> Self::Configuration;

    /// The terms at q + dq, from those at q (dq is an integrator stage's increment).
    fn shifted(
        &self,
        at_q: &Self::Configuration,
        q: &Vector2<f64>,
        dq: &Vector2<f64>,
    ) -> Self::Configuration;

    /// q̈ at the configuration, velocity q̇ and joint torque τ (everything reaching the
    /// joints), rad/s²; an error when H is not positive definite.
    fn acceleration(
        &self,
        configuration: &Self::Configuration,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, Error>;
}

/// The two-link arm of spec 1.1 with its true base parameters θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkPlant {
    /// The true θ (payload included).
    pub theta: Theta,
}

impl Plant for TwoLinkPlant {
    type Configuration = Trig;

    #[inline(always)]
    fn configure(&self, q: &Vector2<f64>) -> Trig {
        Trig::new(q)
    }

    /// [`Trig::shifted`]: a few ulp from direct evaluation, far cheaper.
    #[inline(always)]
    fn shifted(&self, at_q: &Trig, q: &Vector2<f64>, dq: &Vector2<f64>) -> Trig {
        at_q.shifted(q, dq)
    }

    #[inline(always)]
    fn acceleration(
        &self,
        configuration: &Trig,
        qd: &Vector2<f64>,
        tau: &Vector2<f64>,
    ) -> Result<Vector2<f64>, Error> {
        forward_dynamics_trig(&self.theta, configuration, qd, tau)
    }
}
