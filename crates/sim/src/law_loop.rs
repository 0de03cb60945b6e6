//! A law inside the closed loop: the seam between a law of `amca` and the loop.
//!
//! The scenario's law dispatch (crate `scenario`) hands the law it builds to a
//! [`WithLaw`] consumer; [`LoopBuilder`] wraps it as a [`LawInLoop`] (discrete, or coupled
//! with the plant's integration), the form [`crate::Simulation`] steps.

use crate::SimError;
use crate::plant::{JointState, Scheme, TruePlant, rk4};
use crate::record::StepRecord;
use amca::baselines::PdGravity;
use amca::ibvs::Ibvs;
use amca::{Amca, ContinuousLaw, Integrable, Law, Measurement, Reference};
use nalgebra::Vector2;
use trajectory::{Path as _, TaskPath};

/// A consumer of the law a dispatch builds (the scenario's `LawSpec::dispatch`).
pub trait WithLaw {
    /// What it makes of the law.
    type Out;
    /// Takes the law.
    fn with<L: LoopLaw>(self, law: L) -> Self::Out;
}

/// A law the simulator can run: sendable, and saying whether its state can be integrated
/// with the plant (an [`amca::ContinuousLaw`]).
pub trait LoopLaw: Law + Send + std::fmt::Debug + 'static {
    /// The closed-loop form that integrates the law's continuous state with the plant, or
    /// `None` when the law has no continuous state.
    fn coupled(self) -> Option<Box<dyn LawInLoop>>;

    /// The record's analysis columns that need the truth (sim only): the law's Lyapunov
    /// function, where it has one. Called with the output of this step, before `advance`.
    fn analyse(&self, _out: &amca::Output<Self::Signals>, _truth: &Truth<'_>, _r: &mut StepRecord) {
    }
}

/// Whether an arm model's output is a torque (the Lyapunov function (44) is the torque
/// form's).
pub trait OutputKind {
    /// Whether the output is a torque.
    const TORQUE: bool;
}

impl OutputKind for robot_model::Torque {
    const TORQUE: bool = true;
}

impl OutputKind for robot_model::Voltage {
    const TORQUE: bool = false;
}

impl<A, const P: usize> LoopLaw for Amca<A, P>
where
    A: robot_model::ArmModel<P> + Send + std::fmt::Debug + 'static,
    A::Output: amca::Actuation + OutputKind,
{
    fn coupled(self) -> Option<Box<dyn LawInLoop>> {
        let state = self.initial_state();
        Some(Box::new(Coupled { law: self, state }))
    }

    /// V = ½ s_rᵀ H(q) s_r + ½ θ̃ᵀ Γ⁻¹ θ̃ of spec (44), with the true H, q and θ (θ̃ = θ̂ − θ in
    /// the law's parameterisation); none in voltage mode or without adaptation.
    fn analyse(&self, out: &amca::Output<Self::Signals>, truth: &Truth<'_>, r: &mut StepRecord) {
        let gamma = self.config().gains.gamma;
        if !A::Output::TORQUE || !self.config().adaptive || truth.theta.len() != P {
            return;
        }
        let s_r = out.signals.s_r;
        let h = truth.plant.mass_matrix_trig(&truth.trig);
        let tilde: f64 = r
            .theta()
            .iter()
            .zip(truth.theta)
            .map(|(a, b)| (a - b) * (a - b))
            .sum();
        r.lyapunov = Some(0.5 * s_r.dot(&(h * s_r)) + 0.5 * tilde / gamma);
    }
}

impl<A, const P: usize> LoopLaw for Ibvs<A, P>
where
    A: robot_model::ArmModel<P, Output = robot_model::Torque> + Send + std::fmt::Debug + 'static,
{
    fn coupled(self) -> Option<Box<dyn LawInLoop>> {
        None
    }
}

impl<A, const P: usize> LoopLaw for PdGravity<A, P>
where
    A: robot_model::ArmModel<P, Output = robot_model::Torque> + Send + std::fmt::Debug + 'static,
{
    fn coupled(self) -> Option<Box<dyn LawInLoop>> {
        None
    }
}

/// What the loop records of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The amplifier command after saturation, V (held over the period).
    pub volts: Vector2<f64>,
}

/// What the loop knows at t_k that the law does not: the true plant and state, and the
/// true parameters in the law's parameterisation (for the record's truth columns).
#[derive(Debug, Clone, Copy)]
pub struct Truth<'a> {
    /// The true plant.
    pub plant: &'a TruePlant,
    /// t_k, s.
    pub t: f64,
    /// The true joint state (q, q̇) at t_k.
    pub x: JointState,
    /// The sines and cosines of the true q (computed once per step by the loop).
    pub trig: robot_model::Trig,
    /// The true parameters in the law's parameterisation.
    pub theta: &'a [f64],
}

/// The command, and the law's part of the record `r`: u, sat, θ̂, and what the plant does
/// with the command (τ). The simulator has set the time, the state and the image.
#[inline]
fn command<S>(
    out: &amca::Output<S>,
    parameters: &[f64],
    truth: &Truth<'_>,
    r: &mut StepRecord,
) -> Command {
    debug_assert_eq!(parameters.len(), truth.theta.len());
    let tau = truth.plant.applied_torque(&out.volts, truth.t, &truth.x.qd);
    r.u = [out.volts[0], out.volts[1]];
    r.saturated = out.saturated;
    r.tau = [tau[0], tau[1]];
    r.theta_hat.set(parameters);
    Command { volts: out.volts }
}

/// One control step of a law in the loop: evaluate, fill the law's part of the record
/// (command, analysis columns), then advance the state by `advance` (the discrete update,
/// or only its discrete part under the coupled integrator).
#[inline]
fn step_law<L: LoopLaw>(
    law: &L,
    state: &mut L::State,
    m: &Measurement,
    r: &Reference,
    truth: &Truth<'_>,
    record: &mut StepRecord,
    advance: impl FnOnce(&L, &mut L::State, &Measurement, &amca::Output<L::Signals>),
) -> Result<Command, amca::Error> {
    // Borrowed from the result, not moved out of it (the output is large).
    let res = law.evaluate(state, m, r);
    let out = match &res {
        Ok(out) => out,
        Err(e) => return Err(*e),
    };
    let cmd = command(out, law.parameters(state), truth, record);
    law.analyse(out, truth, record);
    advance(law, state, m, out);
    Ok(cmd)
}

/// A law with its state inside the closed loop: the command of one control period, then
/// the period's integration of the plant (and of the law's state, where it is coupled).
pub trait LawInLoop: Send + std::fmt::Debug {
    /// The command at t_k (spec 2.2 steps 2–4); fills the law's part of `record`.
    fn command(
        &mut self,
        m: &Measurement,
        r: &Reference,
        truth: &Truth<'_>,
        record: &mut StepRecord,
    ) -> Result<Command, amca::Error>;

    /// Spec 2.2 step 5: the plant (and the law's continuous state) over [t0, t0 + h].
    #[allow(clippy::too_many_arguments)]
    fn integrate(
        &mut self,
        plant: &TruePlant,
        x: &mut JointState,
        cmd: &Command,
        m: &Measurement,
        path: &TaskPath<2>,
        t0: f64,
        h: f64,
        substeps: u32,
        scheme: Scheme,
    ) -> Result<(), SimError>;
}

/// The canonical discrete-time loop: the law's state advances by its own update, the plant
/// under the held command.
#[derive(Debug)]
pub struct Discrete<L: Law> {
    law: L,
    state: L::State,
}

impl<L: Law> Discrete<L> {
    /// The law at its initial state.
    pub fn new(law: L) -> Self {
        let state = law.initial_state();
        Self { law, state }
    }
}

impl<L: LoopLaw> LawInLoop for Discrete<L> {
    #[inline]
    fn command(
        &mut self,
        m: &Measurement,
        r: &Reference,
        truth: &Truth<'_>,
        record: &mut StepRecord,
    ) -> Result<Command, amca::Error> {
        step_law(&self.law, &mut self.state, m, r, truth, record, L::advance)
    }

    #[inline]
    fn integrate(
        &mut self,
        plant: &TruePlant,
        x: &mut JointState,
        cmd: &Command,
        _: &Measurement,
        _: &TaskPath<2>,
        t0: f64,
        h: f64,
        substeps: u32,
        scheme: Scheme,
    ) -> Result<(), SimError> {
        plant.integrate(x, &cmd.volts, t0, h, substeps, scheme)
    }
}

/// Plant and law state together.
#[derive(Debug, Clone, Copy)]
struct Joint<C> {
    x: JointState,
    c: C,
}

impl<C: Integrable> Integrable for Joint<C> {
    #[inline]
    fn scaled(&self, s: f64) -> Self {
        Self {
            x: self.x.scaled(s),
            c: self.c.scaled(s),
        }
    }
    #[inline]
    fn add_scaled(&self, k: &Self, s: f64) -> Self {
        Self {
            x: self.x.add_scaled(&k.x, s),
            c: self.c.add_scaled(&k.c, s),
        }
    }
    #[inline]
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        Self {
            x: JointState::rk4_sum(&k1.x, &k2.x, &k3.x, &k4.x),
            c: C::rk4_sum(&k1.c, &k2.c, &k3.c, &k4.c),
        }
    }
}

/// The `coupled-rk4` loop: [q, q̇] and the law's continuous state integrated together by
/// RK4 from the rates the law returns, the law re-evaluated at every stage with the frame
/// of t_k held; the law's discrete state (s(0), frame memory) advances once per period.
#[derive(Debug)]
pub struct Coupled<L: Law> {
    law: L,
    state: L::State,
}

impl<L: ContinuousLaw + LoopLaw> LawInLoop for Coupled<L> {
    fn command(
        &mut self,
        m: &Measurement,
        r: &Reference,
        truth: &Truth<'_>,
        record: &mut StepRecord,
    ) -> Result<Command, amca::Error> {
        step_law(
            &self.law,
            &mut self.state,
            m,
            r,
            truth,
            record,
            L::advance_discrete,
        )
    }

    fn integrate(
        &mut self,
        plant: &TruePlant,
        x: &mut JointState,
        _: &Command,
        m: &Measurement,
        path: &TaskPath<2>,
        t0: f64,
        h: f64,
        substeps: u32,
        _: Scheme,
    ) -> Result<(), SimError> {
        let law = &self.law;
        let mut stage_state = self.state.clone();
        let mut joint = Joint {
            x: *x,
            c: law.continuous(&self.state),
        };
        let n = substeps.max(1);
        let dt = h / f64::from(n);
        for i in 0..n {
            let t = t0 + f64::from(i) * dt;
            let base = joint;
            let at_base = plant.configure(&base.x.q);
            joint = rk4(
                &base,
                t,
                dt,
                &mut |ts, delta: Option<&Joint<L::Continuous>>| {
                    let stage = match delta {
                        None => base,
                        Some(d) => base.add_scaled(d, 1.0),
                    };
                    law.set_continuous(&mut stage_state, &stage.c);
                    let meas = Measurement {
                        t: ts,
                        q: stage.x.q,
                        qd: stage.x.qd,
                        ..*m
                    };
                    let out = law.evaluate(&stage_state, &meas, &path.sample(ts).into())?;
                    let rate =
                        plant.stage_rate(&base.x, &at_base, delta.map(|d| &d.x), &out.volts, ts)?;
                    Ok::<_, SimError>(Joint {
                        x: rate,
                        c: law.rate(&out.signals),
                    })
                },
            )?;
        }
        *x = joint.x;
        law.set_continuous(&mut self.state, &joint.c);
        Ok(())
    }
}

/// Builds the closed-loop form of the law for an integrator.
pub struct LoopBuilder {
    /// Whether the law's continuous state is integrated with the plant (`coupled-rk4`).
    pub coupled: bool,
}

impl WithLaw for LoopBuilder {
    type Out = Option<Box<dyn LawInLoop>>;
    fn with<L: LoopLaw>(self, law: L) -> Self::Out {
        if self.coupled {
            law.coupled()
        } else {
            Some(Box::new(Discrete::new(law)))
        }
    }
}
