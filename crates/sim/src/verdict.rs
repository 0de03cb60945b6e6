//! The task verdict of a run: did the servo do its job, and did it do it cleanly?
//!
//! A run can finish with status `ok` while the loop is broken: the command saturating most
//! of the time, chattering at the control rate, θ̂ drifting to thousands of times the true
//! values, or the target never reached. The verdict names each of these from the per-step
//! records ([`StepRecord`]), streaming and in constant memory ([`VerdictAccumulator`]),
//! and is stored in [`Summary::verdict`](crate::Summary).
//!
//! | criterion | fails when | default |
//! |---|---|---|
//! | `reached` | the final distance ‖y_true − y_f‖ > tolerance | 1 px |
//! | `settled` | ‖y_true − y_f‖ does not stay ≤ tolerance for the last `hold` s | 0.5 s |
//! | `saturation` | the fraction of steps with an axis saturated > bound | 1 % |
//! | `chatter` | sign changes of ΔV (|ΔV| > 5 % V_max) on > 30 % of the steps | 0.3 / h per second |
//! | `drift` | max_t ‖θ̂(t)‖ > 5 · max(‖θ‖, ‖θ̂(0)‖) | 5 |
//! | `timing` | no control step, or the run ends before t_f | — |
//!
//! The distances are measured on the *true* projection y_true (the distance to the target),
//! not on the tracking error e = y − y_d of the held frame. The thresholds are justified
//! from the paper run in `docs/tuning.md` ("The verdict"): there ΔV changes sign (with
//! |ΔV| > 0.5 V) on 7.7 % and 9.3 % of the steps and max ‖θ̂‖ = 0.52 ‖θ‖, against 68–100 %
//! and 64–430 ‖θ‖ in the broken runs of issue 18.
//!
//! ```
//! let scenario = sim::Scenario::from_toml("").unwrap(); // the paper run
//! let outcome = sim::run(&scenario, &mut ());
//! let v = &outcome.summary.verdict;
//! assert!(v.pass, "{:?}", v.failed);
//! assert!(v.final_distance < 1.0);
//! ```

use crate::StepRecord;
use serde::{Deserialize, Serialize};

/// The thresholds of the verdict (see the module docs for their justification).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VerdictCriteria {
    /// Distance to the target counted as reached, px.
    pub tolerance: f64,
    /// How long the distance must stay under the tolerance at the end of the run, s
    /// (capped at half the run).
    pub hold: f64,
    /// Largest tolerated fraction of steps with an axis saturated.
    pub max_saturated_fraction: f64,
    /// A step counts for chatter only when |ΔV_i| exceeds this fraction of V_max.
    pub chatter_deadband: f64,
    /// Chatter is detected when ΔV_i changes sign on more than this fraction of the control
    /// steps (i.e. more than `max_chatter_fraction / h` sign changes per second).
    pub max_chatter_fraction: f64,
    /// θ̂ drifts when max_t ‖θ̂(t)‖ exceeds this multiple of max(‖θ‖, ‖θ̂(0)‖).
    pub drift_ratio: f64,
}

impl Default for VerdictCriteria {
    fn default() -> Self {
        Self {
            tolerance: 1.0,
            hold: 0.5,
            max_saturated_fraction: 0.01,
            chatter_deadband: 0.05,
            max_chatter_fraction: 0.3,
            drift_ratio: 5.0,
        }
    }
}

/// What the verdict needs to know about the run besides its records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VerdictContext {
    /// The target y_f, px.
    pub target: [f64; 2],
    /// Duration of the path, s.
    pub t_f: f64,
    /// Scheduled duration of the run, s.
    pub duration: f64,
    /// Control period h, s.
    pub period: f64,
    /// Amplifier input limit, V.
    pub v_max: f64,
    /// ‖θ‖ of the true parameters in the controller's parameterisation.
    pub theta_norm: f64,
    /// ‖θ̂(0)‖.
    pub theta_hat0_norm: f64,
}

impl VerdictContext {
    /// The context of a scenario.
    pub fn of(sc: &crate::Scenario) -> Self {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let target = sc.target();
        Self {
            target: [target[0], target[1]],
            t_f: sc.t_f(),
            duration: sc.duration(),
            period: sc.period(),
            v_max: sc.v_max(),
            theta_norm: norm(&sc.true_parameters()),
            theta_hat0_norm: norm(sc.theta_hat0()),
        }
    }
}

/// The task verdict of one run (`summary.json` → `verdict`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Verdict {
    /// Every criterion holds and the run finished.
    pub pass: bool,
    /// The criteria that failed, by name (`reached`, `settled`, `saturation`, `chatter`,
    /// `drift`, `timing`, `finished`), in that order.
    pub failed: Vec<String>,
    /// One plain sentence per failed criterion (what `amca run` prints as a warning).
    pub warnings: Vec<String>,
    /// ‖y_true − y_f‖ ≤ tolerance at the last step.
    pub reached: bool,
    /// ‖y_true − y_f‖ at the last step, px (NaN without steps).
    pub final_distance: f64,
    /// The distance stayed under the tolerance for the hold time at the end.
    pub settled: bool,
    /// The time after which ‖y_true − y_f‖ ≤ tolerance until the end, s (None if the last
    /// step is outside).
    pub settling_time: Option<f64>,
    /// Fraction of steps in which an axis saturated.
    pub saturated_fraction: f64,
    /// Sign changes of ΔV per second (the larger of the two axes), 1/s.
    pub chatter_rate: f64,
    /// The chatter threshold, 1/s.
    pub chatter_threshold: f64,
    /// Chatter detected.
    pub chatter: bool,
    /// max_t ‖θ̂(t)‖.
    pub theta_hat_norm_max: f64,
    /// The drift bound on ‖θ̂‖.
    pub theta_hat_norm_bound: f64,
    /// θ̂ drifted beyond the bound.
    pub drift: bool,
    /// The criteria used.
    pub criteria: VerdictCriteria,
}

impl Default for Verdict {
    fn default() -> Self {
        Self {
            pass: false,
            failed: Vec::new(),
            warnings: Vec::new(),
            reached: false,
            final_distance: f64::NAN,
            settled: false,
            settling_time: None,
            saturated_fraction: 0.0,
            chatter_rate: 0.0,
            chatter_threshold: 0.0,
            chatter: false,
            theta_hat_norm_max: 0.0,
            theta_hat_norm_bound: 0.0,
            drift: false,
            criteria: VerdictCriteria::default(),
        }
    }
}

impl Verdict {
    /// "Reached, no saturation, no chatter" (the success criterion of the tuning study).
    pub fn clean(&self) -> bool {
        self.reached
            && !self.chatter
            && self.saturated_fraction <= self.criteria.max_saturated_fraction
    }
}

/// Accumulates the verdict step by step in constant memory.
#[derive(Debug, Clone)]
pub struct VerdictAccumulator {
    criteria: VerdictCriteria,
    ctx: VerdictContext,
    steps: u64,
    saturated_steps: u64,
    last_t: f64,
    last_distance: f64,
    /// Time of the last step with the distance above the tolerance.
    last_outside: Option<f64>,
    last_u: Option<[f64; 2]>,
    last_sign: [i8; 2],
    sign_changes: [u64; 2],
    theta_norm_max: f64,
}

impl VerdictAccumulator {
    /// An accumulator for a run of `ctx` judged by `criteria`.
    pub fn new(criteria: VerdictCriteria, ctx: VerdictContext) -> Self {
        Self {
            criteria,
            ctx,
            steps: 0,
            saturated_steps: 0,
            last_t: 0.0,
            last_distance: f64::NAN,
            last_outside: None,
            last_u: None,
            last_sign: [0; 2],
            sign_changes: [0; 2],
            theta_norm_max: ctx.theta_hat0_norm,
        }
    }

    /// Adds one control step.
    #[inline]
    pub fn add(&mut self, s: &StepRecord) {
        let d0 = s.y_true[0] - self.ctx.target[0];
        let d1 = s.y_true[1] - self.ctx.target[1];
        let dist = (d0 * d0 + d1 * d1).sqrt();
        // NaN counts as outside.
        if dist.is_nan() || dist > self.criteria.tolerance {
            self.last_outside = Some(s.t);
        }
        self.last_distance = dist;
        if s.saturated[0] || s.saturated[1] {
            self.saturated_steps += 1;
        }
        if let Some(prev) = self.last_u {
            let deadband = self.criteria.chatter_deadband * self.ctx.v_max;
            for (i, p) in prev.iter().enumerate() {
                let du = s.u[i] - p;
                if du.abs() > deadband {
                    let sign: i8 = if du > 0.0 { 1 } else { -1 };
                    if self.last_sign[i] != 0 && sign != self.last_sign[i] {
                        self.sign_changes[i] += 1;
                    }
                    self.last_sign[i] = sign;
                }
            }
        }
        self.last_u = Some(s.u);
        let n = s.theta().iter().map(|x| x * x).sum::<f64>().sqrt();
        if n.is_nan() || n > self.theta_norm_max {
            self.theta_norm_max = n;
        }
        self.last_t = s.t;
        self.steps += 1;
    }

    /// The verdict; `finished` is false when the run stopped early.
    pub fn finish(&self, finished: bool) -> Verdict {
        let c = self.criteria;
        let ctx = &self.ctx;
        let h = ctx.period;
        let mut failed: Vec<String> = Vec::new();
        let mut warnings: Vec<String> = Vec::new();
        let mut fail = |name: &str, why: String| {
            failed.push(name.into());
            warnings.push(why);
        };
        let steps = self.steps;
        let n = steps.max(1) as f64;
        let simulated = steps as f64 * h;
        let final_distance = if steps == 0 {
            f64::NAN
        } else {
            self.last_distance
        };
        let reached = final_distance <= c.tolerance;
        if !reached && steps > 0 {
            fail(
                "reached",
                format!(
                    "target not reached: the final distance to y_f is {final_distance:.3} px (tolerance {} px)",
                    c.tolerance
                ),
            );
        }
        let settling_time = match (steps, self.last_outside) {
            (0, _) => None,
            (_, None) => Some(0.0),
            (_, Some(t)) if t < self.last_t => Some(t + h),
            _ => None,
        };
        let end = steps as f64 * h;
        let hold = c.hold.min(0.5 * end);
        let settled = settling_time.is_some_and(|ts| end - ts >= hold - 1e-9);
        if !settled && reached {
            fail(
                "settled",
                format!(
                    "not settled: the distance to y_f is under {} px only for the last {:.3} s (at least {hold:.3} s required)",
                    c.tolerance,
                    settling_time.map_or(0.0, |ts| end - ts)
                ),
            );
        }
        let saturated_fraction = self.saturated_steps as f64 / n;
        if saturated_fraction > c.max_saturated_fraction {
            fail(
                "saturation",
                format!(
                    "the command saturated {:.1} % of the time (at most {:.1} % tolerated)",
                    100.0 * saturated_fraction,
                    100.0 * c.max_saturated_fraction
                ),
            );
        }
        let changes = self.sign_changes[0].max(self.sign_changes[1]) as f64;
        let chatter_rate = if simulated > 0.0 {
            changes / simulated
        } else {
            0.0
        };
        let chatter_threshold = c.max_chatter_fraction / h;
        let chatter = chatter_rate > chatter_threshold;
        if chatter {
            fail(
                "chatter",
                format!(
                    "the command chatters: ΔV changes sign {chatter_rate:.0} times per second (threshold {chatter_threshold:.0}/s, i.e. {:.0} % of the control steps)",
                    100.0 * c.max_chatter_fraction
                ),
            );
        }
        let bound = c.drift_ratio * ctx.theta_norm.max(ctx.theta_hat0_norm);
        let drift = self.theta_norm_max.is_nan() || self.theta_norm_max > bound;
        if drift {
            fail(
                "drift",
                format!(
                    "θ̂ drifts: max ‖θ̂‖ = {:.4} is {:.1} times ‖θ‖ = {:.4} (bound {} ×)",
                    self.theta_norm_max,
                    self.theta_norm_max / ctx.theta_norm.max(f64::MIN_POSITIVE),
                    ctx.theta_norm,
                    c.drift_ratio
                ),
            );
        }
        if steps == 0 {
            fail(
                "timing",
                format!(
                    "no control step was simulated (duration {} s, h = {h} s)",
                    ctx.duration
                ),
            );
        } else if finished && end < ctx.t_f - 1e-9 {
            fail(
                "timing",
                format!(
                    "the run ends at {end:.3} s, before the path does (t_f = {} s): the target cannot be judged",
                    ctx.t_f
                ),
            );
        }
        if !finished {
            fail(
                "finished",
                format!("the run stopped early, at {simulated:.3} s"),
            );
        }
        Verdict {
            pass: failed.is_empty(),
            failed,
            warnings,
            reached,
            final_distance,
            settled,
            settling_time,
            saturated_fraction,
            chatter_rate,
            chatter_threshold,
            chatter,
            theta_hat_norm_max: self.theta_norm_max,
            theta_hat_norm_bound: bound,
            drift,
            criteria: c,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MAX_THETA;

    fn ctx() -> VerdictContext {
        VerdictContext {
            target: [100.0, 200.0],
            t_f: 1.0,
            duration: 2.0,
            period: 0.01,
            v_max: 10.0,
            theta_norm: 1.0,
            theta_hat0_norm: 0.0,
        }
    }

    fn step(k: u64, y: [f64; 2], u: [f64; 2], theta: f64) -> StepRecord {
        let mut theta_hat = [0.0; MAX_THETA];
        theta_hat[0] = theta;
        StepRecord {
            t: k as f64 * 0.01,
            q: [0.0; 2],
            qd: [0.0; 2],
            y,
            y_true: y,
            y_d: y,
            e: [0.0; 2],
            u,
            saturated: [u[0].abs() >= 10.0, false],
            tau: [0.0; 2],
            theta_hat,
            n_theta: 8,
            new_frame: true,
        }
    }

    fn judge(f: impl Fn(u64) -> StepRecord, steps: u64) -> Verdict {
        let mut acc = VerdictAccumulator::new(VerdictCriteria::default(), ctx());
        for k in 0..steps {
            acc.add(&f(k));
        }
        acc.finish(true)
    }

    #[test]
    fn a_clean_run_passes() {
        // Approaches the target exponentially, smooth command, bounded θ̂.
        let v = judge(
            |k| {
                let a = (-(k as f64) * 0.05).exp();
                step(k, [100.0 + 50.0 * a, 200.0 - 30.0 * a], [5.0 * a, 1.0], 0.5)
            },
            200,
        );
        assert!(v.pass, "{:?}", v.warnings);
        assert!(v.clean());
        assert_eq!(v.chatter_rate, 0.0);
        // Distance 58.3 a ≤ 1 px from a ≤ 1/58.3: k ≥ 20 ln(58.3) = 81.3 → 82 → t = 0.82 s.
        let ts = v.settling_time.unwrap();
        assert!((ts - 0.82).abs() < 1e-9, "{ts}");
    }

    #[test]
    fn each_criterion_fails_on_its_own() {
        // Never reaches: 5 px away at the end.
        let v = judge(|k| step(k, [105.0, 200.0], [0.0; 2], 0.5), 200);
        assert_eq!(v.failed, ["reached"]);
        assert!((v.final_distance - 5.0).abs() < 1e-12);
        // Reaches only at the last step: not settled.
        let v = judge(
            |k| {
                step(
                    k,
                    [if k < 199 { 103.0 } else { 100.0 }, 200.0],
                    [0.0; 2],
                    0.5,
                )
            },
            200,
        );
        assert_eq!(v.failed, ["settled"]);
        // Saturated 10 % of the steps.
        let v = judge(
            |k| {
                step(
                    k,
                    [100.0, 200.0],
                    [if k % 10 == 0 { 10.0 } else { 9.0 }, 0.0],
                    0.5,
                )
            },
            200,
        );
        assert!(
            v.failed.contains(&"saturation".to_string()),
            "{:?}",
            v.failed
        );
        assert!((v.saturated_fraction - 0.1).abs() < 1e-12);
        // ±1 V alternating every step: 199 sign changes in 2 s, threshold 0.3/h = 30/s.
        let v = judge(
            |k| {
                step(
                    k,
                    [100.0, 200.0],
                    [0.0, if k % 2 == 0 { 1.0 } else { -1.0 }],
                    0.5,
                )
            },
            200,
        );
        assert_eq!(v.failed, ["chatter"]);
        assert!(
            (v.chatter_rate - 198.0 / 2.0).abs() < 1e-9,
            "{}",
            v.chatter_rate
        );
        // The same alternation under the dead band (0.05 V_max = 0.5 V): no chatter.
        let v = judge(
            |k| {
                step(
                    k,
                    [100.0, 200.0],
                    [0.0, if k % 2 == 0 { 0.2 } else { -0.2 }],
                    0.5,
                )
            },
            200,
        );
        assert!(v.pass);
        // θ̂ growing to 6 ‖θ‖.
        let v = judge(|k| step(k, [100.0, 200.0], [0.0; 2], 0.03 * k as f64), 200);
        assert_eq!(v.failed, ["drift"]);
    }

    #[test]
    fn timing_is_judged() {
        let v = judge(|k| step(k, [100.0, 200.0], [0.0; 2], 0.5), 0);
        assert_eq!(v.failed, ["timing"]);
        assert!(!v.pass);
        // Ends at 0.5 s < t_f = 1 s.
        let v = judge(|k| step(k, [100.0, 200.0], [0.0; 2], 0.5), 50);
        assert_eq!(v.failed, ["timing"]);
        let mut acc = VerdictAccumulator::new(VerdictCriteria::default(), ctx());
        acc.add(&step(0, [100.0, 200.0], [0.0; 2], 0.5));
        assert!(acc.finish(false).failed.contains(&"finished".to_string()));
    }
}
