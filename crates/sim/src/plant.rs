//! The true plant: the arm's dynamics ([`robot_model::Plant`]), the amplifiers
//! (τ = K_a sat(V)) and the disturbances, integrated by the one RK4 of the workspace.

use crate::SimError;
use amca::Integrable;
use nalgebra::Vector2;
use robot_model::{
    PhysicalParams, Plant, Theta, ThetaGeneral, Trig, TwoLinkGeneralPlant, TwoLinkPlant,
};
use serde::{Deserialize, Serialize};

/// The joint state (q, q̇) of the true arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// q, rad.
    pub q: Vector2<f64>,
    /// q̇, rad/s.
    pub qd: Vector2<f64>,
}

impl Integrable for JointState {
    #[inline(always)]
    fn scaled(&self, s: f64) -> Self {
        Self {
            q: self.q * s,
            qd: self.qd * s,
        }
    }

    #[inline(always)]
    fn add_scaled(&self, k: &Self, s: f64) -> Self {
        Self {
            q: self.q + k.q * s,
            qd: self.qd + k.qd * s,
        }
    }

    #[inline(always)]
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        Self {
            q: k1.q + k2.q * 2.0 + k3.q * 2.0 + k4.q,
            qd: k1.qd + k2.qd * 2.0 + k3.qd * 2.0 + k4.qd,
        }
    }
}

/// The rate of a state at an integrator stage: `rate(t, delta)` is ẋ at x + delta
/// (`None` at the first stage, where delta = 0), so it may reuse what it computed at x
/// (the plant's sines and cosines, shifted by a series in delta). Closures implement it.
pub trait StageRate<X> {
    /// Why the rate could not be evaluated.
    type Error;
    /// ẋ at time `t` and state x + delta.
    fn rate(&mut self, t: f64, delta: Option<&X>) -> Result<X, Self::Error>;
}

impl<X, E, F: FnMut(f64, Option<&X>) -> Result<X, E>> StageRate<X> for F {
    type Error = E;
    #[inline(always)]
    fn rate(&mut self, t: f64, delta: Option<&X>) -> Result<X, E> {
        self(t, delta)
    }
}

/// One classical fourth-order Runge–Kutta step of x over [t, t + dt], the one RK4 of the
/// workspace (plant alone, or plant and controller state together).
#[inline(always)]
pub fn rk4<X: Integrable, R: StageRate<X>>(
    x: &X,
    t: f64,
    dt: f64,
    f: &mut R,
) -> Result<X, R::Error> {
    let k1 = f.rate(t, None)?;
    let k2 = f.rate(t + 0.5 * dt, Some(&k1.scaled(0.5 * dt)))?;
    let k3 = f.rate(t + 0.5 * dt, Some(&k2.scaled(0.5 * dt)))?;
    let k4 = f.rate(t + dt, Some(&k3.scaled(dt)))?;
    Ok(x.add_scaled(&X::rk4_sum(&k1, &k2, &k3, &k4), dt / 6.0))
}

/// The plant's rate under a held command, from a step's base state (a type, not a closure,
/// so that its four stages inline: as a closure it was left out of line, costing 28 % more
/// instructions per run). Generic over the arm's dynamics, chosen once per control period.
struct PlantStage<'a, P> {
    plant: &'a TruePlant,
    arm: &'a P,
    base: JointState,
    at_base: Trig,
    volts: &'a Vector2<f64>,
}

impl<P: Plant<Configuration = Trig>> StageRate<JointState> for PlantStage<'_, P> {
    type Error = SimError;
    #[inline(always)]
    fn rate(&mut self, t: f64, delta: Option<&JointState>) -> Result<JointState, SimError> {
        self.plant
            .stage_rate_of(self.arm, &self.base, &self.at_base, delta, self.volts, t)
    }
}

/// The true arm's dynamics: spec 1.1's two-link arm, or spec 7's with its centres of mass
/// off the link axes. Both configure by [`Trig`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrueArm {
    /// Centres of mass on the link axes (spec 1.1, θ ∈ R⁸).
    TwoLink(TwoLinkPlant),
    /// General centres of mass (spec 7, θ ∈ R¹¹).
    General(TwoLinkGeneralPlant),
}

impl From<TwoLinkPlant> for TrueArm {
    fn from(p: TwoLinkPlant) -> Self {
        TrueArm::TwoLink(p)
    }
}

impl From<TwoLinkGeneralPlant> for TrueArm {
    fn from(p: TwoLinkGeneralPlant) -> Self {
        TrueArm::General(p)
    }
}

impl TrueArm {
    /// The dynamics of the arm `p`: spec 1.1's when both centres of mass lie on their link
    /// axes (b1 = b2 = 0: such an arm integrates exactly as it always has), spec 7's
    /// otherwise.
    pub fn of(p: &PhysicalParams) -> Self {
        if p.has_across_offsets() {
            TrueArm::General(TwoLinkGeneralPlant {
                theta: p.general_parameters(),
            })
        } else {
            TrueArm::TwoLink(TwoLinkPlant {
                theta: p.base_parameters(),
            })
        }
    }

    /// The arm of base parameters θ ∈ R¹¹ (spec 7): spec 1.1's dynamics when θ9 = θ10 =
    /// θ11 = 0 (as [`TrueArm::of`] chooses for centres of mass on the link axes), spec 7's
    /// otherwise.
    pub fn from_theta(theta: &ThetaGeneral) -> Self {
        if theta.fixed_rows::<3>(8).iter().all(|v| *v == 0.0) {
            TrueArm::TwoLink(TwoLinkPlant {
                theta: theta.fixed_rows::<8>(0).into_owned(),
            })
        } else {
            TrueArm::General(TwoLinkGeneralPlant { theta: *theta })
        }
    }

    /// θ ∈ R¹¹ of spec 7 (θ9 … θ11 = 0 for spec 1.1's arm).
    pub fn general_theta(&self) -> ThetaGeneral {
        match self {
            TrueArm::TwoLink(a) => robot_model::general_from_theta(&a.theta, &Default::default()),
            TrueArm::General(a) => a.theta,
        }
    }

    /// θ1 … θ8 (of spec 7 with general centres of mass).
    pub fn theta(&self) -> Theta {
        match self {
            TrueArm::TwoLink(a) => a.theta,
            TrueArm::General(a) => a.theta.fixed_rows::<8>(0).into_owned(),
        }
    }

    /// H(q) of the true arm from the sines and cosines of q, kg·m².
    #[inline(always)]
    pub fn mass_matrix_trig(&self, t: &Trig) -> nalgebra::Matrix2<f64> {
        match self {
            TrueArm::TwoLink(a) => robot_model::mass_matrix_trig(&a.theta, t),
            TrueArm::General(a) => robot_model::general_mass_matrix_trig(&a.theta, t),
        }
    }
}

/// Which scheme advances the plant under a held command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// [`rk4`].
    Rk4,
    /// Explicit Euler (for studies of the discretisation only).
    Euler,
}

/// The disturbance torques the plant receives (a scenario's `[disturbance]`): added to the motor torque (the negative of τ_p in (1)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct DisturbanceSection {
    /// Constant torque, N·m.
    pub constant: [f64; 2],
    /// Amplitude of a sinusoidal torque, N·m.
    pub sine_amplitude: [f64; 2],
    /// Its frequency, Hz.
    pub sine_frequency: f64,
    /// Unmodelled Coulomb friction levels F_c, N·m: adds −F_c sign(q̇).
    pub coulomb: [f64; 2],
}

/// The true plant of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruePlant {
    arm: TrueArm,
    /// θ1 … θ8 of the arm (kept for [`theta`](Self::theta)'s reference).
    theta: Theta,
    k_a: Vector2<f64>,
    disturbance: DisturbanceSection,
}

impl TruePlant {
    /// The arm with true θ (a [`TwoLinkPlant`], a [`TwoLinkGeneralPlant`] or a [`TrueArm`]),
    /// true amplifier gains K_a and disturbances.
    pub fn new(
        arm: impl Into<TrueArm>,
        k_a: Vector2<f64>,
        disturbance: DisturbanceSection,
    ) -> Self {
        let arm = arm.into();
        Self {
            theta: arm.theta(),
            arm,
            k_a,
            disturbance,
        }
    }

    /// The true base parameters θ1 … θ8 (of spec 7 when the arm's centres of mass lie off
    /// the link axes: then [`general_theta`](Self::general_theta) has the rest).
    pub fn theta(&self) -> &robot_model::Theta {
        &self.theta
    }

    /// The true base parameters θ ∈ R¹¹ of spec 7 (θ9 … θ11 = 0 on the link axes).
    pub fn general_theta(&self) -> ThetaGeneral {
        self.arm.general_theta()
    }

    /// The true arm's dynamics.
    pub fn arm(&self) -> &TrueArm {
        &self.arm
    }

    /// The true H(q) from the sines and cosines of q, kg·m².
    #[inline(always)]
    pub fn mass_matrix_trig(&self, t: &Trig) -> nalgebra::Matrix2<f64> {
        self.arm.mass_matrix_trig(t)
    }

    /// The true amplifier gains K_a, N·m/V.
    pub fn k_a(&self) -> Vector2<f64> {
        self.k_a
    }

    /// The Coulomb friction levels F_c of the disturbance, N·m.
    pub fn coulomb(&self) -> Vector2<f64> {
        Vector2::from(self.disturbance.coulomb)
    }

    /// The torque reaching the joints: K_a sat(V) (V already saturated) plus the
    /// disturbances at time t and velocity q̇ (constant, sinusoidal, Coulomb −F_c sign q̇).
    #[inline]
    pub fn applied_torque(&self, volts: &Vector2<f64>, t: f64, qd: &Vector2<f64>) -> Vector2<f64> {
        let d = &self.disturbance;
        let mut tau = self.k_a.component_mul(volts) + Vector2::from(d.constant);
        if d.sine_frequency > 0.0 || d.sine_amplitude != [0.0; 2] {
            let s = (2.0 * std::f64::consts::PI * d.sine_frequency * t).sin();
            tau += Vector2::from(d.sine_amplitude) * s;
        }
        for i in 0..2 {
            if d.coulomb[i] != 0.0 && qd[i] != 0.0 {
                tau[i] -= d.coulomb[i] * qd[i].signum();
            }
        }
        tau
    }

    /// The plant's precomputation at q (sines and cosines; the same for either arm).
    #[inline(always)]
    pub(crate) fn configure(&self, q: &Vector2<f64>) -> Trig {
        match &self.arm {
            TrueArm::TwoLink(a) => a.configure(q),
            TrueArm::General(a) => a.configure(q),
        }
    }

    /// q̈ at a stage of the arm `arm` (this plant's): the applied torque, then the
    /// dynamics; the first non-finite quantity is named.
    #[inline(always)]
    fn acceleration_of<P: Plant<Configuration = Trig>>(
        &self,
        arm: &P,
        configuration: &Trig,
        volts: &Vector2<f64>,
        t: f64,
        qd: &Vector2<f64>,
    ) -> Result<Vector2<f64>, SimError> {
        let tau = self.applied_torque(volts, t, qd);
        if !(tau[0].is_finite() && tau[1].is_finite()) {
            return Err(SimError::NonFinite {
                t,
                what: "torque applied to the joints (amplifier plus disturbances)",
                value: [tau[0], tau[1]],
            });
        }
        let qdd = arm
            .acceleration(configuration, qd, &tau)
            .map_err(|source| SimError::Plant { t, source })?;
        if !(qdd[0].is_finite() && qdd[1].is_finite()) {
            return Err(SimError::NonFinite {
                t,
                what: "joint acceleration q̈ (Coriolis and friction terms of q̇ overflow)",
                value: [qdd[0], qdd[1]],
            });
        }
        Ok(qdd)
    }

    /// The rate of x = (q, q̇) at an [`rk4`] stage of a step from `base` whose
    /// configuration is `at_base`, with `delta` the stage's increment.
    #[inline(always)]
    pub(crate) fn stage_rate(
        &self,
        base: &JointState,
        at_base: &Trig,
        delta: Option<&JointState>,
        volts: &Vector2<f64>,
        t: f64,
    ) -> Result<JointState, SimError> {
        match &self.arm {
            TrueArm::TwoLink(a) => self.stage_rate_of(a, base, at_base, delta, volts, t),
            TrueArm::General(a) => self.stage_rate_of(a, base, at_base, delta, volts, t),
        }
    }

    /// [`stage_rate`](Self::stage_rate) with this plant's arm `arm`.
    #[inline(always)]
    fn stage_rate_of<P: Plant<Configuration = Trig>>(
        &self,
        arm: &P,
        base: &JointState,
        at_base: &Trig,
        delta: Option<&JointState>,
        volts: &Vector2<f64>,
        t: f64,
    ) -> Result<JointState, SimError> {
        let (configuration, qd) = match delta {
            None => (*at_base, base.qd),
            Some(d) => (arm.shifted(at_base, &base.q, &d.q), base.qd + d.qd),
        };
        let qdd = self.acceleration_of(arm, &configuration, volts, t, &qd)?;
        Ok(JointState { q: qd, qd: qdd })
    }

    /// Integrates x over [t0, t0 + h] in `substeps` steps with the command `volts` held.
    #[inline]
    pub fn integrate(
        &self,
        x: &mut JointState,
        volts: &Vector2<f64>,
        t0: f64,
        h: f64,
        substeps: u32,
        scheme: Scheme,
    ) -> Result<(), SimError> {
        // The arm is chosen once per period; each has its own inlined stages.
        match &self.arm {
            TrueArm::TwoLink(a) => self.integrate_of(a, x, volts, t0, h, substeps, scheme),
            TrueArm::General(a) => self.integrate_of(a, x, volts, t0, h, substeps, scheme),
        }
    }

    /// [`integrate`](Self::integrate) with this plant's arm `arm`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn integrate_of<P: Plant<Configuration = Trig>>(
        &self,
        arm: &P,
        x: &mut JointState,
        volts: &Vector2<f64>,
        t0: f64,
        h: f64,
        substeps: u32,
        scheme: Scheme,
    ) -> Result<(), SimError> {
        let n = substeps.max(1);
        let dt = h / f64::from(n);
        for i in 0..n {
            let t = t0 + f64::from(i) * dt;
            let base = *x;
            let mut stage = PlantStage {
                plant: self,
                arm,
                base,
                at_base: arm.configure(&base.q),
                volts,
            };
            *x = match scheme {
                Scheme::Rk4 => rk4(&base, t, dt, &mut stage)?,
                Scheme::Euler => base.add_scaled(&stage.rate(t, None)?, dt),
            };
        }
        Ok(())
    }
}
