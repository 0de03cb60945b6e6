//! The controllers a scenario can select: their sections, their validation, and the one
//! place that maps (arm model × law kind) to a law ([`LawSpec::dispatch`]), from which the
//! closed loop ([`sim::Simulation`], through [`sim::LoopBuilder`]) and the hardware-facing
//! servo ([`crate::Scenario::servo`]) are built.
//!
//! To add a law: implement [`amca::Law`] (and [`amca::ContinuousLaw`] if its state can be
//! integrated with the plant) in `amca`, give it a [`ControllerKind`] and, if it has
//! gains of its own, a section here (and its field in [`crate::ScenarioFile`]); then one
//! arm of [`LawSpec::dispatch`].

use crate::report::Report;
use amca::baselines::PdGravity;
use amca::ibvs::Ibvs;
use amca::{
    Amca, Gains, Law, Measurement, Reference, Servo, SignFunction, SignalSet, Task, VelocitySource,
};
use camera_model::ImageScaling;
use nalgebra::{SVector, Vector2};
use robot_model::{
    ArmModel, Geometry, ThetaGeneral, TwoLinkArm, TwoLinkCoulombArm, TwoLinkGeneralArm,
    TwoLinkVoltageArm,
};
use serde::{Deserialize, Serialize};
use sim::{LoopLaw, TruePlant, WithLaw};

/// Which law drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The AMCA law of the paper.
    #[default]
    Amca,
    /// AMCA without the second-order sliding terms (K_γ = 0, s_d = 0): Slotine–Li style
    /// adaptive control in image coordinates.
    SlotineLi,
    /// The same law with adaptation off and θ̂ fixed at θ (1 + `theta_error`), θ of the
    /// nominal arm (without payload).
    Fixed,
    /// Image-based transpose-Jacobian PD with gravity compensation,
    /// τ = −Jᵀ R_φ K_p Δy − K_v q̇ + ĝ(q), with ĝ from the nominal θ (1 + `theta_error`).
    PdGravity,
    /// The classical kinematic image-based visual servo through a joint-velocity loop,
    /// q̇_d = (α̂_λ R_φ̂ J)⁻¹ (ẏ_d − λ Δy), τ = K_v (q̇_d − q̇) + ĝ(q), ĝ nominal.
    Ibvs,
}

/// The gains section a law reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainsSection {
    /// `[gains]` (AMCA and its variants).
    Gains,
    /// `[pd_gains]`.
    PdGains,
    /// `[ibvs_gains]`.
    IbvsGains,
}

/// What a law kind is, decided in one exhaustive match ([`ControllerKind::traits`]): a
/// new kind does not compile until it says, and every dispatch reads it from here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LawTraits {
    /// Its gains section.
    pub gains: GainsSection,
    /// It has AMCA's second-order sliding terms (K_γ, K_β, s_d).
    pub sliding_terms: bool,
    /// θ̂ adapts (else it stays at θ̂(0), by default the nominal arm's θ).
    pub adaptive: bool,
    /// It has a voltage form (`controller.mode = "voltage"`).
    pub voltage_form: bool,
    /// The discrete-time margins of spec §6 (those of the AMCA law) apply to it.
    pub amca_margins: bool,
}

impl ControllerKind {
    /// Its name in a scenario (`controller.kind`).
    pub const fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Amca => "amca",
            ControllerKind::SlotineLi => "slotine-li",
            ControllerKind::Fixed => "fixed",
            ControllerKind::PdGravity => "pd-gravity",
            ControllerKind::Ibvs => "ibvs",
        }
    }

    /// What this kind is (see [`LawTraits`]).
    pub fn traits(self) -> LawTraits {
        let amca = |sliding_terms, adaptive| LawTraits {
            gains: GainsSection::Gains,
            sliding_terms,
            adaptive,
            voltage_form: true,
            amca_margins: true,
        };
        let baseline = |gains| LawTraits {
            gains,
            sliding_terms: false,
            adaptive: false,
            voltage_form: false,
            amca_margins: false,
        };
        match self {
            ControllerKind::Amca => amca(true, true),
            ControllerKind::SlotineLi => amca(false, true),
            ControllerKind::Fixed => amca(true, false),
            ControllerKind::PdGravity => baseline(GainsSection::PdGains),
            ControllerKind::Ibvs => baseline(GainsSection::IbvsGains),
        }
    }
}

/// What the controller knows of the arm: the structure of its regressor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ArmModelKind {
    /// The two-link rigid arm with viscous friction (θ ∈ R⁸; R¹¹ in voltage mode).
    #[default]
    TwoLink,
    /// The two-link arm with learnable Coulomb friction F_c tanh(v/ε) at each joint
    /// (θ ∈ R¹⁰, torque mode; ε = `robot_model::COULOMB_SIGN_WIDTH`).
    TwoLinkCoulomb,
    /// The two-link arm with general centres of mass, each link's anywhere in the plane
    /// (spec 7: θ ∈ R¹¹, the across-link terms θ9 … θ11; torque mode).
    TwoLinkGeneral,
}

/// Torque or voltage output (spec 2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The law computes τ; V = K̂_a⁻¹ τ.
    #[default]
    Torque,
    /// The law computes volts with the row-decoupled regressor.
    Voltage,
}

/// sign(s1) or tanh(s1/ε).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SignKind {
    /// The paper's discontinuous sign.
    #[default]
    Discontinuous,
    /// tanh(s1/ε), ε = `sign_epsilon`.
    Tanh,
}

/// `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ControllerSection {
    pub kind: ControllerKind,
    pub model: ArmModelKind,
    pub mode: Mode,
    pub velocity: VelocitySource,
    pub sign: SignKind,
    pub sign_epsilon: f64,
    pub feature_prediction: bool,
    pub theta_error: f64,
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Amca,
            model: ArmModelKind::TwoLink,
            mode: Mode::Torque,
            velocity: VelocitySource::Encoders,
            sign: SignKind::Discontinuous,
            sign_epsilon: 1.0,
            feature_prediction: false,
            theta_error: 0.0,
        }
    }
}

/// `[pd_gains]`: gains of the transpose-Jacobian PD baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdGains {
    /// diag K_p, N/px.
    pub k_p: [f64; 2],
    /// diag K_v, N·m·s/rad.
    pub k_v: [f64; 2],
}

impl Default for PdGains {
    fn default() -> Self {
        Self {
            k_p: [1.0, 1.0],
            k_v: [10.0, 6.0],
        }
    }
}

/// `[ibvs_gains]`: gains of the kinematic IBVS baseline.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IbvsGains {
    /// λ per image axis, 1/s: Δẏ = −λ Δy.
    pub lambda: [f64; 2],
    /// diag K_v of the joint-velocity loop, N·m·s/rad.
    pub k_v: [f64; 2],
}

impl Default for IbvsGains {
    fn default() -> Self {
        Self {
            lambda: [5.0, 5.0],
            k_v: [20.0, 10.0],
        }
    }
}

/// The controller of a validated scenario: everything needed to build its law.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LawSpec {
    kind: ControllerKind,
    model: ArmModelKind,
    mode: Mode,
    geometry: Geometry,
    config: amca::Config,
    pd: PdGains,
    ibvs: IbvsGains,
    theta_hat0: Vec<f64>,
}

/// The sections of a scenario file that configure its law.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LawSections<'a> {
    pub controller: &'a ControllerSection,
    pub gains: &'a Gains,
    pub pd_gains: &'a PdGains,
    pub ibvs_gains: &'a IbvsGains,
    /// `task.theta_hat0`.
    pub theta_hat0: &'a [f64],
}

/// Everything a law knows besides its own section: the nominal arm (for fixed estimates),
/// the camera belief, the amplifier belief and limit, the control period.
pub(crate) struct LawContext {
    /// θ of the nominal arm (without payload), torque form.
    pub nominal_theta: ThetaGeneral,
    /// Its link lengths.
    pub geometry: Geometry,
    pub camera: ImageScaling,
    pub k_a_hat: [f64; 2],
    pub v_max: f64,
    pub period: f64,
}

impl LawSpec {
    /// Validates `[controller]`, the law's gains and θ̂(0) (`task.theta_hat0`).
    pub(crate) fn build(f: LawSections<'_>, cx: &LawContext, r: &mut Report) -> Option<Self> {
        let c = f.controller;
        let before = r.count();
        {
            let mut rc = r.section("controller");
            if c.sign == SignKind::Tanh {
                rc.positive("sign_epsilon", c.sign_epsilon);
            }
            rc.finite("theta_error", c.theta_error);
            if !c.kind.traits().voltage_form && c.mode == Mode::Voltage {
                rc.bad(
                    "mode",
                    format_args!("the {} law has no voltage form", c.kind.as_str()),
                );
            }
            if c.model == ArmModelKind::TwoLinkCoulomb && c.mode == Mode::Voltage {
                rc.bad(
                    "model",
                    "the two-link-coulomb model has no voltage form (use mode = \"torque\")",
                );
            }
            if c.model == ArmModelKind::TwoLinkGeneral && c.mode == Mode::Voltage {
                rc.bad(
                    "model",
                    "the two-link-general model has no voltage form (use mode = \"torque\")",
                );
            }
        }
        let traits = c.kind.traits();
        let (sliding_terms, adaptive) = (traits.sliding_terms, traits.adaptive);
        match traits.gains {
            GainsSection::IbvsGains => {
                let mut ri = r.section("ibvs_gains");
                ri.positive_each("lambda", &f.ibvs_gains.lambda);
                ri.positive_each("k_v", &f.ibvs_gains.k_v);
            }
            GainsSection::PdGains => {
                let mut rp = r.section("pd_gains");
                rp.positive_each("k_p", &f.pd_gains.k_p);
                rp.positive_each("k_v", &f.pd_gains.k_v);
            }
            GainsSection::Gains => {
                f.gains
                    .check(!sliding_terms, !adaptive, r.section("gains").forward());
            }
        }
        let gains = if sliding_terms {
            *f.gains
        } else {
            Gains {
                k_gamma: [0.0; 2],
                k_beta: [0.0; 2],
                ..*f.gains
            }
        };
        let config = amca::Config {
            gains,
            camera: cx.camera,
            k_a_hat: cx.k_a_hat,
            v_max: cx.v_max,
            period: cx.period,
            velocity: c.velocity,
            sign: match c.sign {
                SignKind::Discontinuous => SignFunction::Discontinuous,
                SignKind::Tanh => SignFunction::Tanh {
                    epsilon: c.sign_epsilon,
                },
            },
            sliding_terms,
            adaptive,
            feature_prediction: c.feature_prediction,
        };
        let n_theta = n_theta(c.model, c.mode);
        let given = f.theta_hat0;
        let theta_hat0 = if given.is_empty() {
            if adaptive {
                vec![0.0; n_theta]
            } else {
                // The nominal arm's θ: a payload is what the fixed law does not know.
                nominal_parameters(
                    c.model,
                    c.mode,
                    &(cx.nominal_theta * (1.0 + c.theta_error)),
                    &Vector2::from(cx.k_a_hat),
                )
            }
        } else {
            let mut rt = r.section("task");
            if given.len() != n_theta {
                rt.bad(
                    "theta_hat0",
                    format_args!(
                        "has {} values; the {} model in {} mode has {n_theta} parameters (or leave it empty for zeros)",
                        given.len(),
                        model_name(c.model),
                        mode_name(c.mode),
                    ),
                );
            }
            rt.finite_each("theta_hat0", given);
            given.to_vec()
        };
        if theta_hat0.iter().any(|v| !v.is_finite()) && given.is_empty() {
            r.section("controller").bad(
                "theta_error",
                "the fixed estimate θ_nominal (1 + theta_error) is not finite",
            );
        }
        (r.count() == before).then_some(LawSpec {
            kind: c.kind,
            model: c.model,
            mode: c.mode,
            geometry: cx.geometry,
            config,
            pd: *f.pd_gains,
            ibvs: *f.ibvs_gains,
            theta_hat0,
        })
    }

    /// The law kind.
    pub(crate) fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// Torque or voltage output.
    pub(crate) fn mode(&self) -> Mode {
        self.mode
    }

    /// The law's configuration.
    pub(crate) fn config(&self) -> &amca::Config {
        &self.config
    }

    /// What each parameter of θ̂ is: name, unit, meaning (the arm model's table).
    pub(crate) fn parameters(&self) -> &'static [robot_model::Parameter] {
        parameters(self.model, self.mode)
    }

    /// Number of parameters the law estimates (or holds fixed).
    pub(crate) fn n_theta(&self) -> usize {
        self.theta_hat0.len()
    }

    /// θ̂(0).
    pub(crate) fn theta_hat0(&self) -> &[f64] {
        &self.theta_hat0
    }

    /// The true parameters in the law's parameterisation, for comparison with θ̂.
    pub(crate) fn true_parameters(&self, plant: &TruePlant) -> Vec<f64> {
        match self.model {
            ArmModelKind::TwoLinkCoulomb => {
                robot_model::coulomb_parameters(plant.theta(), &plant.coulomb())
                    .as_slice()
                    .to_vec()
            }
            _ => nominal_parameters(self.model, self.mode, &plant.general_theta(), &plant.k_a()),
        }
    }

    /// Builds the law of this spec and hands it to `w`: the one place that maps
    /// (arm model × law kind) to a law — by the arm model here, by the law kind in
    /// [`torque_law`](Self::torque_law) and [`voltage_law`](Self::voltage_law).
    pub(crate) fn dispatch<W: WithLaw>(&self, w: W) -> Result<W::Out, amca::Error> {
        let geo = self.geometry;
        match (self.model, self.mode) {
            (ArmModelKind::TwoLink, Mode::Torque) => self.torque_law(TwoLinkArm::new(geo), w),
            (ArmModelKind::TwoLink, Mode::Voltage) => {
                self.voltage_law(TwoLinkVoltageArm::new(geo), w)
            }
            (ArmModelKind::TwoLinkCoulomb, Mode::Torque) => {
                self.torque_law(TwoLinkCoulombArm::new(geo), w)
            }
            (ArmModelKind::TwoLinkCoulomb, Mode::Voltage) => Err(amca::Error::InvalidConfig {
                section: "controller",
                name: "model",
                value: f64::NAN,
                reason: "the two-link-coulomb model has no voltage form",
            }),
            (ArmModelKind::TwoLinkGeneral, Mode::Torque) => {
                self.torque_law(TwoLinkGeneralArm::new(geo), w)
            }
            (ArmModelKind::TwoLinkGeneral, Mode::Voltage) => Err(amca::Error::InvalidConfig {
                section: "controller",
                name: "model",
                value: f64::NAN,
                reason: "the two-link-general model has no voltage form",
            }),
        }
    }

    /// The law of this spec's kind on a torque-mode arm model.
    fn torque_law<A, const P: usize, W: WithLaw>(&self, arm: A, w: W) -> Result<W::Out, amca::Error>
    where
        A: ArmModel<P, Output = robot_model::Torque> + Send + std::fmt::Debug + 'static,
    {
        let cfg = self.config;
        let th = svector(&self.theta_hat0)?;
        Ok(match self.kind {
            ControllerKind::PdGravity => w.with(PdGravity::new(
                arm,
                cfg.camera,
                self.pd.k_p,
                self.pd.k_v,
                th,
                cfg.k_a_hat,
                cfg.v_max,
            )?),
            ControllerKind::Ibvs => w.with(Ibvs::new(
                arm,
                cfg.camera,
                self.ibvs.lambda,
                self.ibvs.k_v,
                th,
                cfg.k_a_hat,
                cfg.v_max,
            )?),
            ControllerKind::Amca | ControllerKind::SlotineLi | ControllerKind::Fixed => {
                w.with(Amca::new(arm, cfg, th)?)
            }
        })
    }

    /// The law of this spec's kind on a voltage-mode arm model (the AMCA family only).
    fn voltage_law<A, const P: usize, W: WithLaw>(
        &self,
        arm: A,
        w: W,
    ) -> Result<W::Out, amca::Error>
    where
        A: ArmModel<P, Output = robot_model::Voltage> + Send + std::fmt::Debug + 'static,
    {
        match self.kind {
            ControllerKind::PdGravity | ControllerKind::Ibvs => Err(amca::Error::InvalidConfig {
                section: "controller",
                name: "mode",
                value: f64::NAN,
                reason: "the pd-gravity and ibvs baselines are torque mode only",
            }),
            ControllerKind::Amca | ControllerKind::SlotineLi | ControllerKind::Fixed => {
                Ok(w.with(Amca::new(arm, self.config, svector(&self.theta_hat0)?)?))
            }
        }
    }
}

impl ArmModelKind {
    /// The model's name as `controller.model` writes it.
    pub fn name(self) -> &'static str {
        model_name(self)
    }
}

pub(crate) fn model_name(m: ArmModelKind) -> &'static str {
    match m {
        ArmModelKind::TwoLink => "two-link",
        ArmModelKind::TwoLinkCoulomb => "two-link-coulomb",
        ArmModelKind::TwoLinkGeneral => "two-link-general",
    }
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Torque => "torque",
        Mode::Voltage => "voltage",
    }
}

/// What each parameter of the model's regressor is (the arm model's own table).
fn parameters(model: ArmModelKind, mode: Mode) -> &'static [robot_model::Parameter] {
    match (model, mode) {
        (ArmModelKind::TwoLink, Mode::Torque) => &<TwoLinkArm as ArmModel<8>>::PARAMETERS,
        (ArmModelKind::TwoLink, Mode::Voltage) => &<TwoLinkVoltageArm as ArmModel<11>>::PARAMETERS,
        (ArmModelKind::TwoLinkCoulomb, _) => &<TwoLinkCoulombArm as ArmModel<10>>::PARAMETERS,
        (ArmModelKind::TwoLinkGeneral, _) => &<TwoLinkGeneralArm as ArmModel<11>>::PARAMETERS,
    }
}

/// Parameters of the model's regressor.
fn n_theta(model: ArmModelKind, mode: Mode) -> usize {
    parameters(model, mode).len()
}

/// θ (the arm's base parameters, spec 7's θ ∈ R¹¹, whose θ9 … θ11 vanish on the link
/// axes) in the model's parameterisation with amplifier gains k_a: a model without the
/// across-link terms takes θ1 … θ8.
fn nominal_parameters(
    model: ArmModelKind,
    mode: Mode,
    general: &ThetaGeneral,
    k_a: &Vector2<f64>,
) -> Vec<f64> {
    let theta = &general.fixed_rows::<8>(0).into_owned();
    match (model, mode) {
        (ArmModelKind::TwoLink, Mode::Torque) => theta.as_slice().to_vec(),
        (ArmModelKind::TwoLink, Mode::Voltage) => robot_model::voltage_parameters(theta, k_a)
            .as_slice()
            .to_vec(),
        // The nominal arm knows no Coulomb friction: F_c = 0.
        (ArmModelKind::TwoLinkCoulomb, _) => {
            robot_model::coulomb_parameters(theta, &Vector2::zeros())
                .as_slice()
                .to_vec()
        }
        (ArmModelKind::TwoLinkGeneral, _) => general.as_slice().to_vec(),
    }
}

fn svector<const P: usize>(v: &[f64]) -> Result<SVector<f64, P>, amca::Error> {
    if v.len() == P {
        Ok(SVector::from_column_slice(v))
    } else {
        Err(amca::Error::InvalidConfig {
            section: "task",
            name: "theta_hat0",
            value: v.len() as f64,
            reason: "has the wrong number of parameters for the arm model",
        })
    }
}

/// The hardware-facing controller of a scenario: its law, state and desired path
/// ([`amca::Servo`]) behind an object-safe interface, for Python, a real-time runner or
/// any plant outside this crate. Built by [`crate::Scenario::servo`].
pub trait DynServo: Send + std::fmt::Debug {
    /// One control step from a measurement (the reference comes from the path, started at
    /// the first measurement's y); `signals(name, values)` sees every signal of the law.
    fn step(
        &mut self,
        m: &Measurement,
        signals: &mut dyn FnMut(&'static str, &[f64]),
    ) -> Result<ServoCommand, amca::Error>;

    /// Back to the initial state, the path forgotten.
    fn reset(&mut self);

    /// The current parameter estimate θ̂ (or the fixed one).
    fn parameters(&self) -> &[f64];
}

/// What [`DynServo::step`] returns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoCommand {
    /// y_d, ẏ_d, ÿ_d used.
    pub reference: Reference,
    /// The amplifier command after saturation, V.
    pub volts: Vector2<f64>,
    /// Before saturation, V.
    pub volts_unsaturated: Vector2<f64>,
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
}

impl<L: Law + Send + std::fmt::Debug> DynServo for Servo<L> {
    fn step(
        &mut self,
        m: &Measurement,
        signals: &mut dyn FnMut(&'static str, &[f64]),
    ) -> Result<ServoCommand, amca::Error> {
        let out = Servo::step(self, m)?;
        out.output.signals.visit(signals);
        Ok(ServoCommand {
            reference: out.reference,
            volts: out.output.volts,
            volts_unsaturated: out.output.volts_unsaturated,
            saturated: out.output.saturated,
        })
    }

    fn reset(&mut self) {
        Servo::reset(self);
    }

    fn parameters(&self) -> &[f64] {
        self.controller().parameters()
    }
}

/// Builds the servo.
pub(crate) struct ServoBuilder {
    pub task: Task,
}

impl WithLaw for ServoBuilder {
    type Out = Box<dyn DynServo>;
    fn with<L: LoopLaw>(self, law: L) -> Self::Out {
        Box::new(Servo::new(law, self.task))
    }
}
