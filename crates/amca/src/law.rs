//! The law interface: a control law is immutable configuration; its state is a value the
//! caller owns (the pattern of Drake's `Context`). [`Law::evaluate`] is pure — the command,
//! every signal and the state's rates at one instant — and [`Law::advance`] moves the state
//! on over one control period (spec 2.2 step 4). [`Controller`] pairs a law with its state
//! for use on hardware; [`Servo`] adds the desired path. Every law reads a [`Measurement`]
//! and a [`Reference`].

use crate::Error;
use nalgebra::Vector2;
use trajectory::{Path as _, PathSpec, TaskPath};

/// What the controller reads at one control instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time t_k of this control instant, s.
    pub t: f64,
    /// Joint positions q from the encoders, rad.
    pub q: Vector2<f64>,
    /// Joint velocities q̇, rad/s.
    pub qd: Vector2<f64>,
    /// The latest image feature y available (px), held between frames.
    pub y: Vector2<f64>,
    /// When that frame was captured, s (≤ t; used by frame differencing and prediction).
    pub frame_time: f64,
}

/// The desired image motion at this instant: y_d, ẏ_d, ÿ_d.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// y_d, px.
    pub y_d: Vector2<f64>,
    /// ẏ_d, px/s.
    pub y_dot_d: Vector2<f64>,
    /// ÿ_d, px/s².
    pub y_ddot_d: Vector2<f64>,
}

impl From<trajectory::Sample<2>> for Reference {
    fn from(s: trajectory::Sample<2>) -> Self {
        Self {
            y_d: s.position,
            y_dot_d: s.velocity,
            y_ddot_d: s.acceleration,
        }
    }
}

/// The command of one control instant and the law's signals behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<S> {
    /// The amplifier command V after saturation at ±V_max, V.
    pub volts: Vector2<f64>,
    /// The command before saturation, V.
    pub volts_unsaturated: Vector2<f64>,
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
    /// Every intermediate signal of the law.
    pub signals: S,
}

impl<S> Output<S> {
    /// Saturates `volts_unsaturated` at ±`v_max` and pairs it with `signals`.
    #[inline]
    pub fn saturating(volts_unsaturated: Vector2<f64>, v_max: f64, signals: S) -> Self {
        Output {
            volts: volts_unsaturated.map(|v| v.clamp(-v_max, v_max)),
            volts_unsaturated,
            saturated: [
                volts_unsaturated[0].abs() > v_max,
                volts_unsaturated[1].abs() > v_max,
            ],
            signals,
        }
    }
}

/// A set of named signals, each a short slice of values (for logging, Python, plots).
pub trait SignalSet {
    /// Calls `f(name, values)` once per signal, in a fixed order.
    fn visit(&self, f: &mut dyn FnMut(&'static str, &[f64]));
}

/// A control law: immutable configuration, with its state outside.
///
/// The order of one control step (spec 2.2 steps 2–4) is `evaluate`, then `advance` with
/// the same measurement and the output just computed. Errors (a singular Jacobian, a
/// non-finite input) come from `evaluate`, so a failed step leaves the state unchanged.
pub trait Law {
    /// Everything the law remembers between steps (`()` for a static law).
    type State: Clone + core::fmt::Debug + PartialEq + Send;
    /// Every intermediate value of one evaluation.
    type Signals: Copy + core::fmt::Debug + SignalSet;

    /// The state at t = 0.
    fn initial_state(&self) -> Self::State;

    /// The command, every signal and the state's rates at this instant; pure.
    fn evaluate(
        &self,
        state: &Self::State,
        m: &Measurement,
        r: &Reference,
    ) -> Result<Output<Self::Signals>, Error>;

    /// Advances `state` over one control period after `out` was computed from it at `m`.
    fn advance(&self, state: &mut Self::State, m: &Measurement, out: &Output<Self::Signals>);

    /// The parameter estimate the command used (θ̂, or a fixed estimate); empty if none.
    fn parameters<'a>(&'a self, state: &'a Self::State) -> &'a [f64];
}

/// A value an outer integrator can advance: s k, x + s k, and the RK4 weighted sum of
/// rates.
pub trait Integrable: Copy {
    /// s x.
    fn scaled(&self, s: f64) -> Self;
    /// x + s k.
    fn add_scaled(&self, k: &Self, s: f64) -> Self;
    /// k1 + 2 k2 + 2 k3 + k4, evaluated in that order.
    fn rk4_sum(k1: &Self, k2: &Self, k3: &Self, k4: &Self) -> Self;
}

impl Integrable for () {
    #[inline]
    fn scaled(&self, _: f64) {}
    #[inline]
    fn add_scaled(&self, _: &(), _: f64) {}
    #[inline]
    fn rk4_sum(_: &(), _: &(), _: &(), _: &()) {}
}

/// A law whose state has a part that evolves continuously (σ and θ̂ for AMCA), which an
/// outer integrator may advance from the rates `evaluate` returns instead of the Euler
/// update of [`Law::advance`] (the `coupled-rk4` option). A law without one does not
/// implement this trait, so such an integrator cannot be built for it.
pub trait ContinuousLaw: Law {
    /// The continuously evolving part of the state.
    type Continuous: Integrable;

    /// That part of `state`.
    fn continuous(&self, state: &Self::State) -> Self::Continuous;

    /// Replaces that part of `state` by `x`.
    fn set_continuous(&self, state: &mut Self::State, x: &Self::Continuous);

    /// Its rate in the signals of one evaluation.
    fn rate(&self, signals: &Self::Signals) -> Self::Continuous;

    /// Everything [`Law::advance`] does except moving the continuous part.
    fn advance_discrete(
        &self,
        state: &mut Self::State,
        m: &Measurement,
        out: &Output<Self::Signals>,
    );
}

/// A law paired with its state, for use on hardware: call [`step`](Self::step) once per
/// control period.
#[derive(Debug, Clone)]
pub struct Controller<L: Law> {
    law: L,
    state: L::State,
}

impl<L: Law> Controller<L> {
    /// The law at its initial state.
    pub fn new(law: L) -> Self {
        let state = law.initial_state();
        Self { law, state }
    }

    /// One control step (spec 2.2 steps 2–4): evaluates, then advances the state. On
    /// error the state is unchanged and no command is produced.
    #[inline]
    pub fn step(&mut self, m: &Measurement, r: &Reference) -> Result<Output<L::Signals>, Error> {
        let out = self.law.evaluate(&self.state, m, r)?;
        self.law.advance(&mut self.state, m, &out);
        Ok(out)
    }

    /// Evaluates the law at the current state without changing it.
    #[inline]
    pub fn evaluate(&self, m: &Measurement, r: &Reference) -> Result<Output<L::Signals>, Error> {
        self.law.evaluate(&self.state, m, r)
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.state = self.law.initial_state();
    }

    /// The law.
    pub fn law(&self) -> &L {
        &self.law
    }

    /// The current state.
    pub fn state(&self) -> &L::State {
        &self.state
    }

    /// The parameter estimate of the current state.
    pub fn parameters(&self) -> &[f64] {
        self.law.parameters(&self.state)
    }
}

/// The task seen from the controller: the desired path ([`PathSpec`]: by default the
/// quintic of spec 1.3 from the first image feature received to the target y_f over t_f),
/// started at the first call at the feature it receives.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    spec: PathSpec<2>,
    path: Option<TaskPath<2>>,
}

impl Task {
    /// The paper's task: the quintic to `target` (px) in `t_f` s.
    pub fn new(target: Vector2<f64>, t_f: f64) -> Self {
        Self::following(PathSpec::Quintic { target, t_f })
    }

    /// A task following `spec`, started at the first feature received.
    pub fn following(spec: PathSpec<2>) -> Self {
        Self { spec, path: None }
    }

    /// The reference at `t`; the first call starts the path at `y`.
    #[inline]
    pub fn reference(&mut self, t: f64, y: &Vector2<f64>) -> Result<Reference, Error> {
        let path = match &mut self.path {
            Some(p) => p,
            slot @ None => slot.insert(self.spec.start(y).map_err(|_| Error::Path { t })?),
        };
        Ok(path.sample(t).into())
    }

    /// The path, once started.
    pub fn path(&self) -> Option<&TaskPath<2>> {
        self.path.as_ref()
    }

    /// What the task asks for.
    pub fn spec(&self) -> &PathSpec<2> {
        &self.spec
    }

    /// Forgets the path (it restarts at the next call).
    pub fn reset(&mut self) {
        self.path = None;
    }
}

/// What [`Servo::step`] returns: the reference it used and the law's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoOutput<S> {
    /// y_d, ẏ_d, ÿ_d at this instant.
    pub reference: Reference,
    /// The command and signals.
    pub output: Output<S>,
}

/// The controller side of a visual servo: a [`Controller`] and its [`Task`]. Feed it one
/// [`Measurement`] per control period; it computes the reference itself.
#[derive(Debug, Clone)]
pub struct Servo<L: Law> {
    controller: Controller<L>,
    task: Task,
}

impl<L: Law> Servo<L> {
    /// `law` at its initial state, driving the image feature to `task`'s target.
    pub fn new(law: L, task: Task) -> Self {
        Self {
            controller: Controller::new(law),
            task,
        }
    }

    /// One control step: the reference at m.t (the path starts at the first m.y), then
    /// [`Controller::step`].
    #[inline]
    pub fn step(&mut self, m: &Measurement) -> Result<ServoOutput<L::Signals>, Error> {
        let reference = self.task.reference(m.t, &m.y)?;
        let output = self.controller.step(m, &reference)?;
        Ok(ServoOutput { reference, output })
    }

    /// Back to the initial state, the path forgotten.
    pub fn reset(&mut self) {
        self.controller.reset();
        self.task.reset();
    }

    /// The controller.
    pub fn controller(&self) -> &Controller<L> {
        &self.controller
    }

    /// The task.
    pub fn task(&self) -> &Task {
        &self.task
    }
}
