//! `amca excite`: a Fourier path that excites the arm's dynamics for identification. It
//! minimises the condition number of the stacked regressor Y(q, q̇, q̇, q̈) along the path
//! (through the scenario's arm and camera) within the sensor, the joint-speed limit and
//! V_max, and starts at rest at y(0).

use crate::ScenarioError;
use crate::scenario::{Scenario, ScenarioFile};
use crate::task_path::{FourierSection, PathKind, joint_motion};
use nalgebra::{SMatrix, Vector2};
use rand::Rng;
use trajectory::{Fourier, Path, TaskPath};

/// What to design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExciteOptions {
    /// The run's duration (the log's), s.
    pub duration: f64,
    /// Harmonics K of the path (2 to 16; the first is fixed by the start at rest).
    pub harmonics: usize,
    /// The period, s (default: the duration divided into periods of about 10 s).
    pub period: Option<f64>,
    /// Random directions tried before the local search.
    pub candidates: usize,
    /// The seed of the search (the design is a function of the scenario and the options).
    pub seed: u64,
}

impl Default for ExciteOptions {
    fn default() -> Self {
        Self {
            duration: 60.0,
            harmonics: 5,
            period: None,
            candidates: 64,
            seed: 1,
        }
    }
}

/// The fraction of each limit the designed path may use: the sensor less a margin of 5 %
/// of its smaller side, |sin q2| ≥ 2 × `NEAR_SINGULAR_SIN_Q2`, half the joint-speed limit
/// (at most 3 rad/s) and 70 % of V_max for the feedforward of the scenario's arm, leaving
/// the rest to the feedback.
pub const VOLTAGE_SHARE: f64 = 0.7;
/// See [`VOLTAGE_SHARE`].
pub const SENSOR_MARGIN: f64 = 0.05;
/// See [`VOLTAGE_SHARE`], rad/s.
pub const MAX_EXCITATION_SPEED: f64 = 3.0;

/// A designed excitation.
#[derive(Debug, Clone, PartialEq)]
pub struct Excitation {
    /// The scenario given, with `[task]` following the designed path for `duration`.
    pub file: ScenarioFile,
    /// The condition number of the stacked, column-normalised regressor along it.
    pub condition: f64,
    /// The same along the scenario's own path over the same duration.
    pub paper_condition: f64,
    /// The fundamental ω, rad/s.
    pub omega: f64,
    /// The peak |V_i| of the feedforward along the path, V.
    pub peak_volts: [f64; 2],
    /// The peak |q̇_i| along the path, rad/s.
    pub peak_speed: [f64; 2],
}

impl Excitation {
    /// One line: both condition numbers, the harmonics, ω and the peaks (what `amca excite`
    /// prints, and the comment atop the scenario it writes).
    pub fn summary(&self, duration: f64) -> String {
        format!(
            "condition number of the stacked regressor over {} s: {:.3} along the designed path, {:.3} along the scenario's own ({} harmonics, ω = {:.6} rad/s, peak |V| = [{:.2}, {:.2}] V, peak |q̇| = [{:.3}, {:.3}] rad/s)",
            duration,
            self.condition,
            self.paper_condition,
            self.file.task.fourier.as_ref().map_or(0, |f| f.sin.len()),
            self.omega,
            self.peak_volts[0],
            self.peak_volts[1],
            self.peak_speed[0],
            self.peak_speed[1]
        )
    }

    /// The scenario file's text that follows the designed path, with the summary and its
    /// source (`from`) as a comment.
    pub fn scenario_text(&self, from: &str, duration: f64) -> String {
        format!(
            "# Excitation designed by `amca excite` from {from} (docs/identification.md):\n# {}\n\n{}",
            self.summary(duration),
            crate::resolved::to_commented_toml(&self.file)
        )
    }

    /// What `amca excite --json` prints: `condition_number`, `scenario_condition_number`,
    /// `omega`, `duration`, `peak_volts`, `peak_speed`, `fourier` (the `[task.fourier]`
    /// table).
    pub fn to_json(&self, duration: f64) -> serde_json::Value {
        serde_json::json!({
            "condition_number": self.condition,
            "scenario_condition_number": self.paper_condition,
            "omega": self.omega,
            "duration": duration,
            "peak_volts": self.peak_volts,
            "peak_speed": self.peak_speed,
            "fourier": self.file.task.fourier,
        })
    }
}

/// Why no excitation was designed.
#[derive(Debug, thiserror::Error)]
pub enum ExciteError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An option is out of range.
    #[error("{0}")]
    Options(String),
    /// No path of the kind fits the limits.
    #[error("{0}")]
    Infeasible(String),
}

/// The limits a candidate path is held to.
struct Limits {
    lo: Vector2<f64>,
    hi: Vector2<f64>,
    speed: f64,
    volts: f64,
}

/// What following a path over [0, horizon] takes: the normal matrix of the stacked
/// regressor and the peaks, or `None` when it leaves the limits.
struct Along {
    normal: SMatrix<f64, 8, 8>,
    peak_volts: [f64; 2],
    peak_speed: [f64; 2],
}

/// Which limit the arm at rest at y(0) already breaks (then no path from it can keep
/// them): y(0) within the sensor's margin, the elbow near its singularity, or holding the
/// arm against gravity taking more than the voltage share.
fn at_rest_problem(l: &Limits, sc: &Scenario) -> Option<String> {
    let y0 = sc.y0();
    if (0..2).any(|i| y0[i] < l.lo[i] || y0[i] > l.hi[i]) {
        return Some(format!(
            "y(0) lies within {:.0} px ({:.0} % of the sensor's smaller side) of its edge",
            l.lo[0],
            100.0 * SENSOR_MARGIN
        ));
    }
    let q0 = sc.q0();
    if q0[1].sin().abs() < 2.0 * crate::NEAR_SINGULAR_SIN_Q2 {
        return Some(format!(
            "|sin q2(0)| = {:.3} is below {:.2}, too near the elbow's singularity",
            q0[1].sin().abs(),
            2.0 * crate::NEAR_SINGULAR_SIN_Q2
        ));
    }
    let zero = nalgebra::Vector2::zeros();
    let tau = robot_model::general_regressor(&q0, &zero, &zero, &zero) * sc.plant().general_theta();
    let k_a = sc.k_a();
    let v = [(tau[0] / k_a[0]).abs(), (tau[1] / k_a[1]).abs()];
    (v[0] > l.volts || v[1] > l.volts).then(|| {
        format!(
            "holding the arm against gravity at q(0) takes [{:.2}, {:.2}] V, above {:.2} V ({:.0} % of V_max)",
            v[0],
            v[1],
            l.volts,
            100.0 * VOLTAGE_SHARE
        )
    })
}

fn follow(
    path: &TaskPath<2>,
    horizon: f64,
    samples: usize,
    l: Option<&Limits>,
    sc: &Scenario,
) -> Option<Along> {
    let camera = sc.camera();
    let geometry = sc.geometry();
    let theta = sc.plant().general_theta();
    let k_a = sc.k_a();
    let elbow = sc.q0()[1].sin();
    let mut q1_near = sc.q0()[0];
    let mut out = Along {
        normal: SMatrix::zeros(),
        peak_volts: [0.0; 2],
        peak_speed: [0.0; 2],
    };
    for i in 0..samples {
        let t = horizon * i as f64 / samples as f64;
        let s = path.sample(t);
        if let Some(l) = l
            && (s.position.iter().zip(l.lo.iter()).any(|(y, lo)| y < lo)
                || s.position.iter().zip(l.hi.iter()).any(|(y, hi)| y > hi))
        {
            return None;
        }
        let (q, qd, qdd) = joint_motion(camera, &geometry, &s, elbow, q1_near).ok()?;
        if l.is_some() && q[1].sin().abs() < 2.0 * crate::NEAR_SINGULAR_SIN_Q2 {
            return None;
        }
        q1_near = q[0];
        let y = robot_model::regressor(&q, &qd, &qd, &qdd);
        let tau = robot_model::general_regressor(&q, &qd, &qd, &qdd) * theta;
        for j in 0..2 {
            out.peak_volts[j] = out.peak_volts[j].max((tau[j] / k_a[j]).abs());
            out.peak_speed[j] = out.peak_speed[j].max(qd[j].abs());
        }
        if let Some(l) = l
            && (out.peak_volts.iter().any(|v| *v > l.volts)
                || out.peak_speed.iter().any(|v| *v > l.speed))
        {
            return None;
        }
        out.normal += y.transpose() * y;
    }
    Some(out)
}

/// The condition number of the stacked regressor whose normal matrix is `n`, its columns
/// scaled to unit norm: √(λ_max/λ_min) of D^{-1/2} N D^{-1/2}.
fn condition(n: &SMatrix<f64, 8, 8>) -> f64 {
    let d = n
        .diagonal()
        .map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
    let scaled = SMatrix::<f64, 8, 8>::from_fn(|i, j| n[(i, j)] * d[i] * d[j]);
    let ev = scaled.symmetric_eigenvalues();
    let (max, min) = (ev.max(), ev.min());
    if min > 0.0 && max.is_finite() {
        (max / min).sqrt()
    } else {
        f64::INFINITY
    }
}

/// The condition number of the stacked, column-normalised regressor along `path` over
/// `horizon` s (every 10 ms, at least 200 samples), through the scenario's arm and camera;
/// infinite when some point is out of reach.
pub fn path_condition(sc: &Scenario, path: &TaskPath<2>, horizon: f64) -> f64 {
    let samples = ((horizon / 0.01).ceil() as usize).clamp(200, 100_000);
    follow(path, horizon, samples, None, sc).map_or(f64::INFINITY, |a| condition(&a.normal))
}

/// The Fourier coefficients of free parameters `x` (a_k, b_k for k = 2..K, each [u, v]),
/// scaled by `s`, with harmonic 1 set so that ẏ_d(0) = ÿ_d(0) = 0:
/// a_1 = −Σ k a_k, b_1 = −Σ k² b_k.
fn coefficients(x: &[f64], k: usize, s: f64) -> Vec<(Vector2<f64>, Vector2<f64>)> {
    let mut c = vec![(Vector2::zeros(), Vector2::zeros()); k];
    for h in 2..=k {
        let o = 4 * (h - 2);
        let a = Vector2::new(x[o], x[o + 1]) * s;
        let b = Vector2::new(x[o + 2], x[o + 3]) * s;
        c[h - 1] = (a, b);
        c[0].0 -= a * h as f64;
        c[0].1 -= b * (h * h) as f64;
    }
    c
}

/// Designs the excitation of `file`'s scenario (see the module's doc).
pub fn excite(file: &ScenarioFile, opts: &ExciteOptions) -> Result<Excitation, ExciteError> {
    let bad = |m: String| Err(ExciteError::Options(m));
    if !(opts.duration.is_finite() && opts.duration > 0.0) {
        return bad(format!("--duration {}: must be positive", opts.duration));
    }
    if !(2..=trajectory::MAX_HARMONICS).contains(&opts.harmonics) {
        return bad(format!(
            "--harmonics {}: must be 2 to {} (the first is fixed by the start at rest)",
            opts.harmonics,
            trajectory::MAX_HARMONICS
        ));
    }
    let period = opts
        .period
        .unwrap_or_else(|| opts.duration / (opts.duration / 10.0).round().max(1.0));
    if !(period.is_finite() && period > 0.0 && period <= opts.duration * (1.0 + 1e-12)) {
        return bad(format!(
            "--period {period}: must be positive and at most the duration {} s",
            opts.duration
        ));
    }
    if !(1..=10_000).contains(&opts.candidates) {
        return bad(format!(
            "--candidates {}: must be 1 to 10000",
            opts.candidates
        ));
    }
    let mut base = file.clone();
    base.task.duration = opts.duration;
    let sc = Scenario::build(&base)?;
    let paper_path = sc
        .path_spec()
        .start(&sc.y0())
        .map_err(|e| ExciteError::Infeasible(e.to_string()))?;
    let paper_condition = path_condition(&sc, &paper_path, opts.duration);

    let res = base.camera.resolution;
    let margin = SENSOR_MARGIN * (res[0].min(res[1]) as f64);
    let limits = Limits {
        lo: Vector2::new(margin, margin),
        hi: Vector2::new(res[0] as f64 - margin, res[1] as f64 - margin),
        speed: (0.5 * sc.max_joint_speed()).min(MAX_EXCITATION_SPEED),
        volts: VOLTAGE_SHARE * sc.v_max(),
    };
    if let Some(why) = at_rest_problem(&limits, &sc) {
        return Err(ExciteError::Infeasible(format!(
            "no path starting at rest at y(0) = ({:.1}, {:.1}) px can stay within the limits: {why}",
            sc.y0()[0],
            sc.y0()[1]
        )));
    }
    let omega = 2.0 * std::f64::consts::PI / period;
    let k = opts.harmonics;
    let n = 4 * (k - 1);
    let samples = (20 * k).max(100);
    let y0 = sc.y0();
    // The path of free parameters x at scale s, anchored at y(0).
    let path_of = |x: &[f64], s: f64| -> Option<TaskPath<2>> {
        let f = Fourier::new(Vector2::zeros(), omega, &coefficients(x, k, s)).ok()?;
        Some(TaskPath::Fourier(f.through_at_zero(&y0).ok()?))
    };
    let cost = |x: &[f64], s: f64| -> Option<(f64, Along)> {
        let p = path_of(x, s)?;
        let a = follow(&p, period, samples, Some(&limits), &sc)?;
        Some((condition(&a.normal), a))
    };
    // The largest feasible scale of direction x (bisection; feasibility is taken as
    // monotone in the amplitude), in px of the largest coefficient.
    let reach = res[0].max(res[1]) as f64;
    let best_scale = |x: &[f64]| -> Option<(f64, f64)> {
        let norm = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if norm == 0.0 {
            return None;
        }
        let (mut lo, mut hi) = (0.0, reach / norm);
        for _ in 0..12 {
            let mid = 0.5 * (lo + hi);
            if cost(x, mid).is_some() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        (lo > 0.0)
            .then_some(lo)
            .and_then(|s| cost(x, s).map(|(c, _)| (c, s)))
    };
    let mut rng = sim::stream(opts.seed, 0);
    let mut draw = |scale: f64| -> f64 { scale * (2.0 * rng.random::<f64>() - 1.0) };
    let mut best: Option<(f64, Vec<f64>)> = None;
    for _ in 0..opts.candidates {
        // Harmonic h's coefficients drawn ∝ 1/h²: a smooth path is what an arm follows.
        let x: Vec<f64> = (0..n)
            .map(|i| draw(1.0 / ((i / 4 + 2) as f64).powi(2)))
            .collect();
        if let Some((c, s)) = best_scale(&x) {
            let x: Vec<f64> = x.iter().map(|v| v * s).collect();
            if best.as_ref().is_none_or(|(bc, _)| c < *bc) {
                best = Some((c, x));
            }
        }
    }
    let Some((mut best_c, mut best_x)) = best else {
        return Err(ExciteError::Infeasible(format!(
            "no Fourier path of {k} harmonics with a {period} s period starting at rest at y(0) stays within the sensor, the reach, {:.2} rad/s and {:.2} V",
            limits.speed, limits.volts
        )));
    };
    // Local search: perturb, take the largest feasible scale, keep what lowers the
    // condition number; the step shrinks when nothing does.
    let mut step = 0.3;
    for _ in 0..(8 * opts.candidates).min(2000) {
        let amp = best_x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let x: Vec<f64> = best_x.iter().map(|v| v + draw(step * amp)).collect();
        match best_scale(&x) {
            Some((c, s)) if c < best_c => {
                best_c = c;
                best_x = x.iter().map(|v| v * s).collect();
            }
            _ => step *= 0.97,
        }
        if step < 1e-3 {
            break;
        }
    }
    let Some(path) = path_of(&best_x, 1.0) else {
        return Err(ExciteError::Infeasible(
            "the designed path is not finite".into(),
        ));
    };
    let along = follow(
        &path,
        opts.duration,
        ((opts.duration / 0.01) as usize).max(200),
        None,
        &sc,
    )
    .ok_or_else(|| ExciteError::Infeasible("the designed path leaves the arm's reach".into()))?;
    let coefficients = coefficients(&best_x, k, 1.0);
    base.task.path = PathKind::Fourier;
    base.task.fourier = Some(FourierSection {
        omega,
        sin: coefficients.iter().map(|(a, _)| [a[0], a[1]]).collect(),
        cos: coefficients.iter().map(|(_, b)| [b[0], b[1]]).collect(),
        centre: None,
    });
    // The path as the scenario builds it (anchored at y(0)) is the one measured.
    let written = Scenario::build(&base)?;
    let written_path = written
        .path_spec()
        .start(&written.y0())
        .map_err(|e| ExciteError::Infeasible(e.to_string()))?;
    Ok(Excitation {
        condition: path_condition(&written, &written_path, opts.duration),
        paper_condition,
        omega,
        peak_volts: along.peak_volts,
        peak_speed: along.peak_speed,
        file: base,
    })
}
