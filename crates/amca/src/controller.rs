//! The AMCA control law (spec section 2, equations (8)–(23)) as a sans-IO state machine.

use crate::{
    ContinuousLaw, Error, Gains, Integrable, Law, Measurement, Output, Reference, SignalSet,
};
use camera_model::ImageScaling;
use nalgebra::{SVector, Vector2};
use robot_model::ArmModel;

/// Where ẏ comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum VelocitySource {
    /// ẏ = α̂_λ R_φ̂ J(q) q̇ from the encoders, (5) (the default; the paper's choice).
    #[default]
    Encoders,
    /// The finite difference of the last two camera frames, held between frames.
    FrameDifference,
}

/// The sign function of σ̇ = K_β s1 + sign(s1) (15).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)
)]
pub enum SignFunction {
    /// The paper's discontinuous sign, with sign(0) = 0 (the default).
    #[default]
    Discontinuous,
    /// tanh(s1/ε): a smooth approximation with boundary-layer width ε (px/s).
    Tanh {
        /// ε > 0, px/s.
        epsilon: f64,
    },
}

impl SignFunction {
    /// Evaluates the function element-wise (14).
    #[inline]
    pub fn apply(&self, s1: &Vector2<f64>) -> Vector2<f64> {
        match *self {
            SignFunction::Discontinuous => s1.map(|x| {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }),
            SignFunction::Tanh { epsilon } => s1.map(|x| libm::tanh(x / epsilon)),
        }
    }
}

/// How the law's output becomes the amplifier command (spec 2.1), decided by the arm
/// model's [`ArmModel::Output`]: a torque-mode law on a voltage-mode model does not compile.
pub trait Actuation {
    /// Volts per unit of the law's output, per axis, given the believed amplifier gains.
    fn volts_per_unit(k_a_hat: &[f64; 2]) -> Vector2<f64>;
}

/// Torque mode: the law computes τ (N·m) and commands V = K̂_a⁻¹ τ.
impl Actuation for robot_model::Torque {
    #[inline]
    fn volts_per_unit(k_a_hat: &[f64; 2]) -> Vector2<f64> {
        Vector2::new(1.0 / k_a_hat[0], 1.0 / k_a_hat[1])
    }
}

/// Voltage mode: the row-decoupled regressor's parameters absorb the amplifier, so the
/// law's output is volts; K_p is then in volt units.
impl Actuation for robot_model::Voltage {
    #[inline]
    fn volts_per_unit(_: &[f64; 2]) -> Vector2<f64> {
        Vector2::new(1.0, 1.0)
    }
}

/// Everything that configures a controller, fixed for a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// The law's gains.
    pub gains: Gains,
    /// The controller's belief of the camera (α̂_λ, φ̂), never the true camera.
    pub camera: ImageScaling,
    /// The believed (data-sheet) amplifier gains diag K̂_a, N·m/V: V = K̂_a⁻¹ τ in torque
    /// mode; unused by the law in voltage mode.
    pub k_a_hat: [f64; 2],
    /// Amplifier input limit |V_i| ≤ V_max, V (may be +∞ for no saturation).
    pub v_max: f64,
    /// Control period h, s: θ̂ and σ advance by explicit Euler over it (spec 2.2 step 4).
    pub period: f64,
    /// Where ẏ comes from.
    pub velocity: VelocitySource,
    /// sign or its smooth approximation.
    pub sign: SignFunction,
    /// The second-order sliding terms s_d and K_γ σ (true: AMCA). False drops both
    /// (s_d = 0, σ frozen): the Slotine–Li adaptive law in image coordinates, a baseline.
    pub sliding_terms: bool,
    /// Adapt θ̂ (true: AMCA). False freezes θ̂ at its initial value and ignores Γ: the
    /// fixed-parameter baselines.
    pub adaptive: bool,
    /// Predict the image feature between frames from the encoders,
    /// ŷ(t) = y(t_k) + α̂_λ R_φ̂ (f_R(q(t)) − f_R(q(t_k))) (off in the paper).
    pub feature_prediction: bool,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            gains: Gains::default(),
            camera: camera_model::CameraParams::default()
                .believed(&camera_model::Calibration::default()),
            k_a_hat: [4.0, 2.5],
            v_max: 10.0,
            period: 1e-3,
            velocity: VelocitySource::default(),
            sign: SignFunction::default(),
            sliding_terms: true,
            adaptive: true,
            feature_prediction: false,
        }
    }
}

impl Config {
    /// Calls `report(section, field, value, reason)` for every invalid setting; returns
    /// the count. `section` is `"gains"` for a gain (named as in [`Gains::check`]) and `""`
    /// for the config's own fields (`v_max`, `period`, `k_a_hat[0]`, …): paths compose by
    /// nesting, with no table of names.
    pub fn check(
        &self,
        mut report: impl FnMut(&'static str, &'static str, f64, &'static str),
    ) -> usize {
        let mut n = 0;
        n += self
            .gains
            .check(!self.sliding_terms, !self.adaptive, |name, v, why| {
                report("gains", name, v, why)
            });
        let mut bad = |name, value, reason| {
            n += 1;
            report("", name, value, reason)
        };
        if !(self.camera.alpha_lambda.is_finite() && self.camera.alpha_lambda > 0.0) {
            bad(
                "camera.alpha_lambda",
                self.camera.alpha_lambda,
                "must be positive and finite",
            );
        }
        if !self.camera.phi.is_finite() {
            bad("camera.phi", self.camera.phi, "must be finite");
        }
        for (name, v) in [
            ("k_a_hat[0]", self.k_a_hat[0]),
            ("k_a_hat[1]", self.k_a_hat[1]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                bad(name, v, "must be positive and finite");
            }
        }
        if self.v_max.is_nan() || self.v_max <= 0.0 {
            bad(
                "v_max",
                self.v_max,
                "must be positive (or +inf for no limit)",
            );
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            bad("period", self.period, "must be positive and finite");
        }
        if let SignFunction::Tanh { epsilon } = self.sign
            && !(epsilon.is_finite() && epsilon > 0.0)
        {
            bad("sign.epsilon", epsilon, "must be positive and finite");
        }
        n
    }
}

/// Every intermediate signal of one evaluation of the law, for logging and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Signals<const P: usize> {
    /// x_R = f_R(q) (2), the end-effector position from the encoders, m.
    pub x_r: Vector2<f64>,
    /// The image feature the law used (y, or ŷ with prediction), px.
    pub y: Vector2<f64>,
    /// Δy = y − y_d (8), px.
    pub delta_y: Vector2<f64>,
    /// ẏ (5) (or from frames), px/s.
    pub y_dot: Vector2<f64>,
    /// Δẏ = ẏ − ẏ_d, px/s.
    pub delta_y_dot: Vector2<f64>,
    /// s = Δẏ + Λ_y Δy (10).
    pub s: Vector2<f64>,
    /// s_d = s(0) e^{−kt} (12).
    pub s_d: Vector2<f64>,
    /// s1 = s − s_d (11).
    pub s1: Vector2<f64>,
    /// σ used by this step (before the update).
    pub sigma: Vector2<f64>,
    /// σ̇ = K_β s1 + sign(s1) (13)–(15).
    pub sigma_dot: Vector2<f64>,
    /// ẏ_r = ẏ_d − Λ_y Δy + s_d − K_γ σ (9).
    pub y_dot_r: Vector2<f64>,
    /// ÿ_r = ÿ_d − Λ_y Δẏ − k s_d − K_γ σ̇ (21).
    pub y_ddot_r: Vector2<f64>,
    /// s_y = ẏ − ẏ_r (17).
    pub s_y: Vector2<f64>,
    /// q̇_r = (1/α_λ) J⁻¹ R_φ ẏ_r (20).
    pub q_dot_r: Vector2<f64>,
    /// q̈_r = (1/α_λ) [J⁻¹ R_φ ÿ_r − J⁻¹ J̇ J⁻¹ R_φ ẏ_r] (20).
    pub q_ddot_r: Vector2<f64>,
    /// s_r = (1/α_λ) J⁻¹ R_φ s_y (16).
    pub s_r: Vector2<f64>,
    /// θ̂ used by this step (before the update).
    pub theta_hat: SVector<f64, P>,
    /// θ̂̇ = −Γ Yᵀ s_r (23).
    pub theta_hat_dot: SVector<f64, P>,
    /// The law's output (22): τ (N·m) in torque mode, V in voltage mode.
    pub law: Vector2<f64>,
}

/// Number of past end-effector positions kept for feature prediction (at h = 1 ms this
/// covers frames up to 0.128 s old, four 33 Hz frames).
pub const HISTORY: usize = 128;

/// The controller's explicit state.
#[derive(Debug, Clone, PartialEq)]
pub struct State<const P: usize> {
    /// σ of (13), σ(0) = 0.
    pub sigma: Vector2<f64>,
    /// The parameter estimate θ̂.
    pub theta_hat: SVector<f64, P>,
    /// s(0) and the time it was latched (None before the first step).
    pub s0: Option<(f64, Vector2<f64>)>,
    /// Number of completed steps.
    pub steps: u64,
    /// The last frame seen (capture time, y) and the frame-difference velocity estimate.
    pub last_frame: Option<(f64, Vector2<f64>)>,
    /// ẏ estimated from the last two frames (FrameDifference), px/s.
    pub frame_velocity: Vector2<f64>,
    /// Ring buffer of (t, f_R(q)) at past control instants, for feature prediction.
    history: [(f64, Vector2<f64>); HISTORY],
}

impl<const P: usize> State<P> {
    /// The initial state: σ = 0, θ̂ = `theta_hat0`, nothing latched.
    pub fn new(theta_hat0: SVector<f64, P>) -> Self {
        Self {
            sigma: Vector2::zeros(),
            theta_hat: theta_hat0,
            s0: None,
            steps: 0,
            last_frame: None,
            frame_velocity: Vector2::zeros(),
            history: [(f64::NEG_INFINITY, Vector2::zeros()); HISTORY],
        }
    }

    /// f_R(q) recorded at the latest control instant not after `t`, if still in the buffer.
    fn position_at(&self, t: f64) -> Option<Vector2<f64>> {
        let n = self.steps.min(HISTORY as u64) as usize;
        (1..=n)
            .map(|back| self.history[((self.steps - back as u64) % HISTORY as u64) as usize])
            .find(|(tk, _)| *tk <= t + 1e-9)
            .map(|(_, x)| x)
    }
}

/// The AMCA law (spec 2, (8)–(23)) over an arm model with P parameters, as a [`Law`]:
/// immutable configuration; its [`State`] (σ, θ̂, s(0), frame memory) is a value the caller
/// owns.
///
/// Sans-IO: it reads no clock, prints nothing and allocates nothing. Per control instant
/// t_k = k h, in order: [`Law::evaluate`] (the command uses σ and θ̂ from before the step),
/// then [`Law::advance`] (s(0) latched on the first step, σ and θ̂ by explicit Euler over
/// h) — or use [`Controller`](crate::Controller), which does both.
///
/// The output mode is the arm model's ([`ArmModel::Output`]): torque with
/// [`robot_model::TwoLinkArm`], voltage with [`robot_model::TwoLinkVoltageArm`].
#[derive(Debug, Clone)]
pub struct Amca<A: ArmModel<P>, const P: usize> {
    arm: A,
    config: Config,
    theta_hat0: SVector<f64, P>,
    // Gains as vectors, precomputed once.
    lambda_y: Vector2<f64>,
    k_gamma: Vector2<f64>,
    k_beta: Vector2<f64>,
    k_p: Vector2<f64>,
    output_scale: Vector2<f64>,
}

impl<A: ArmModel<P>, const P: usize> Amca<A, P>
where
    A::Output: Actuation,
{
    /// The law for `arm` with initial estimate `theta_hat0`; the configuration is
    /// validated here (first problem returned as [`Error::InvalidConfig`]).
    pub fn new(arm: A, config: Config, theta_hat0: SVector<f64, P>) -> Result<Self, Error> {
        let mut first = None;
        config.check(|section, name, value, reason| {
            first.get_or_insert(Error::InvalidConfig {
                section,
                name,
                value,
                reason,
            });
        });
        if let Some(e) = first {
            return Err(e);
        }
        if theta_hat0.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidConfig {
                section: "",
                name: "theta_hat0",
                value: f64::NAN,
                reason: "must be finite",
            });
        }
        let g = &config.gains;
        let k_gamma = if config.sliding_terms {
            Vector2::from(g.k_gamma)
        } else {
            Vector2::zeros()
        };
        Ok(Self {
            arm,
            config,
            theta_hat0,
            lambda_y: Vector2::from(g.lambda_y),
            k_gamma,
            k_beta: Vector2::from(g.k_beta),
            k_p: Vector2::from(g.k_p),
            output_scale: A::Output::volts_per_unit(&config.k_a_hat),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The arm model.
    pub fn arm(&self) -> &A {
        &self.arm
    }

    /// θ̂(0).
    pub fn theta_hat0(&self) -> &SVector<f64, P> {
        &self.theta_hat0
    }

    /// Evaluates the law at this instant from `st` without changing it: the command and
    /// every signal, including the continuous-time rates σ̇ and θ̂̇. Before the first
    /// advance, s(0) is taken to be this instant's s.
    #[inline]
    pub fn evaluate(
        &self,
        st: &State<P>,
        m: &Measurement,
        r: &Reference,
    ) -> Result<Output<Signals<P>>, Error> {
        let t = m.t;
        check_finite(t, "measured q", &m.q)?;
        check_finite(t, "measured q̇", &m.qd)?;
        check_finite(t, "image feature y", &m.y)?;
        check_finite(t, "reference y_d", &r.y_d)?;
        check_finite(t, "reference ẏ_d", &r.y_dot_d)?;
        check_finite(t, "reference ÿ_d", &r.y_ddot_d)?;
        let cfg = &self.config;
        let (kin, prepared) = self
            .arm
            .kinematics(&m.q, &m.qd)
            .map_err(|source| Error::Arm { t, source })?;
        let alpha = cfg.camera.alpha_lambda;
        let r_phi = &cfg.camera.r_phi;
        let inv_alpha = 1.0 / alpha;

        // ẏ from the encoders through (5), or from frame differences.
        let y_dot = match cfg.velocity {
            VelocitySource::Encoders => r_phi * (kin.j * m.qd) * alpha,
            VelocitySource::FrameDifference => match st.last_frame {
                Some((tf, yf)) if m.frame_time > tf => (m.y - yf) / (m.frame_time - tf),
                _ => st.frame_velocity,
            },
        };
        // Optional prediction of y between frames from the encoders.
        let y = if cfg.feature_prediction {
            let x_frame = if m.frame_time >= t - 1e-9 {
                kin.x
            } else {
                st.position_at(m.frame_time).unwrap_or(kin.x)
            };
            m.y + r_phi * (kin.x - x_frame) * alpha
        } else {
            m.y
        };

        let delta_y = y - r.y_d; // (8)
        let delta_y_dot = y_dot - r.y_dot_d;
        let s = delta_y_dot + self.lambda_y.component_mul(&delta_y); // (10)
        let (s_d, sigma_dot) = if cfg.sliding_terms {
            let (t0, s0) = st.s0.unwrap_or((t, s));
            let s_d = s0 * libm::exp(-cfg.gains.k * (t - t0)); // (12)
            let s1 = s - s_d; // (11)
            (s_d, self.k_beta.component_mul(&s1) + cfg.sign.apply(&s1)) // (13)–(15)
        } else {
            (Vector2::zeros(), Vector2::zeros())
        };
        let s1 = s - s_d;
        let sigma = st.sigma;
        let y_dot_r = r.y_dot_d - self.lambda_y.component_mul(&delta_y) + s_d
            - self.k_gamma.component_mul(&sigma); // (9)
        let y_ddot_r = r.y_ddot_d
            - self.lambda_y.component_mul(&delta_y_dot)
            - s_d * cfg.gains.k
            - self.k_gamma.component_mul(&sigma_dot); // (21)
        let s_y = y_dot - y_dot_r; // (17)
        let q_dot_r = kin.j_inv * (r_phi * y_dot_r) * inv_alpha; // (20)
        // (20) with d/dt J⁻¹ = −J⁻¹ J̇ J⁻¹, and (1/α_λ) J⁻¹ R_φ ẏ_r = q̇_r.
        let q_ddot_r =
            kin.j_inv * (r_phi * y_ddot_r) * inv_alpha - kin.j_inv * (kin.j_dot * q_dot_r);
        let s_r = kin.j_inv * (r_phi * s_y) * inv_alpha; // (16)
        let y_reg = self.arm.regressor(&prepared, &m.qd, &q_dot_r, &q_ddot_r);
        let theta_hat = st.theta_hat;
        // (22): τ = −K_p Jᵀ R_φ s_y + Y(q, q̇, q̇_r, q̈_r) θ̂
        let law = -self.k_p.component_mul(&(kin.j.transpose() * (r_phi * s_y))) + y_reg * theta_hat;
        // (23): θ̂̇ = −(1/α_λ) Γ Yᵀ J⁻¹ R_φ s_y = −Γ Yᵀ s_r
        let theta_hat_dot = if cfg.adaptive {
            y_reg.tr_mul(&s_r) * (-cfg.gains.gamma)
        } else {
            SVector::zeros()
        };

        let volts_unsaturated = law.component_mul(&self.output_scale);
        Ok(Output::saturating(
            volts_unsaturated,
            cfg.v_max,
            Signals {
                x_r: kin.x,
                y,
                delta_y,
                y_dot,
                delta_y_dot,
                s,
                s_d,
                s1,
                sigma,
                sigma_dot,
                y_dot_r,
                y_ddot_r,
                s_y,
                q_dot_r,
                q_ddot_r,
                s_r,
                theta_hat,
                theta_hat_dot,
                law,
            },
        ))
    }

    /// Spec 2.2 step 4 without the Euler update: latches s(0) on the first step, keeps the
    /// frame memory and the history of f_R(q), counts the step.
    #[inline]
    fn advance_discrete(&self, st: &mut State<P>, m: &Measurement, out: &Output<Signals<P>>) {
        if st.s0.is_none() {
            st.s0 = Some((m.t, out.signals.s));
        }
        if self.config.velocity == VelocitySource::FrameDifference {
            match st.last_frame {
                Some((tf, _)) if m.frame_time > tf => {
                    st.frame_velocity = out.signals.y_dot;
                    st.last_frame = Some((m.frame_time, m.y));
                }
                None => st.last_frame = Some((m.frame_time, m.y)),
                _ => {}
            }
        }
        if self.config.feature_prediction {
            st.history[(st.steps % HISTORY as u64) as usize] = (m.t, out.signals.x_r);
        }
        st.steps += 1;
    }
}

impl<A: ArmModel<P>, const P: usize> Law for Amca<A, P>
where
    A::Output: Actuation,
{
    type State = State<P>;
    type Signals = Signals<P>;

    fn initial_state(&self) -> State<P> {
        State::new(self.theta_hat0)
    }

    #[inline]
    fn evaluate(
        &self,
        state: &State<P>,
        m: &Measurement,
        r: &Reference,
    ) -> Result<Output<Signals<P>>, Error> {
        Amca::evaluate(self, state, m, r)
    }

    /// Spec 2.2 steps 2–4 after the command: latches s(0) on the first step, then advances
    /// θ̂ += h θ̂̇ and σ += h σ̇ (explicit Euler over the control period h).
    #[inline]
    fn advance(&self, st: &mut State<P>, m: &Measurement, out: &Output<Signals<P>>) {
        let h = self.config.period;
        st.theta_hat += out.signals.theta_hat_dot * h;
        st.sigma += out.signals.sigma_dot * h;
        self.advance_discrete(st, m, out);
    }

    fn parameters<'a>(&'a self, state: &'a State<P>) -> &'a [f64] {
        state.theta_hat.as_slice()
    }
}

/// σ and θ̂ of AMCA's state, the part an outer integrator may advance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaTheta<const P: usize> {
    /// σ (13).
    pub sigma: Vector2<f64>,
    /// θ̂.
    pub theta_hat: SVector<f64, P>,
}

impl<const P: usize> Integrable for SigmaTheta<P> {
    #[inline]
    fn scaled(&self, s: f64) -> Self {
        Self {
            sigma: self.sigma * s,
            theta_hat: self.theta_hat * s,
        }
    }

    #[inline]
    fn add_scaled(&self, k: &Self, s: f64) -> Self {
        Self {
            sigma: self.sigma + k.sigma * s,
            theta_hat: self.theta_hat + k.theta_hat * s,
        }
    }

    #[inline]
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self {
        Self {
            sigma: k1.sigma + k2.sigma * 2.0 + k3.sigma * 2.0 + k4.sigma,
            theta_hat: k1.theta_hat + k2.theta_hat * 2.0 + k3.theta_hat * 2.0 + k4.theta_hat,
        }
    }
}

impl<A: ArmModel<P>, const P: usize> ContinuousLaw for Amca<A, P>
where
    A::Output: Actuation,
{
    type Continuous = SigmaTheta<P>;

    #[inline]
    fn continuous(&self, st: &State<P>) -> SigmaTheta<P> {
        SigmaTheta {
            sigma: st.sigma,
            theta_hat: st.theta_hat,
        }
    }

    #[inline]
    fn set_continuous(&self, st: &mut State<P>, x: &SigmaTheta<P>) {
        st.sigma = x.sigma;
        st.theta_hat = x.theta_hat;
    }

    /// (σ̇, θ̂̇) of (13) and (23).
    #[inline]
    fn rate(&self, s: &Signals<P>) -> SigmaTheta<P> {
        SigmaTheta {
            sigma: s.sigma_dot,
            theta_hat: s.theta_hat_dot,
        }
    }

    #[inline]
    fn advance_discrete(&self, st: &mut State<P>, m: &Measurement, out: &Output<Signals<P>>) {
        Amca::advance_discrete(self, st, m, out)
    }
}

impl<const P: usize> SignalSet for Signals<P> {
    fn visit(&self, f: &mut dyn FnMut(&'static str, &[f64])) {
        f("x_r", self.x_r.as_slice());
        f("y", self.y.as_slice());
        f("delta_y", self.delta_y.as_slice());
        f("y_dot", self.y_dot.as_slice());
        f("delta_y_dot", self.delta_y_dot.as_slice());
        f("s", self.s.as_slice());
        f("s_d", self.s_d.as_slice());
        f("s1", self.s1.as_slice());
        f("sigma", self.sigma.as_slice());
        f("sigma_dot", self.sigma_dot.as_slice());
        f("y_dot_r", self.y_dot_r.as_slice());
        f("y_ddot_r", self.y_ddot_r.as_slice());
        f("s_y", self.s_y.as_slice());
        f("q_dot_r", self.q_dot_r.as_slice());
        f("q_ddot_r", self.q_ddot_r.as_slice());
        f("s_r", self.s_r.as_slice());
        f("theta_hat", self.theta_hat.as_slice());
        f("theta_hat_dot", self.theta_hat_dot.as_slice());
        f("law", self.law.as_slice());
    }
}

#[inline]
fn check_finite(t: f64, what: &'static str, v: &Vector2<f64>) -> Result<(), Error> {
    if v[0].is_finite() && v[1].is_finite() {
        Ok(())
    } else {
        Err(Error::NonFiniteInput { t, what })
    }
}
