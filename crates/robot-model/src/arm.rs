//! The [`ArmModel`] trait: what a controller needs from a robot, and its two-link
//! implementations for torque mode ([`TwoLinkArm`], P = 8) and voltage mode
//! ([`TwoLinkVoltageArm`], P = 11).

use crate::kinematics::{Geometry, SINGULARITY_THRESHOLD, Trig, inverse_2x2_checked};
use crate::regressor::{N_THETA_VOLTAGE, regressor_trig, voltage_regressor};
use crate::{Error, N_THETA};
use nalgebra::{Matrix2, SMatrix, Vector2};

/// Kinematic quantities at one configuration, computed together so an arm can share
/// sin/cos between them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinematicState {
    /// x_R = f_R(q), m.
    pub x: Vector2<f64>,
    /// J(q), m/rad.
    pub j: Matrix2<f64>,
    /// J̇(q, q̇), m/(rad·s).
    pub j_dot: Matrix2<f64>,
    /// J⁻¹(q), rad/m.
    pub j_inv: Matrix2<f64>,
}

/// The regressor's output is a joint torque, N·m (torque mode, spec 2.1): a law on such a
/// model commands V = K̂_a⁻¹ τ through the believed amplifier gains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Torque;

/// The regressor's output is an amplifier voltage, V (voltage mode, spec 2.1): its
/// parameters absorb the unknown amplifier gains K_a, so the law's output is the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Voltage;

/// What an adaptive visual-servoing controller needs from a two-degree-of-freedom arm:
/// kinematics, the Jacobian with its derivative and inverse, and a regressor linear in P
/// unknown parameters. Nothing here exposes the arm's true dynamic parameters.
///
/// `Prepared` is whatever the arm precomputes from q (for the two-link arm, sin and cos):
/// [`kinematics`](Self::kinematics) returns it so that [`regressor`](Self::regressor)
/// can reuse it in the same control step.
pub trait ArmModel<const P: usize> {
    /// Configuration-dependent terms shared between kinematics and the regressor.
    type Prepared: Copy;

    /// What Y θ is in: [`Torque`] (N·m) or [`Voltage`] (V). The output mode belongs to
    /// the model, so a torque-mode law on a voltage-mode model does not compile.
    type Output: Copy + core::fmt::Debug + PartialEq + Default + 'static;

    /// Evaluates f_R, J, J̇ and J⁻¹ at (q, q̇); [`Error::Singular`] near a singularity.
    fn kinematics(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(KinematicState, Self::Prepared), Error>;

    /// The regressor Y(q, q̇, v, a) ∈ R^{2×P} at the configuration `prepared` was built
    /// from: Y θ = H a + C(q, q̇) v + D v + g in the arm's parameterisation.
    fn regressor(
        &self,
        prepared: &Self::Prepared,
        qd: &Vector2<f64>,
        v: &Vector2<f64>,
        a: &Vector2<f64>,
    ) -> SMatrix<f64, 2, P>;

    /// f_R(q) alone (for feature prediction and reporting).
    fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64>;

    /// What each parameter of θ is (θ_k multiplies column k of the regressor): name, unit,
    /// meaning.
    const PARAMETERS: [crate::Parameter; P];
}

/// The two-link arm in torque mode: regressor Y ∈ R^{2×8} of (19).
///
/// Holds only the link lengths: the controller's model of the arm knows the kinematics
/// and the structure of the dynamics, never the masses.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoLinkArm {
    /// Link lengths.
    pub geometry: Geometry,
}

impl TwoLinkArm {
    /// An arm with these link lengths.
    pub fn new(geometry: Geometry) -> Self {
        Self { geometry }
    }
}

/// f_R, J, J̇ and J⁻¹ of the two-link arm from one [`Trig`]; shared by every two-link
/// model.
#[inline]
pub fn two_link_kinematics(
    g: &Geometry,
    q: &Vector2<f64>,
    qd: &Vector2<f64>,
) -> Result<(KinematicState, Trig), Error> {
    let t = Trig::new(q);
    let j = g.jacobian_trig(&t);
    let j_inv = inverse_2x2_checked(&j, SINGULARITY_THRESHOLD)?;
    Ok((
        KinematicState {
            x: g.forward_kinematics_trig(&t),
            j,
            j_dot: g.jacobian_dot_trig(&t, qd),
            j_inv,
        },
        t,
    ))
}

impl ArmModel<N_THETA> for TwoLinkArm {
    const PARAMETERS: [crate::Parameter; N_THETA] = crate::THETA_PARAMETERS;

    type Prepared = Trig;
    type Output = Torque;

    #[inline]
    fn kinematics(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(KinematicState, Trig), Error> {
        two_link_kinematics(&self.geometry, q, qd)
    }

    #[inline]
    fn regressor(
        &self,
        t: &Trig,
        qd: &Vector2<f64>,
        v: &Vector2<f64>,
        a: &Vector2<f64>,
    ) -> SMatrix<f64, 2, N_THETA> {
        regressor_trig(t, qd, v, a)
    }

    #[inline]
    fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.geometry.forward_kinematics(q)
    }
}

/// The two-link arm in voltage mode: the row-decoupled regressor Y_v ∈ R^{2×11} of
/// spec 2.1, whose parameters absorb the unknown amplifier gains.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoLinkVoltageArm {
    /// Link lengths.
    pub geometry: Geometry,
}

impl TwoLinkVoltageArm {
    /// An arm with these link lengths.
    pub fn new(geometry: Geometry) -> Self {
        Self { geometry }
    }
}

impl ArmModel<N_THETA_VOLTAGE> for TwoLinkVoltageArm {
    const PARAMETERS: [crate::Parameter; N_THETA_VOLTAGE] = crate::VOLTAGE_PARAMETERS;

    type Prepared = Trig;
    type Output = Voltage;

    #[inline]
    fn kinematics(
        &self,
        q: &Vector2<f64>,
        qd: &Vector2<f64>,
    ) -> Result<(KinematicState, Trig), Error> {
        two_link_kinematics(&self.geometry, q, qd)
    }

    #[inline]
    fn regressor(
        &self,
        t: &Trig,
        qd: &Vector2<f64>,
        v: &Vector2<f64>,
        a: &Vector2<f64>,
    ) -> SMatrix<f64, 2, N_THETA_VOLTAGE> {
        voltage_regressor(&regressor_trig(t, qd, v, a))
    }

    #[inline]
    fn forward_kinematics(&self, q: &Vector2<f64>) -> Vector2<f64> {
        self.geometry.forward_kinematics(q)
    }
}
