//! # identify: the arm's base parameters from its own logs (spec 8)
//!
//! A user of adaptive control does not know the arm's masses, inertias and friction; this
//! crate finds the base parameters θ from logs of the arm moving, so that `amca check` and
//! `amca tune` can judge gains for it.
//!
//! **The model.** Torque form: τ = K̂_a V (the amplifier gains the scenario believes) and
//! τ_k = Y(q, q̇, q̇, q̈)_k θ, stacked over the samples (θ ∈ R⁸, [`THETA_PARAMETERS`]).
//! Voltage form: V_i = Y_v,i θ_v, each row on its own parameters (θ_v ∈ R¹¹,
//! [`VOLTAGE_PARAMETERS`]): θ/k_ai, which fixes θ and K_a only up to one common scale.
//! With [`Friction::Coulomb`] (torque form only) θ ∈ R¹⁰ adds F_c1, F_c2 of the torque
//! F_ci tanh(q̇_i/ε): robot_model's two-link-coulomb model ([`COULOMB_PARAMETERS`]), whose
//! θ̂ it can be; a log that never moves a joint faster than ε does not determine them.
//!
//! **The signals.** q is low-passed with zero phase ([`filter::filtfilt`], a Butterworth
//! of order 2 run both ways, default cutoff [`DEFAULT_CUTOFF_HZ`]), q̇ and q̈ are its
//! central differences, and the command gets the same filter. A command of row k is held
//! from t_k to t_{k+1} (run.csv's order), so the acceleration centred on t_k is driven by
//! the mean of u_{k−1} and u_k; that mean is the command of row k in the regression. The
//! filter's edges ([`filter::edge`] samples at each end) are dropped.
//!
//! **The estimate.** Least squares on the column-scaled stacked regressor (QR), then
//! weighted by each joint's residual RMS (two steps). Standard deviations are the
//! weighted estimate's, scaled by √(f_s / 2 f_c) because filtered residuals are correlated
//! over about f_s / 2 f_c samples: an approximation (for white noise on the torque side
//! this filter's exact inflation is about 1.2 f_s / 2 f_c, so they are ~10 % low; for
//! encoder noise they are conservative) that covers noise, not the bias of a poorly
//! exciting path. The condition number is that of the column-scaled (then joint-weighted)
//! regressor; above [`MAX_CONDITION`] the log does not determine θ, and the parameters of
//! the weakest direction are named.
//!
//! **The refinement** ([`refine`], [`Options::refine`]): least squares is biased when the
//! encoders' noise is in the regressor (and, in closed loop, in the command too); by
//! default θ is refined by instrumental variables (IDIM-IV: instruments from the model
//! simulated under the logged commands over short horizons restarted from the filtered
//! state), or by output error, or not at all. [`Identified::refinement`] keeps the LS
//! estimate beside the refined one. θ is then checked for a physical arm ([`consistency`]).
//!
//! ```
//! # use identify::{Form, Options, Refinement};
//! let o = Options::default();
//! assert_eq!(o.form, Form::Torque);
//! assert_eq!(o.friction, identify::Friction::Viscous);
//! assert_eq!(o.cutoff_hz, identify::DEFAULT_CUTOFF_HZ);
//! assert_eq!(o.refine, Refinement::InstrumentalVariables);
//! ```

pub mod camera;
pub mod filter;
pub mod log;
pub mod refine;

pub use log::{Columns, Log, LogError};
use nalgebra::{DMatrix, DVector, Vector2};
pub use refine::{Refined, Refinement};
use robot_model::{
    COULOMB_PARAMETERS, COULOMB_SIGN_WIDTH, Parameter, THETA_PARAMETERS, Trig, VOLTAGE_PARAMETERS,
};

/// The zero-phase filter's default cutoff, Hz (well above a servo task's motion, well
/// below a 1 kHz log's Nyquist rate).
pub const DEFAULT_CUTOFF_HZ: f64 = 20.0;
/// Above this condition number of the column-scaled regressor the log does not determine
/// θ (its weakest direction is named).
pub const MAX_CONDITION: f64 = 1e6;

/// Which model is identified.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Form {
    /// τ = K̂_a V = Y θ: θ ∈ R⁸ with the amplifier gains known.
    Torque,
    /// V = Y_v θ_v: θ_v ∈ R¹¹ (each row θ/k_ai), no gain needed.
    Voltage,
}

impl Form {
    /// `torque` | `voltage`.
    pub fn as_str(self) -> &'static str {
        match self {
            Form::Torque => "torque",
            Form::Voltage => "voltage",
        }
    }

    /// Its parameters, named.
    pub fn parameters(self) -> &'static [Parameter] {
        match self {
            Form::Torque => &THETA_PARAMETERS,
            Form::Voltage => &VOLTAGE_PARAMETERS,
        }
    }
}

/// Which friction the model has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Friction {
    /// Viscous only: d_i q̇_i (θ7, θ8).
    #[default]
    Viscous,
    /// Viscous and Coulomb: d_i q̇_i + F_ci tanh(q̇_i / ε) with ε =
    /// [`robot_model::COULOMB_SIGN_WIDTH`], θ ∈ R¹⁰ = θ1…θ8, F_c1, F_c2: the parameters of
    /// robot_model's `two-link-coulomb` arm ([`robot_model::TwoLinkCoulombArm`], its regressor
    /// [`robot_model::coulomb_regressor_trig`]). Torque form only.
    Coulomb,
}

impl Friction {
    /// `viscous` | `coulomb` (as the CLI's `--friction` and the JSON name it).
    pub fn as_str(self) -> &'static str {
        match self {
            Friction::Viscous => "viscous",
            Friction::Coulomb => "coulomb",
        }
    }

    /// From [`Friction::as_str`]'s names.
    pub fn parse(s: &str) -> Result<Self, String> {
        match s {
            "viscous" => Ok(Friction::Viscous),
            "coulomb" => Ok(Friction::Coulomb),
            other => Err(format!(
                "friction: `{other}` is not one of viscous, coulomb"
            )),
        }
    }
}

/// The parameters of `form` with `friction`, named: [`Form::parameters`], or
/// robot_model's [`COULOMB_PARAMETERS`] for the torque form with Coulomb friction (the
/// voltage form has no Coulomb variant: [`identify`] refuses it).
pub fn parameters(form: Form, friction: Friction) -> &'static [Parameter] {
    match (form, friction) {
        (Form::Torque, Friction::Coulomb) => &COULOMB_PARAMETERS,
        _ => form.parameters(),
    }
}

/// How to identify.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Torque or voltage form.
    pub form: Form,
    /// Viscous friction only (default) or Coulomb friction too (torque form).
    pub friction: Friction,
    /// The zero-phase filter's cutoff, Hz.
    pub cutoff_hz: f64,
    /// K̂_a, N·m/V (torque form).
    pub k_a: [f64; 2],
    /// The refinement after least squares ([`refine`]).
    pub refine: Refinement,
    /// The refinement's simulation horizon, s.
    pub horizon_s: f64,
    /// The refinement's cap on iterations.
    pub max_iterations: usize,
}

impl Default for Options {
    /// Torque form at [`DEFAULT_CUTOFF_HZ`], unit amplifier gains, refined by instrumental
    /// variables over [`refine::DEFAULT_HORIZON_S`] horizons.
    fn default() -> Self {
        Self {
            form: Form::Torque,
            friction: Friction::Viscous,
            cutoff_hz: DEFAULT_CUTOFF_HZ,
            k_a: [1.0, 1.0],
            refine: Refinement::InstrumentalVariables,
            horizon_s: refine::DEFAULT_HORIZON_S,
            max_iterations: refine::DEFAULT_MAX_ITERATIONS,
        }
    }
}

/// Why the logs identify nothing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A log that cannot be read or used.
    #[error(transparent)]
    Log(#[from] LogError),
    /// An option out of range.
    #[error("{0}")]
    Options(String),
    /// Too few samples left once the filter's edges are dropped.
    #[error(
        "{rows} samples are left once the filter's edges are dropped; {needed} are needed: a longer log"
    )]
    TooShort {
        /// Samples left.
        rows: usize,
        /// Samples needed.
        needed: usize,
    },
    /// The logs do not determine these parameters.
    #[error(
        "the logs do not determine {}: {why}. Log more motion: both joints moving, at several speeds and accelerations and through a range of angles (periodic motion excites best)",
        .parameters.join(", ")
    )]
    NotIdentifiable {
        /// The parameters of the weakest direction.
        parameters: Vec<String>,
        /// Why.
        why: String,
    },
}

impl Options {
    /// The parameters identified: [`parameters`] of the form and friction.
    pub fn parameters(&self) -> &'static [Parameter] {
        parameters(self.form, self.friction)
    }
}

/// The identified parameters and how well the logs determine them.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// The form.
    pub form: Form,
    /// The friction model.
    pub friction: Friction,
    /// θ (or θ_v), in the order of [`Options::parameters`].
    pub theta: Vec<f64>,
    /// One standard deviation of each.
    pub theta_std: Vec<f64>,
    /// Condition number of the column-scaled stacked regressor.
    pub condition_number: f64,
    /// Residual RMS per joint, N·m (torque form) or V (voltage form).
    pub residual_rms: [f64; 2],
    /// Samples in the regression (per joint), over all logs.
    pub samples: usize,
    /// The logs' sample rate, Hz.
    pub rate_hz: f64,
    /// The filter's cutoff, Hz.
    pub cutoff_hz: f64,
    /// What a physical arm could not have (empty when θ is consistent; torque form).
    pub inconsistencies: Vec<String>,
    /// The voltage form's estimates of k_a2 / k_a1, from each parameter the two rows share
    /// (θ2, θ3, θ6): they agree when the model fits.
    pub gain_ratio: Option<[f64; 3]>,
    /// The refinement that produced `theta` from the least-squares estimate (`None` when
    /// [`Refinement::None`] was asked: `theta` is then the LS estimate).
    pub refinement: Option<Refined>,
}

/// The regression's rows of one log: the regressor (2 rows per sample) and the
/// measured side, both filtered alike.
fn rows(log: &Log, opts: &Options) -> (Vec<[f64; 11]>, Vec<f64>, usize, refine::Signals) {
    let rate = 1.0 / log.step;
    let h = log.step;
    let n = log.len();
    let filtered: [Vec<f64>; 2] = [0, 1].map(|i| filter::filtfilt(&log.q[i], opts.cutoff_hz, rate));
    let d: [(Vec<f64>, Vec<f64>); 2] = [0, 1].map(|i| filter::derivatives(&filtered[i], h));
    // The command driving the acceleration centred on t_k: the mean of u_{k−1} and u_k.
    let held: [Vec<f64>; 2] = [0, 1].map(|i| {
        let u = &log.u[i];
        (0..n)
            .map(|k| {
                if k == 0 {
                    u[0]
                } else {
                    0.5 * (u[k - 1] + u[k])
                }
            })
            .collect::<Vec<f64>>()
    });
    let side: [Vec<f64>; 2] = [0, 1].map(|i| filter::filtfilt(&held[i], opts.cutoff_hz, rate));
    let edge = filter::edge(opts.cutoff_hz, rate, n).max(1);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for k in edge..n.saturating_sub(edge) {
        let q = Vector2::new(filtered[0][k], filtered[1][k]);
        let qd = Vector2::new(d[0].0[k], d[1].0[k]);
        let qdd = Vector2::new(d[0].1[k], d[1].1[k]);
        let y = robot_model::regressor(&q, &qd, &qd, &qdd);
        // Y_c: Y's columns and diag(tanh(q̇_i/ε)), as the two-link-coulomb arm has them.
        let yc = (opts.friction == Friction::Coulomb).then(|| {
            robot_model::coulomb_regressor_trig(&Trig::new(&q), &qd, &qd, &qdd, COULOMB_SIGN_WIDTH)
        });
        for i in 0..2 {
            let mut row = [0.0; 11];
            match opts.form {
                Form::Torque if let Some(yc) = &yc => {
                    for j in 0..robot_model::N_THETA_COULOMB {
                        row[j] = yc[(i, j)];
                    }
                    b.push(opts.k_a[i] * side[i][k]);
                }
                Form::Torque => {
                    for j in 0..8 {
                        row[j] = y[(i, j)];
                    }
                    b.push(opts.k_a[i] * side[i][k]);
                }
                Form::Voltage => {
                    let yv = robot_model::voltage_regressor(&y);
                    for j in 0..11 {
                        row[j] = yv[(i, j)];
                    }
                    b.push(side[i][k]);
                }
            }
            a.push(row);
        }
    }
    let samples = a.len() / 2;
    let [d0, d1] = d;
    let signals = refine::Signals {
        q: filtered,
        qd: [d0.0, d1.0],
        q_meas: log.q.clone(),
        u: log.u.clone(),
        start: edge,
        end: edge + samples,
        step: h,
    };
    (a, b, samples, signals)
}

/// θ from `logs` (stacked), as [`Options`] say.
pub fn identify(logs: &[Log], opts: &Options) -> Result<Identified, Error> {
    let p = opts.parameters().len();
    check_friction(opts)?;
    if !(opts.cutoff_hz.is_finite() && opts.cutoff_hz > 0.0) {
        return Err(Error::Options(format!(
            "--cutoff {}: must be a positive number of Hz",
            opts.cutoff_hz
        )));
    }
    let Some(first) = logs.first() else {
        return Err(Error::Options("no log given".into()));
    };
    let rate = 1.0 / first.step;
    check_logs(logs, opts, rate)?;
    if opts.form == Form::Torque && !opts.k_a.iter().all(|k| k.is_finite() && *k > 0.0) {
        return Err(Error::Options(format!(
            "the amplifier gains K̂_a = {:?} must be positive",
            opts.k_a
        )));
    }
    let horizon = match opts.refine {
        Refinement::None => 0,
        _ => refine::check(opts.horizon_s, opts.max_iterations, first.step)?,
    };
    let mut a_rows = Vec::new();
    let mut b = Vec::new();
    let mut samples = 0;
    let mut signals = Vec::with_capacity(logs.len());
    for l in logs {
        let (a, bl, s, sig) = rows(l, opts);
        a_rows.extend(a);
        b.extend(bl);
        samples += s;
        signals.push(sig);
    }
    let needed = 10 * p;
    if samples < needed {
        return Err(Error::TooShort {
            rows: samples,
            needed,
        });
    }
    let m = a_rows.len();
    let a = DMatrix::from_fn(m, p, |r, c| a_rows[r][c]);
    let b = DVector::from_vec(b);
    let names: Vec<String> = opts
        .parameters()
        .iter()
        .map(|q| format!("{} ({})", q.name, q.what))
        .collect();
    // Unexcited columns first: they name themselves.
    let scale: Vec<f64> = (0..p).map(|j| a.column(j).norm()).collect();
    if !scale.iter().all(|s| s.is_finite()) || !b.iter().all(|v| v.is_finite()) {
        return Err(Error::Options(
            "the regressor is not finite over the logs (angles or commands beyond any arm's range?)".into(),
        ));
    }
    let max_scale = scale.iter().cloned().fold(0.0, f64::max);
    let dead: Vec<String> = (0..p)
        // 10⁻⁸ of the largest column: a joint held still leaves rounding-level columns.
        .filter(|&j| scale[j] <= 1e-8 * max_scale.max(1e-300))
        .map(|j| names[j].clone())
        .collect();
    if !dead.is_empty() {
        return Err(Error::NotIdentifiable {
            parameters: dead,
            why: "their regressor columns are zero over the logs (those terms never act)".into(),
        });
    }
    if opts.friction == Friction::Coulomb {
        coulomb_excited(&signals, &names)?;
    }
    // Step 1: ordinary least squares; step 2: rows weighted by each joint's residual RMS.
    let (theta1, _, _) = solve(&a, &b, &scale, &[1.0, 1.0], &names)?;
    let r1 = &b - &a * &theta1;
    let rms1 = joint_rms(&r1);
    let weights = rms1.map(|r| if r > 0.0 { 1.0 / r } else { 1.0 });
    let (theta, cov_unit, cond) = solve(&a, &b, &scale, &weights, &names)?;
    let r = &b - &a * &theta;
    let rms = joint_rms(&r);
    // The weighted residual's variance (1 when the weights are right) and the filter's
    // correlation of neighbouring samples.
    let wr2: f64 = r
        .iter()
        .enumerate()
        .map(|(k, v)| (v * weights[k % 2]).powi(2))
        .sum::<f64>()
        / (m.saturating_sub(p).max(1)) as f64;
    let correlation = (rate / (2.0 * opts.cutoff_hz)).max(1.0);
    let theta_std: Vec<f64> = (0..p)
        .map(|j| (cov_unit[(j, j)] * wr2 * correlation).sqrt())
        .collect();
    let mut theta: Vec<f64> = theta.iter().copied().collect();
    let mut theta_std = theta_std;
    let mut rms = rms;
    let refinement = if opts.refine == Refinement::None {
        None
    } else {
        let prob = refine::Problem {
            form: opts.form,
            friction: opts.friction,
            k_a: opts.k_a,
            signals: &signals,
            a: &a,
            b: &b,
            scale: &scale,
            weights,
            cutoff_hz: opts.cutoff_hz,
            horizon,
        };
        let run = match opts.refine {
            Refinement::OutputError => refine::output_error(&prob, &theta, opts.max_iterations),
            _ => refine::instrumental_variables(&prob, &theta, opts.max_iterations),
        };
        let ls = theta.clone();
        let ls_std = theta_std.clone();
        let (iterations, converged, note) = match run {
            Ok(out) => {
                theta = out.theta;
                theta_std = out.theta_std;
                (out.iterations, out.converged, out.note)
            }
            Err(e) => (
                0,
                false,
                Some(format!(
                    "the least-squares model cannot be simulated (at t = {:.3} s: not a physical arm, or a horizon too long for it); θ is the least-squares estimate",
                    e.t
                )),
            ),
        };
        let th = DVector::from_column_slice(&theta);
        rms = joint_rms(&(&b - &a * &th));
        Some(Refined {
            method: opts.refine,
            iterations,
            converged,
            fit_rms_rad: refine::fits(&prob, &ls, &theta),
            theta_ls: ls,
            theta_ls_std: ls_std,
            horizon_s: horizon as f64 * first.step,
            horizons: refine::horizon_count(&prob),
            note,
        })
    };
    let (inconsistencies, gain_ratio) = match opts.form {
        Form::Torque => (consistency(&theta), None),
        Form::Voltage => (
            Vec::new(),
            Some([
                theta[1] / theta[6],
                theta[2] / theta[7],
                theta[4] / theta[9],
            ]),
        ),
    };
    Ok(Identified {
        form: opts.form,
        friction: opts.friction,
        theta,
        theta_std,
        condition_number: cond,
        residual_rms: rms,
        samples,
        rate_hz: rate,
        cutoff_hz: opts.cutoff_hz,
        inconsistencies,
        gain_ratio,
        refinement,
    })
}

/// The identified model on a held-out log: how well Y θ predicts the measured side
/// (the filtered torque K̂_a V, or V in the voltage form) there.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    /// The log.
    pub name: String,
    /// RMS of the prediction's error per joint, N·m (or V).
    pub residual_rms: [f64; 2],
    /// RMS of the measured side per joint, N·m (or V).
    pub signal_rms: [f64; 2],
    /// 1 − SSE / SST per joint: the share of the measured side's variance the model explains.
    pub r2: [f64; 2],
}

/// θ (of `opts.form`) on `log`, which took no part in the estimate: the same checks as
/// [`identify`] (its rate against `rate_hz`, the cutoff, enough samples left).
pub fn validate(
    log: &Log,
    opts: &Options,
    theta: &[f64],
    rate_hz: f64,
) -> Result<Validation, Error> {
    check_friction(opts)?;
    check_logs(std::slice::from_ref(log), opts, rate_hz)?;
    let (a, b, samples, _) = rows(log, opts);
    let needed = 10 * opts.parameters().len();
    if samples < needed {
        return Err(Error::TooShort {
            rows: samples,
            needed,
        });
    }
    let mut sse = [0.0; 2];
    let mut sum = [0.0; 2];
    let mut sum2 = [0.0; 2];
    let mut n = [0usize; 2];
    for (k, (row, bk)) in a.iter().zip(&b).enumerate() {
        let i = k % 2;
        let pred: f64 = row.iter().zip(theta).map(|(x, t)| x * t).sum();
        sse[i] += (bk - pred).powi(2);
        sum[i] += bk;
        sum2[i] += bk * bk;
        n[i] += 1;
    }
    let per = |v: [f64; 2]| [0, 1].map(|i| v[i] / n[i].max(1) as f64);
    let (mse, mean, ms) = (per(sse), per(sum), per(sum2));
    Ok(Validation {
        name: log.name.clone(),
        residual_rms: mse.map(f64::sqrt),
        signal_rms: ms.map(f64::sqrt),
        r2: [0, 1].map(|i| {
            let var = ms[i] - mean[i] * mean[i];
            if var > 0.0 {
                1.0 - mse[i] / var
            } else {
                f64::NAN
            }
        }),
    })
}

/// The result as `amca identify --json` prints it and Python's `amca.identify` returns
/// it: `form`, `friction` (`viscous` | `coulomb`), `parameters` (name, unit, what, value, std), `theta`, `theta_std`,
/// `condition_number`, `residual_rms`, `samples`, `rate_hz`, `cutoff_hz`, `k_a_hat`,
/// `inconsistencies`, `gain_ratio_k_a2_over_k_a1`, `theta_hat_end`, `validation`, `refine`
/// (`none` | `iv` | `oe`) and `refinement` (null without one; else `method`, `iterations`,
/// `converged`, `horizon_s`, `horizons`, `theta_ls`, `theta_ls_std`, `fit_rms_rad` with
/// `least_squares` and `refined`, `note`): `theta` is the refined estimate, `theta_ls` the
/// least-squares one it started from.
pub fn to_json(
    got: &Identified,
    opts: &Options,
    validations: &[Validation],
    theta_hat_end: Option<&[f64]>,
) -> serde_json::Value {
    let parameters: Vec<serde_json::Value> = opts
        .parameters()
        .iter()
        .enumerate()
        .map(|(j, p)| {
            serde_json::json!({
                "name": p.name,
                "unit": p.unit,
                "what": p.what,
                "value": got.theta[j],
                "std": got.theta_std[j],
            })
        })
        .collect();
    serde_json::json!({
        "form": got.form.as_str(),
        "friction": got.friction.as_str(),
        "parameters": parameters,
        "theta": got.theta,
        "theta_std": got.theta_std,
        "condition_number": got.condition_number,
        "residual_rms": got.residual_rms,
        "samples": got.samples,
        "rate_hz": got.rate_hz,
        "cutoff_hz": got.cutoff_hz,
        "k_a_hat": if got.form == Form::Torque { serde_json::json!(opts.k_a) } else { serde_json::Value::Null },
        "inconsistencies": got.inconsistencies,
        "gain_ratio_k_a2_over_k_a1": got.gain_ratio,
        "theta_hat_end": theta_hat_end,
        "refine": opts.refine.as_str(),
        "refinement": got.refinement.as_ref().map(|r| serde_json::json!({
            "method": r.method.as_str(),
            "iterations": r.iterations,
            "converged": r.converged,
            "horizon_s": r.horizon_s,
            "horizons": r.horizons,
            "theta_ls": r.theta_ls,
            "theta_ls_std": r.theta_ls_std,
            "fit_rms_rad": {
                "least_squares": r.fit_rms_rad[0],
                "refined": r.fit_rms_rad[1],
            },
            "note": r.note,
        })),
        "validation": validations.iter().map(|v| serde_json::json!({
            "log": v.name,
            "residual_rms": v.residual_rms,
            "signal_rms": v.signal_rms,
            "r2": v.r2,
        })).collect::<Vec<_>>(),
    })
}

/// Most samples (per joint, over all logs) one estimate holds: 10⁶ (16.7 min at 1 kHz; the
/// stacked regressor is then about 180 MB).
pub const MAX_SAMPLES: usize = 1_000_000;

/// The logs against the options and each other: one sample rate (`rate`), the cutoff below
/// 0.45 of it, not more than [`MAX_SAMPLES`] in all.
fn check_logs(logs: &[Log], opts: &Options, rate: f64) -> Result<(), Error> {
    let first = &logs[0];
    for l in logs {
        if ((1.0 / l.step) - rate).abs() > 1e-6 * rate {
            return Err(Error::Options(format!(
                "{} is sampled at {:.6} Hz, {} at {:.6} Hz: give logs of one rate",
                l.name,
                1.0 / l.step,
                first.name,
                rate
            )));
        }
        if opts.cutoff_hz >= 0.45 * (1.0 / l.step) {
            return Err(Error::Options(format!(
                "--cutoff {} Hz is not below 0.45 × the sample rate of {} ({:.1} Hz): lower it",
                opts.cutoff_hz,
                l.name,
                0.45 / l.step
            )));
        }
    }
    let total: usize = logs.iter().map(Log::len).sum();
    if total > MAX_SAMPLES {
        return Err(Error::Options(format!(
            "{total} samples in all: one estimate holds at most {MAX_SAMPLES}; give fewer or shorter logs"
        )));
    }
    Ok(())
}

/// The friction model against the form: Coulomb friction is the torque form's only.
fn check_friction(opts: &Options) -> Result<(), Error> {
    if opts.friction == Friction::Coulomb && opts.form != Form::Torque {
        return Err(Error::Options(
            "--friction coulomb needs --form torque: the Coulomb levels are identified as the two-link-coulomb arm's F_c1, F_c2 (N·m), which the voltage form's θ_v (each row θ/k_ai) does not carry".into(),
        ));
    }
    Ok(())
}

/// With Coulomb friction: each joint's filtered speed must leave the smooth sign's linear
/// band |q̇| < ε somewhere, or tanh(q̇/ε) ≈ q̇/ε there and F_ci is not separated from the
/// viscous d_i (nor from nothing).
fn coulomb_excited(signals: &[refine::Signals], names: &[String]) -> Result<(), Error> {
    let mut parameters = Vec::new();
    let mut fastest = [0.0f64; 2];
    for (i, f) in fastest.iter_mut().enumerate() {
        for s in signals {
            for v in &s.qd[i][s.start..s.end] {
                *f = f.max(v.abs());
            }
        }
        if f.is_nan() || *f < COULOMB_SIGN_WIDTH {
            parameters.push(names[8 + i].clone());
            parameters.push(names[6 + i].clone());
        }
    }
    if parameters.is_empty() {
        return Ok(());
    }
    Err(Error::NotIdentifiable {
        parameters,
        why: format!(
            "the joints' filtered speeds reach at most {:.3e} and {:.3e} rad/s: a joint that never leaves the Coulomb term's linear band |q̇| < ε = {} rad/s sees F_c tanh(q̇/ε) ≈ (F_c/ε) q̇, which looks like viscous friction",
            fastest[0], fastest[1], COULOMB_SIGN_WIDTH
        ),
    })
}

/// Per-joint RMS of a stacked residual (rows alternate joint 1, joint 2).
fn joint_rms(r: &DVector<f64>) -> [f64; 2] {
    let mut s = [0.0; 2];
    let mut n = [0usize; 2];
    for (k, v) in r.iter().enumerate() {
        s[k % 2] += v * v;
        n[k % 2] += 1;
    }
    [0, 1].map(|i| (s[i] / n[i].max(1) as f64).sqrt())
}

/// Weighted least squares on the column-scaled regressor by QR: θ, (AᵀWA)⁻¹ (unit
/// weights' covariance) and the condition number; the weakest direction named when the
/// condition number exceeds [`MAX_CONDITION`].
fn solve(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    scale: &[f64],
    weights: &[f64; 2],
    names: &[String],
) -> Result<(DVector<f64>, DMatrix<f64>, f64), Error> {
    let (m, p) = a.shape();
    let aw = DMatrix::from_fn(m, p, |r, c| a[(r, c)] * weights[r % 2] / scale[c]);
    let bw = DVector::from_fn(m, |r, _| b[r] * weights[r % 2]);
    let qr = aw.qr();
    let rm = qr.r();
    let svd = rm.clone().svd(false, true);
    let sv = &svd.singular_values;
    let (smax, smin) = (sv.max(), sv.min());
    let cond = if smin > 0.0 {
        smax / smin
    } else {
        f64::INFINITY
    };
    if cond.is_nan() || cond > MAX_CONDITION {
        let k = sv.imin();
        let v = svd.v_t.as_ref().map(|vt| vt.row(k).transpose());
        let parameters: Vec<String> = match v {
            Some(v) => {
                let vmax = v.amax();
                (0..p)
                    .filter(|&j| v[j].abs() >= 0.3 * vmax)
                    .map(|j| names[j].clone())
                    .collect()
            }
            None => names.to_vec(),
        };
        return Err(Error::NotIdentifiable {
            parameters,
            why: format!(
                "the stacked regressor's condition number is {cond:.3e} (at most {MAX_CONDITION:.0e}): in these logs their effects look alike"
            ),
        });
    }
    let mut qtb = bw;
    qr.q_tr_mul(&mut qtb);
    let qtb = qtb.rows(0, p).into_owned();
    let x = rm
        .solve_upper_triangular(&qtb)
        .ok_or_else(|| Error::NotIdentifiable {
            parameters: names.to_vec(),
            why: "the regressor is singular".into(),
        })?;
    let rinv = rm
        .clone()
        .try_inverse()
        .unwrap_or_else(|| DMatrix::zeros(p, p));
    let cov_scaled = &rinv * rinv.transpose();
    let theta = DVector::from_fn(p, |j, _| x[j] / scale[j]);
    let cov = DMatrix::from_fn(p, p, |i, j| cov_scaled[(i, j)] / (scale[i] * scale[j]));
    Ok((theta, cov, cond))
}

/// What no physical two-link arm has (torque form θ, spec 1.1), one sentence each:
/// [`robot_model::consistency`] (the one definition, which `[robot] theta` uses too) of a
/// θ ∈ R⁸, or of θ ∈ R¹⁰'s first eight with negative Coulomb levels F_c1, F_c2 named
/// beside; empty for another length or when consistent.
pub fn consistency(theta: &[f64]) -> Vec<String> {
    let n = robot_model::N_THETA;
    if theta.len() != n && theta.len() != robot_model::N_THETA_COULOMB {
        return Vec::new();
    }
    let mut out = robot_model::consistency(&robot_model::Theta::from_column_slice(&theta[..n]));
    for (k, f) in theta.iter().enumerate().skip(n) {
        let i = k - n + 1;
        if !f.is_finite() {
            out.push(format!("F_c{i} = {f} is not finite"));
        } else if *f < 0.0 {
            out.push(format!(
                "F_c{i} = {f:.4e} < 0: a negative Coulomb friction of joint {i}"
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use robot_model::ArmModel;

    #[test]
    fn the_reference_arm_is_consistent_and_broken_arms_are_named() {
        let theta = robot_model::PhysicalParams::default().base_parameters();
        assert!(consistency(theta.as_slice()).is_empty());
        let mut bad: Vec<f64> = theta.iter().copied().collect();
        bad[6] = -0.1;
        bad[1] = 10.0 * bad[0];
        let why = consistency(&bad);
        assert!(why.iter().any(|w| w.contains("friction d1")), "{why:?}");
        assert!(
            why.iter().any(|w| w.contains("not positive definite")),
            "{why:?}"
        );
        assert!(why.iter().any(|w| w.contains("θ2²")), "{why:?}");
    }

    #[test]
    fn a_negative_coulomb_level_is_named_like_negative_friction() {
        let theta = robot_model::PhysicalParams::default().base_parameters();
        let mut th: Vec<f64> = theta.iter().copied().collect();
        th.extend([0.2, 0.1]);
        assert!(consistency(&th).is_empty());
        th[9] = -0.05;
        let why = consistency(&th);
        assert_eq!(why.len(), 1, "{why:?}");
        assert!(why[0].contains("F_c2") && why[0].contains("negative Coulomb friction"));
        th[6] = -0.1;
        let why = consistency(&th);
        assert!(why.iter().any(|w| w.contains("friction d1")), "{why:?}");
        assert_eq!(
            parameters(Form::Torque, Friction::Coulomb),
            &robot_model::TwoLinkCoulombArm::PARAMETERS[..]
        );
    }
}
