//! Refinements of the least-squares θ against the bias of noisy, closed-loop logs.
//!
//! Least squares on the inverse dynamic model (IDIM-LS) puts the encoders' noise,
//! differentiated twice, into the regressor itself: that is an errors-in-variables problem,
//! and in closed loop the command carries the same noise back, so the estimate is biased
//! (the inertias are pulled toward zero). Two refinements start from the LS θ and use a
//! *simulation* of the identified model, which carries no measurement noise:
//!
//! - **Instrumental variables** ([`Refinement::InstrumentalVariables`], IDIM-IV after
//!   Janot, Vandanjon and Gautier, "A generic instrumental variable approach for industrial
//!   robot identification", IEEE TCST 22(1), 2014, as BIRDy's `IDIM_IV_identification`
//!   implements it): the instruments Z are the regressor evaluated on the simulated
//!   trajectory (and low-passed as the regressor is); θ = (Zᵀ W A)⁻¹ Zᵀ W b with the joint
//!   weights W of the weighted LS; the simulation is re-run with the new θ until θ moves
//!   by less than [`TOLERANCE`] (relative), at most `max_iterations` times.
//! - **Output error** ([`Refinement::OutputError`]): θ minimises the weighted squared
//!   difference of the simulated and the measured joint angles, by Levenberg–Marquardt
//!   from the LS θ (forward-difference Jacobian, column-scaled), each horizon's initial
//!   state (q, q̇) fitted beside θ: four unknowns per horizon, eliminated from each step's
//!   normal equations by a Schur complement, so a step costs P + 5 simulations.
//!
//! **The simulation.** The log holds no controller, so the model is simulated *open loop*
//! under the logged commands (held from t_k to t_{k+1}, RK4 with substeps of at most 1 ms),
//! on short horizons of `horizon_s` re-initialised from the filtered measured state (q and
//! q̇ of the regression) at each horizon's start (multiple shooting: IV takes those initial
//! states, output error fits them). An arm under gravity is open-loop unstable (the reference arm's
//! fastest mode grows by e in about 0.35 s), so the horizon must stay short; long enough
//! that the inertias move the angles (output error), short enough that the simulation stays
//! near the log (both).
//!
//! **Standard deviations** of the refined θ are clustered sandwich estimates with one
//! cluster per horizon (residuals correlated arbitrarily within a horizon, independent
//! across): G⁻¹ (Σ_c g_c g_cᵀ) G⁻ᵀ with G = Zᵀ W A and g_c = Z_cᵀ W e_c (IV), or with
//! G = J̃ᵀJ̃ and g_c = J̃_cᵀ r_c (output error, J̃ θ's Jacobian with each horizon's
//! initial-state columns projected out), scaled by C/(C − 1) for C clusters.

use crate::{Error, Form, Friction};
use nalgebra::{DMatrix, DVector, Vector2};
use robot_model::{
    COULOMB_SIGN_WIDTH, N_THETA_COULOMB, Regressor, Trig, coulomb_regressor_trig, regressor_trig,
    voltage_regressor,
};

/// The default horizon of the simulations, s (about half the reference arm's unstable
/// time constant under gravity).
pub const DEFAULT_HORIZON_S: f64 = 0.2;
/// The longest horizon accepted, s.
pub const MAX_HORIZON_S: f64 = 5.0;
/// The default cap on a refinement's iterations.
pub const DEFAULT_MAX_ITERATIONS: usize = 20;
/// The largest cap on a refinement's iterations.
pub const MAX_ITERATIONS: usize = 200;
/// A refinement has converged when no parameter moves by more than this, relative.
pub const TOLERANCE: f64 = 1e-6;
/// Fewest samples a horizon holds.
pub const MIN_HORIZON_SAMPLES: usize = 5;

/// Which refinement follows least squares.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refinement {
    /// The weighted least-squares θ as it is.
    None,
    /// IDIM-IV: instruments from the simulated model.
    InstrumentalVariables,
    /// Output error: the simulated angles against the measured ones.
    OutputError,
}

impl Refinement {
    /// `none` | `iv` | `oe` (as the CLI's `--refine` and the JSON name it).
    pub fn as_str(self) -> &'static str {
        match self {
            Refinement::None => "none",
            Refinement::InstrumentalVariables => "iv",
            Refinement::OutputError => "oe",
        }
    }

    /// From [`Refinement::as_str`]'s names.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Refinement::None),
            "iv" => Ok(Refinement::InstrumentalVariables),
            "oe" => Ok(Refinement::OutputError),
            other => Err(format!("refine: `{other}` is not one of none, iv, oe")),
        }
    }
}

/// What a refinement did, beside the least-squares estimate it started from.
#[derive(Debug, Clone, PartialEq)]
pub struct Refined {
    /// The refinement.
    pub method: Refinement,
    /// Iterations run (IV: simulations and solves; output error: accepted and rejected
    /// Levenberg–Marquardt steps).
    pub iterations: usize,
    /// Whether θ settled within [`TOLERANCE`] before the cap.
    pub converged: bool,
    /// The weighted least-squares θ it started from.
    pub theta_ls: Vec<f64>,
    /// Its standard deviations.
    pub theta_ls_std: Vec<f64>,
    /// The simulations' horizon, s.
    pub horizon_s: f64,
    /// Horizons over all logs.
    pub horizons: usize,
    /// RMS of simulated − measured joint angles over the horizons (each started from the
    /// filtered measured state), rad, per joint: under the LS θ and under the refined θ.
    pub fit_rms_rad: [[f64; 2]; 2],
    /// Why the refinement stopped short or left LS unchanged, if it did.
    pub note: Option<String>,
}

/// One log's signals as the regression used them.
#[derive(Debug, Clone)]
pub(crate) struct Signals {
    /// Filtered q, rad.
    pub q: [Vec<f64>; 2],
    /// Its central differences, rad/s.
    pub qd: [Vec<f64>; 2],
    /// The measured (unfiltered) q, rad.
    pub q_meas: [Vec<f64>; 2],
    /// The commands as logged, held from t_k to t_{k+1}.
    pub u: [Vec<f64>; 2],
    /// The regression's samples are `start..end`.
    pub start: usize,
    /// See `start`.
    pub end: usize,
    /// Sample step, s.
    pub step: f64,
}

/// The regression and what the simulation needs.
pub(crate) struct Problem<'a> {
    pub form: Form,
    pub friction: Friction,
    pub k_a: [f64; 2],
    pub signals: &'a [Signals],
    /// Stacked regressor (2 rows per sample, joint 1 then 2) and measured side.
    pub a: &'a DMatrix<f64>,
    pub b: &'a DVector<f64>,
    /// Column norms of `a`.
    pub scale: &'a [f64],
    /// Joint weights of the weighted LS.
    pub weights: [f64; 2],
    /// The filter's cutoff (the instruments are low-passed alike), Hz.
    pub cutoff_hz: f64,
    /// Samples per horizon.
    pub horizon: usize,
}

/// The simulated state at each regression sample: q1, q2, q̇1, q̇2, q̈1, q̈2.
type Sim = Vec<[f64; 6]>;

/// Y (2 × 8) or Y_v (2 × 11) as rows of 11 (unused columns zero).
fn form_rows(form: Form, y: &Regressor) -> [[f64; 11]; 2] {
    let mut rows = [[0.0; 11]; 2];
    match form {
        Form::Torque => {
            for (i, row) in rows.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().take(8).enumerate() {
                    *v = y[(i, j)];
                }
            }
        }
        Form::Voltage => {
            let yv = voltage_regressor(y);
            for (i, row) in rows.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = yv[(i, j)];
                }
            }
        }
    }
    rows
}

/// The model's regressor rows at (q, q̇, q̈) = (`trig`, `qd`, `a`): [`form_rows`] of Y, or
/// with Coulomb friction (torque form) Y_c's ten columns
/// ([`coulomb_regressor_trig`] at v = q̇, ε = [`COULOMB_SIGN_WIDTH`]).
fn model_rows(
    form: Form,
    friction: Friction,
    trig: &Trig,
    qd: &Vector2<f64>,
    a: &Vector2<f64>,
) -> [[f64; 11]; 2] {
    match (form, friction) {
        (Form::Torque, Friction::Coulomb) => {
            let yc = coulomb_regressor_trig(trig, qd, qd, a, COULOMB_SIGN_WIDTH);
            let mut rows = [[0.0; 11]; 2];
            for (i, row) in rows.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().take(N_THETA_COULOMB).enumerate() {
                    *v = yc[(i, j)];
                }
            }
            rows
        }
        _ => form_rows(form, &regressor_trig(trig, qd, qd, a)),
    }
}

fn dot(row: &[f64; 11], p: &[f64]) -> f64 {
    row.iter().zip(p).map(|(a, b)| a * b).sum()
}

/// q̈ of the model `p` (either form, either friction) under the measured side `b`
/// (τ = K̂_a V, or V): the model is M(q) q̈ + n(q, q̇) = b with both read off the regressor
/// (it is linear in q̈; the Coulomb term F_c tanh(q̇/ε) is in n), so one function serves
/// every model. `None` when M is singular or the result not finite.
fn acceleration(
    form: Form,
    friction: Friction,
    p: &[f64],
    trig: &Trig,
    qd: &Vector2<f64>,
    b: &Vector2<f64>,
) -> Option<Vector2<f64>> {
    let z = Vector2::zeros();
    let at = |a: &Vector2<f64>| {
        let r = model_rows(form, friction, trig, qd, a);
        [dot(&r[0], p), dot(&r[1], p)]
    };
    let n = at(&z);
    let m1 = at(&Vector2::new(1.0, 0.0));
    let m2 = at(&Vector2::new(0.0, 1.0));
    let (a11, a21, a12, a22) = (m1[0] - n[0], m1[1] - n[1], m2[0] - n[0], m2[1] - n[1]);
    let det = a11 * a22 - a12 * a21;
    if det <= 0.0 || !det.is_finite() {
        return None;
    }
    let (r1, r2) = (b[0] - n[0], b[1] - n[1]);
    let out = Vector2::new((a22 * r1 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The measured side of sample `k`'s command as the model takes it.
fn side(form: Form, k_a: [f64; 2], u: [f64; 2]) -> Vector2<f64> {
    match form {
        Form::Torque => Vector2::new(k_a[0] * u[0], k_a[1] * u[1]),
        Form::Voltage => Vector2::new(u[0], u[1]),
    }
}

/// Where and why a simulation failed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SimFailure {
    /// Time into the log, s.
    pub t: f64,
}

/// Joint speeds beyond this (rad/s) count as a blown-up simulation.
const MAX_SIM_SPEED: f64 = 1e3;

/// `p` simulated over every horizon of every log into `out` (cleared first), one entry per
/// regression sample, in the regression's order.
fn simulate(prob: &Problem, p: &[f64], out: &mut Sim) -> Result<(), SimFailure> {
    simulate_from(prob, p, None, out)
}

/// [`simulate`] with each horizon's initial state (q1, q2, q̇1, q̇2) moved by `x0[c]` from
/// the filtered measured one (c counts horizons over all logs).
fn simulate_from(
    prob: &Problem,
    p: &[f64],
    x0: Option<&[[f64; 4]]>,
    out: &mut Sim,
) -> Result<(), SimFailure> {
    out.clear();
    let mut c = 0;
    for sig in prob.signals {
        let h = sig.step;
        let substeps = ((h / 1e-3).ceil() as usize).clamp(1, 64);
        let dt = h / substeps as f64;
        let command = |k: usize| side(prob.form, prob.k_a, [sig.u[0][k], sig.u[1][k]]);
        let mut k = sig.start;
        while k < sig.end {
            let seg_end = (k + prob.horizon).min(sig.end);
            let d = x0.and_then(|x| x.get(c)).copied().unwrap_or([0.0; 4]);
            c += 1;
            let mut q = Vector2::new(sig.q[0][k] + d[0], sig.q[1][k] + d[1]);
            let mut qd = Vector2::new(sig.qd[0][k] + d[2], sig.qd[1][k] + d[3]);
            for j in k..seg_end {
                let fail = || SimFailure { t: j as f64 * h };
                // The acceleration centred on t_j: the mean of the commands before and after.
                let held = if j == 0 {
                    command(0)
                } else {
                    0.5 * (command(j - 1) + command(j))
                };
                let qdd = acceleration(prob.form, prob.friction, p, &Trig::new(&q), &qd, &held)
                    .ok_or_else(fail)?;
                out.push([q[0], q[1], qd[0], qd[1], qdd[0], qdd[1]]);
                if j + 1 == seg_end {
                    break;
                }
                let b = command(j);
                let f = |q: &Vector2<f64>, qd: &Vector2<f64>| {
                    acceleration(prob.form, prob.friction, p, &Trig::new(q), qd, &b)
                };
                for _ in 0..substeps {
                    let k1 = (qd, f(&q, &qd).ok_or_else(fail)?);
                    let (q2, v2) = (q + 0.5 * dt * k1.0, qd + 0.5 * dt * k1.1);
                    let k2 = (v2, f(&q2, &v2).ok_or_else(fail)?);
                    let (q3, v3) = (q + 0.5 * dt * k2.0, qd + 0.5 * dt * k2.1);
                    let k3 = (v3, f(&q3, &v3).ok_or_else(fail)?);
                    let (q4, v4) = (q + dt * k3.0, qd + dt * k3.1);
                    let k4 = (v4, f(&q4, &v4).ok_or_else(fail)?);
                    q += dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
                    qd += dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
                }
                if !(qd.amax() < MAX_SIM_SPEED && q.iter().all(|v| v.is_finite())) {
                    return Err(fail());
                }
            }
            k = seg_end;
        }
    }
    Ok(())
}

/// Horizons over all logs.
fn horizons(prob: &Problem) -> usize {
    prob.signals
        .iter()
        .map(|s| (s.end - s.start).div_ceil(prob.horizon))
        .sum()
}

/// The cluster (horizon) of each regression sample.
fn clusters(prob: &Problem) -> Vec<usize> {
    let mut out = Vec::with_capacity(prob.a.nrows() / 2);
    let mut c = 0;
    for s in prob.signals {
        for k in 0..s.end - s.start {
            out.push(c + k / prob.horizon);
        }
        c += (s.end - s.start).div_ceil(prob.horizon);
    }
    out
}

/// RMS of simulated − measured angles per joint.
fn fit_rms(prob: &Problem, sim: &Sim) -> [f64; 2] {
    let mut s = [0.0; 2];
    let mut i = 0;
    for sig in prob.signals {
        for k in sig.start..sig.end {
            for (j, sj) in s.iter_mut().enumerate() {
                *sj += (sim[i][j] - sig.q_meas[j][k]).powi(2);
            }
            i += 1;
        }
    }
    s.map(|v| (v / sim.len().max(1) as f64).sqrt())
}

/// The instruments: the regressor on the simulated trajectory, each column low-passed per
/// log and joint as the measured signals are.
fn instruments(prob: &Problem, sim: &Sim) -> DMatrix<f64> {
    let (m, p) = prob.a.shape();
    let mut z = DMatrix::zeros(m, p);
    for (k, s) in sim.iter().enumerate() {
        let q = Vector2::new(s[0], s[1]);
        let qd = Vector2::new(s[2], s[3]);
        let qdd = Vector2::new(s[4], s[5]);
        let rows = model_rows(prob.form, prob.friction, &Trig::new(&q), &qd, &qdd);
        for (i, row) in rows.iter().enumerate() {
            for j in 0..p {
                z[(2 * k + i, j)] = row[j];
            }
        }
    }
    let mut offset = 0;
    let mut column = Vec::new();
    for sig in prob.signals {
        let n = sig.end - sig.start;
        let rate = 1.0 / sig.step;
        for i in 0..2 {
            for j in 0..p {
                column.clear();
                column.extend((0..n).map(|k| z[(2 * (offset + k) + i, j)]));
                let f = crate::filter::filtfilt(&column, prob.cutoff_hz, rate);
                for (k, v) in f.into_iter().enumerate() {
                    z[(2 * (offset + k) + i, j)] = v;
                }
            }
        }
        offset += n;
    }
    z
}

/// The clustered sandwich covariance G⁻¹ (Σ_c g_c g_cᵀ) G⁻ᵀ (C/(C − 1)), in unscaled θ.
fn sandwich(g_inv: &DMatrix<f64>, scores: &[DVector<f64>], scale: &[f64]) -> Vec<f64> {
    let p = g_inv.nrows();
    let mut meat = DMatrix::zeros(p, p);
    for g in scores {
        meat += g * g.transpose();
    }
    let c = scores.len() as f64;
    let corr = if c > 1.0 { c / (c - 1.0) } else { 1.0 };
    let cov = g_inv * meat * g_inv.transpose() * corr;
    (0..p)
        .map(|j| cov[(j, j)].max(0.0).sqrt() / scale[j])
        .collect()
}

fn relative_change(new: &[f64], old: &[f64]) -> f64 {
    let big = old.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    new.iter()
        .zip(old)
        .map(|(a, b)| (a - b).abs() / b.abs().max(1e-9 * big))
        .fold(0.0, f64::max)
}

/// The outcome of a refinement: θ, its standard deviations, iterations, convergence, and
/// a note when it stopped short.
pub(crate) struct Outcome {
    pub theta: Vec<f64>,
    pub theta_std: Vec<f64>,
    pub iterations: usize,
    pub converged: bool,
    pub note: Option<String>,
}

/// IDIM-IV from `theta0`.
pub(crate) fn instrumental_variables(
    prob: &Problem,
    theta0: &[f64],
    max_iterations: usize,
) -> Result<Outcome, SimFailure> {
    let (m, p) = prob.a.shape();
    let w = prob.weights;
    let clusters = clusters(prob);
    let mut theta = theta0.to_vec();
    let mut sim = Sim::with_capacity(m / 2);
    let mut last_g_inv = None;
    let mut note = None;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < max_iterations {
        if let Err(e) = simulate(prob, &theta, &mut sim) {
            if iterations == 0 {
                return Err(e);
            }
            note = Some(format!(
                "the model of iteration {iterations} could not be simulated at t = {:.3} s; its predecessor is kept",
                e.t
            ));
            break;
        }
        iterations += 1;
        let mut z = instruments(prob, &sim);
        // Zᵀ W² (A S⁻¹) and Zᵀ W² b, with Z's columns scaled too (the solution does not
        // depend on them; the condition number does); Z is scaled in place (Z W² / |Z_j|)
        // so that no weighted copy of A or Z is held.
        for j in 0..p {
            let zs = z.column(j).norm().max(1e-300);
            for (r, v) in z.column_mut(j).iter_mut().enumerate() {
                *v *= w[r % 2] * w[r % 2] / zs;
            }
        }
        let mut g = z.transpose() * prob.a;
        for j in 0..p {
            g.column_mut(j).scale_mut(1.0 / prob.scale[j]);
        }
        let rhs = z.transpose() * prob.b;
        let sv = g.clone().svd(false, false).singular_values;
        let cond = sv.max() / sv.min();
        if !(cond.is_finite() && cond < crate::MAX_CONDITION) {
            note = Some(format!(
                "the instruments of iteration {iterations} are nearly singular against the regressor (condition number {cond:.2e}); the previous θ is kept"
            ));
            break;
        }
        let Some(g_inv) = g.clone().try_inverse() else {
            note = Some(format!(
                "iteration {iterations}: ZᵀWA is singular; the previous θ is kept"
            ));
            break;
        };
        let x = &g_inv * rhs;
        let next: Vec<f64> = (0..p).map(|j| x[j] / prob.scale[j]).collect();
        if !next.iter().all(|v| v.is_finite()) {
            note = Some(format!(
                "iteration {iterations} gave a θ that is not finite; the previous θ is kept"
            ));
            break;
        }
        let change = relative_change(&next, &theta);
        theta = next;
        // Scores for the covariance at the new θ: g_c = Z_cᵀ W e_c.
        let e = prob.b - prob.a * DVector::from_column_slice(&theta);
        let mut scores = vec![DVector::zeros(p); horizons(prob)];
        for r in 0..m {
            let c = clusters[r / 2];
            for j in 0..p {
                scores[c][j] += z[(r, j)] * e[r];
            }
        }
        last_g_inv = Some((g_inv, scores));
        if change < TOLERANCE {
            converged = true;
            break;
        }
    }
    let theta_std = match &last_g_inv {
        Some((g_inv, scores)) => sandwich(g_inv, scores, prob.scale),
        None => vec![f64::NAN; p],
    };
    if !converged && note.is_none() {
        note = Some(format!(
            "θ still moved by more than {TOLERANCE:e} (relative) after {iterations} iterations"
        ));
    }
    Ok(Outcome {
        theta,
        theta_std,
        iterations,
        converged,
        note,
    })
}

/// Weighted simulated − measured angles of `theta` (horizons started at `x0` from the
/// filtered state) into `r` (cleared first).
fn oe_residual(
    prob: &Problem,
    theta: &[f64],
    x0: &[[f64; 4]],
    w: [f64; 2],
    sim: &mut Sim,
    r: &mut Vec<f64>,
) -> Result<(), SimFailure> {
    simulate_from(prob, theta, Some(x0), sim)?;
    r.clear();
    let mut i = 0;
    for sig in prob.signals {
        for k in sig.start..sig.end {
            for (j, wj) in w.iter().enumerate() {
                r.push(wj * (sim[i][j] - sig.q_meas[j][k]));
            }
            i += 1;
        }
    }
    Ok(())
}

/// The output-error Jacobian at (θ, x0) by forward differences: θ's columns scaled to unit
/// norm (their scales returned), and the initial states' four columns (each row belongs
/// to one horizon, so one simulation with every horizon's component moved gives them all).
#[allow(clippy::too_many_arguments)]
fn oe_jacobian(
    prob: &Problem,
    theta: &[f64],
    x0: &[[f64; 4]],
    w: [f64; 2],
    r: &[f64],
    jt: &mut DMatrix<f64>,
    jx: &mut DMatrix<f64>,
    scale: &mut [f64],
) -> Result<(), SimFailure> {
    let p = theta.len();
    let big = theta.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut sim = Sim::with_capacity(r.len() / 2);
    let mut rp = Vec::with_capacity(r.len());
    for j in 0..p {
        let step = 1e-6 * theta[j].abs().max(1e-6 * big).max(1e-12);
        let mut tp = theta.to_vec();
        tp[j] += step;
        oe_residual(prob, &tp, x0, w, &mut sim, &mut rp)?;
        for (row, (a, b)) in rp.iter().zip(r).enumerate() {
            jt[(row, j)] = (a - b) / step;
        }
        scale[j] = jt.column(j).norm().max(1e-300);
        jt.column_mut(j).scale_mut(1.0 / scale[j]);
    }
    // Angles by 10⁻⁷ rad, speeds by 10⁻⁶ rad/s.
    for c in 0..4 {
        let step = if c < 2 { 1e-7 } else { 1e-6 };
        let moved: Vec<[f64; 4]> = x0
            .iter()
            .map(|x| {
                let mut x = *x;
                x[c] += step;
                x
            })
            .collect();
        oe_residual(prob, theta, &moved, w, &mut sim, &mut rp)?;
        for (row, (a, b)) in rp.iter().zip(r).enumerate() {
            jx[(row, c)] = (a - b) / step;
        }
    }
    Ok(())
}

/// The rows (stacked, 2 per sample) of each horizon.
fn horizon_rows(prob: &Problem) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut row = 0;
    for s in prob.signals {
        let mut k = 0;
        let n = s.end - s.start;
        while k < n {
            let len = prob.horizon.min(n - k);
            out.push(row + 2 * k..row + 2 * (k + len));
            k += len;
        }
        row += 2 * n;
    }
    out
}

/// One damped Gauss–Newton system of the output error, the horizons' initial states
/// eliminated (Schur complement): for horizon s with A_s = Jx_sᵀJx_s, B_s = Jθ_sᵀJx_s,
/// (Σ Jθ_sᵀJθ_s − B_s A_s⁻¹ B_sᵀ) δθ = −Σ (Jθ_sᵀ r_s − B_s A_s⁻¹ Jx_sᵀ r_s), then
/// δx_s = −A_s⁻¹ (Jx_sᵀ r_s + B_sᵀ δθ); both blocks' diagonals × (1 + λ) (Marquardt).
/// Returns (δθ in scaled units, δx per horizon), or `None` when singular.
fn oe_step(
    jt: &DMatrix<f64>,
    jx: &DMatrix<f64>,
    r: &[f64],
    rows: &[std::ops::Range<usize>],
    lambda: f64,
) -> Option<(DVector<f64>, Vec<[f64; 4]>)> {
    let p = jt.ncols();
    let mut s_mat = DMatrix::zeros(p, p);
    let mut rhs = DVector::zeros(p);
    let mut parts = Vec::with_capacity(rows.len());
    for range in rows {
        let jt_s = jt.rows(range.start, range.len());
        let jx_s = jx.rows(range.start, range.len());
        let r_s = DVector::from_column_slice(&r[range.clone()]);
        let mut a_s = jx_s.transpose() * jx_s;
        for c in 0..4 {
            a_s[(c, c)] = a_s[(c, c)] * (1.0 + lambda) + 1e-300;
        }
        let a_inv = a_s.try_inverse()?;
        let b_s = jt_s.transpose() * jx_s;
        let gx = jx_s.transpose() * &r_s;
        let jtt = jt_s.transpose() * jt_s;
        s_mat += jtt - &b_s * &a_inv * b_s.transpose();
        rhs -= jt_s.transpose() * &r_s - &b_s * &a_inv * &gx;
        parts.push((a_inv, b_s, gx));
    }
    // Marquardt on θ: the θ block's own diagonal (1 after scaling) times λ.
    for j in 0..p {
        s_mat[(j, j)] += lambda;
    }
    let dt = s_mat.cholesky()?.solve(&rhs);
    let dx = parts
        .iter()
        .map(|(a_inv, b_s, gx)| {
            let v = -(a_inv * (gx + b_s.transpose() * &dt));
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    Some((dt, dx))
}

/// Output error from `theta0` by Levenberg–Marquardt, each horizon's initial state fitted
/// beside θ (multiple shooting; started at the filtered measured state).
pub(crate) fn output_error(
    prob: &Problem,
    theta0: &[f64],
    max_iterations: usize,
) -> Result<Outcome, SimFailure> {
    let p = theta0.len();
    let m = prob.a.nrows();
    let rows = horizon_rows(prob);
    let mut x0 = vec![[0.0; 4]; rows.len()];
    let mut sim = Sim::with_capacity(m / 2);
    let mut r = Vec::with_capacity(m);
    // Joint weights from the LS θ's fit, held fixed so the cost is one function.
    oe_residual(prob, theta0, &x0, [1.0, 1.0], &mut sim, &mut r)?;
    let rms = fit_rms(prob, &sim);
    let w = rms.map(|v| if v > 0.0 { 1.0 / v } else { 1.0 });
    oe_residual(prob, theta0, &x0, w, &mut sim, &mut r)?;
    let mut theta = theta0.to_vec();
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut converged = false;
    let mut note = None;
    let mut rp = Vec::with_capacity(m);
    let mut jt = DMatrix::zeros(m, p);
    let mut jx = DMatrix::zeros(m, 4);
    let mut scale = vec![1.0; p];
    let mut fresh = false;
    while iterations < max_iterations {
        if !fresh {
            if let Err(e) = oe_jacobian(prob, &theta, &x0, w, &r, &mut jt, &mut jx, &mut scale) {
                note = Some(format!(
                    "the Jacobian's model could not be simulated at t = {:.3} s; the last θ is kept",
                    e.t
                ));
                break;
            }
            fresh = true;
        }
        iterations += 1;
        let Some((dt, dx)) = oe_step(&jt, &jx, &r, &rows, lambda) else {
            lambda *= 10.0;
            continue;
        };
        let trial: Vec<f64> = (0..p).map(|j| theta[j] + dt[j] / scale[j]).collect();
        let trial_x0: Vec<[f64; 4]> = x0
            .iter()
            .zip(&dx)
            .map(|(a, d)| [a[0] + d[0], a[1] + d[1], a[2] + d[2], a[3] + d[3]])
            .collect();
        let ok = oe_residual(prob, &trial, &trial_x0, w, &mut sim, &mut rp).is_ok();
        let trial_cost: f64 = if ok {
            rp.iter().map(|v| v * v).sum()
        } else {
            f64::INFINITY
        };
        if trial_cost < cost {
            let change = relative_change(&trial, &theta);
            let decrease = (cost - trial_cost) / cost.max(1e-300);
            theta = trial;
            x0 = trial_x0;
            cost = trial_cost;
            std::mem::swap(&mut r, &mut rp);
            lambda = (lambda / 10.0).max(1e-12);
            fresh = false;
            if change < TOLERANCE || decrease < 1e-12 {
                converged = true;
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e10 {
                // No step lowers the cost: a minimum to the precision of the Jacobian.
                converged = true;
                break;
            }
        }
    }
    if !converged && note.is_none() {
        note = Some(format!(
            "θ still moved by more than {TOLERANCE:e} (relative) after {iterations} iterations"
        ));
    }
    // Covariance at the final point: θ's columns with each horizon's initial-state columns
    // projected out, clustered by horizon.
    let ok = fresh || oe_jacobian(prob, &theta, &x0, w, &r, &mut jt, &mut jx, &mut scale).is_ok();
    let theta_std = if ok {
        let mut g = DMatrix::zeros(p, p);
        let mut scores = Vec::with_capacity(rows.len());
        for range in &rows {
            let jt_s = jt.rows(range.start, range.len());
            let jx_s = jx.rows(range.start, range.len());
            let r_s = DVector::from_column_slice(&r[range.clone()]);
            let a_s = jx_s.transpose() * jx_s;
            let proj = match a_s.try_inverse() {
                Some(a_inv) => jt_s - jx_s * (a_inv * (jx_s.transpose() * jt_s)),
                None => jt_s.into_owned(),
            };
            g += proj.transpose() * &proj;
            scores.push(proj.transpose() * r_s);
        }
        match g.try_inverse() {
            Some(g_inv) => sandwich(&g_inv, &scores, &scale),
            None => vec![f64::NAN; p],
        }
    } else {
        vec![f64::NAN; p]
    };
    Ok(Outcome {
        theta,
        theta_std,
        iterations,
        converged,
        note,
    })
}

/// The fits (LS, refined) of a finished refinement, rad RMS per joint.
pub(crate) fn fits(prob: &Problem, ls: &[f64], refined: &[f64]) -> [[f64; 2]; 2] {
    let mut sim = Sim::with_capacity(prob.a.nrows() / 2);
    let mut one = |t: &[f64]| match simulate(prob, t, &mut sim) {
        Ok(()) => fit_rms(prob, &sim),
        Err(_) => [f64::NAN; 2],
    };
    [one(ls), one(refined)]
}

/// The number of horizons (for the report).
pub(crate) fn horizon_count(prob: &Problem) -> usize {
    horizons(prob)
}

/// Checks the refinement's options.
pub(crate) fn check(horizon_s: f64, max_iterations: usize, step: f64) -> Result<usize, Error> {
    if !(horizon_s.is_finite() && horizon_s > 0.0 && horizon_s <= MAX_HORIZON_S) {
        return Err(Error::Options(format!(
            "--horizon {horizon_s}: must be a number of seconds in (0, {MAX_HORIZON_S}]"
        )));
    }
    let samples = (horizon_s / step).round() as usize;
    if samples < MIN_HORIZON_SAMPLES {
        return Err(Error::Options(format!(
            "--horizon {horizon_s} s is {samples} samples at the log's step of {step} s: at least {MIN_HORIZON_SAMPLES} are needed"
        )));
    }
    if max_iterations == 0 || max_iterations > MAX_ITERATIONS {
        return Err(Error::Options(format!(
            "--max-iterations {max_iterations}: must be in 1..={MAX_ITERATIONS}"
        )));
    }
    Ok(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The regressor-read dynamics are robot-model's forward dynamics (torque form) and
    /// K_a⁻¹ of them in the voltage form.
    #[test]
    fn acceleration_is_the_forward_dynamics_in_both_forms() {
        let theta = robot_model::PhysicalParams::default().base_parameters();
        let q = Vector2::new(0.4, 1.1);
        let qd = Vector2::new(-0.7, 0.9);
        let tau = Vector2::new(3.0, -1.5);
        let want = robot_model::forward_dynamics(&theta, &q, &qd, &tau).unwrap();
        let visc = Friction::Viscous;
        let got = acceleration(
            Form::Torque,
            visc,
            theta.as_slice(),
            &Trig::new(&q),
            &qd,
            &tau,
        )
        .unwrap();
        assert!((got - want).amax() < 1e-12, "{got} {want}");
        let k_a = Vector2::new(4.0, 2.5);
        let tv = robot_model::voltage_parameters(&theta, &k_a);
        let v = Vector2::new(tau[0] / k_a[0], tau[1] / k_a[1]);
        let got = acceleration(
            Form::Voltage,
            Friction::Viscous,
            tv.as_slice(),
            &Trig::new(&q),
            &qd,
            &v,
        )
        .unwrap();
        assert!((got - want).amax() < 1e-12, "{got} {want}");
        // A non-physical θ (no inertia) has no dynamics to simulate.
        assert!(acceleration(Form::Torque, visc, &[0.0; 8], &Trig::new(&q), &qd, &tau).is_none());
    }

    /// With Coulomb friction the model's q̈ is the forward dynamics under τ less
    /// F_c tanh(q̇/ε), at the parameters of robot_model's two-link-coulomb arm.
    #[test]
    fn acceleration_with_coulomb_friction_subtracts_its_torque() {
        let theta = robot_model::PhysicalParams::default().base_parameters();
        let f_c = Vector2::new(0.4, 0.2);
        let tc = robot_model::coulomb_parameters(&theta, &f_c);
        let q = Vector2::new(0.4, 1.1);
        let qd = Vector2::new(-0.7, 0.004);
        let tau = Vector2::new(3.0, -1.5);
        let s = qd.map(|v| robot_model::smooth_sign(v, COULOMB_SIGN_WIDTH));
        let want =
            robot_model::forward_dynamics(&theta, &q, &qd, &(tau - f_c.component_mul(&s))).unwrap();
        let coulomb = |p: &[f64]| {
            acceleration(
                Form::Torque,
                Friction::Coulomb,
                p,
                &Trig::new(&q),
                &qd,
                &tau,
            )
            .unwrap()
        };
        let got = coulomb(tc.as_slice());
        assert!((got - want).amax() < 1e-12, "{got} {want}");
        // F_c = 0 is the viscous arm.
        let zero = robot_model::coulomb_parameters(&theta, &Vector2::zeros());
        let plain = robot_model::forward_dynamics(&theta, &q, &qd, &tau).unwrap();
        let got = coulomb(zero.as_slice());
        assert!((got - plain).amax() < 1e-12, "{got} {plain}");
    }

    #[test]
    fn names_round_trip_and_bad_options_name_themselves() {
        for r in [
            Refinement::None,
            Refinement::InstrumentalVariables,
            Refinement::OutputError,
        ] {
            assert_eq!(Refinement::parse(r.as_str()), Ok(r));
        }
        assert!(
            Refinement::parse("ls")
                .unwrap_err()
                .contains("none, iv, oe")
        );
        assert!(check(0.2, 20, 1e-3).is_ok());
        for (h, it) in [
            (0.0, 20),
            (f64::NAN, 20),
            (6.0, 20),
            (0.002, 20),
            (0.2, 0),
            (0.2, 1000),
        ] {
            let e = check(h, it, 1e-3).unwrap_err().to_string();
            assert!(
                e.contains("--horizon") || e.contains("--max-iterations"),
                "{e}"
            );
        }
    }
}
