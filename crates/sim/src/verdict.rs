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
//! | `overshoot` | the true feature goes past y_f, along the move y_f − y(0), by more than the bound | 2 px |
//! | `saturation` | the fraction of steps with an axis saturated > bound | 1 % |
//! | `chatter` | sign changes of ΔV (|ΔV| > 5 % V_max) on > 30 % of the steps | 0.3 / h per second |
//! | `drift` | max_t ‖θ̂(t)‖ > 5 · max(‖θ‖, ‖θ̂(0)‖) | 5 |
//! | `timing` | no control step, or the run ends before t_f | — |
//! | `finished` | the run stopped before its duration | — |
//!
//! Along a tracking path (`[task] path` other than the quintic: waypoints, Fourier, a file),
//! y_f is y_d(t) at each step — `reached` and `settled` judge the tracking error
//! ‖y_true − y_d‖, t_f is when the path ends (one period of a Fourier path) — and the
//! overshoot is not judged ([`VerdictContext::tracking`]).
//!
//! Each criterion judged is a [`Check`]: the [`Criterion`], the value measured, the
//! threshold and whether it holds; [`Verdict::failed`] lists the failed ones. The
//! thresholds are the scenario's `[verdict]` section ([`VerdictCriteria`]). A criterion is
//! added here alone: a [`Criterion`] variant (name, unit, direction, message), its
//! threshold in [`VerdictCriteria`] (with its default and validation), what it accumulates
//! in [`VerdictAccumulator`] and its [`Check`] in [`VerdictAccumulator::finish`]; summary.json,
//! `amca run`'s warnings and `--strict`, `amca compare`, runs.csv, summary.md, `amca drive`,
//! the viewer and Python read the checks.
//!
//! The distances are measured on the *true* projection y_true (the distance to the target),
//! not on the tracking error e = y − y_d of the held frame. The thresholds are justified
//! from the paper run in `docs/tuning.md` ("The verdict"): there ΔV changes sign (with
//! |ΔV| > 0.5 V) on 7.7 % and 9.3 % of the steps and max ‖θ̂‖ = 0.52 ‖θ‖, against 68–100 %
//! and 64–430 ‖θ‖ in the broken runs of issue 18. A scenario's run judges itself: see
//! `scenario::run`.

use crate::record::StepRecord;
use serde::{Deserialize, Serialize};

/// The thresholds of the verdict: the scenario's `[verdict]` section (every field has its
/// default, so a scenario without the section is judged as documented above).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VerdictCriteria {
    /// Distance to the target counted as reached, px.
    pub tolerance: f64,
    /// How long the distance must stay under the tolerance at the end of the run, s
    /// (capped at half the run).
    pub hold: f64,
    /// Largest tolerated overshoot: how far the feature may go past y_f along the direction
    /// of the move y_f − y(0), px.
    pub max_overshoot: f64,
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
            max_overshoot: 2.0,
            max_saturated_fraction: 0.01,
            chatter_deadband: 0.05,
            max_chatter_fraction: 0.3,
            drift_ratio: 5.0,
        }
    }
}

/// One criterion of the verdict (its name in `summary.json`, runs.csv and warnings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// The final distance ‖y_true − y_f‖ is within the tolerance.
    Reached,
    /// The distance stayed within the tolerance for the hold time at the end.
    Settled,
    /// The feature went past y_f, along the move, by at most the bound.
    Overshoot,
    /// The command saturated on at most the tolerated fraction of the steps.
    Saturation,
    /// ΔV changes sign at most at the tolerated rate.
    Chatter,
    /// θ̂ stays within its bound.
    Drift,
    /// Steps were simulated and the run lasts at least until t_f.
    Timing,
    /// The run reached its scheduled duration.
    Finished,
}

impl Criterion {
    /// Every criterion, in declaration order, which is the order [`Verdict::checks`] judges
    /// them in (held to the enum by a test).
    pub const ALL: [Criterion; 8] = [
        Criterion::Reached,
        Criterion::Settled,
        Criterion::Overshoot,
        Criterion::Saturation,
        Criterion::Chatter,
        Criterion::Drift,
        Criterion::Timing,
        Criterion::Finished,
    ];

    /// The criterion named `name` (as [`Criterion::as_str`] writes it), if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.as_str() == name)
    }

    /// The kebab-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            Criterion::Reached => "reached",
            Criterion::Settled => "settled",
            Criterion::Overshoot => "overshoot",
            Criterion::Saturation => "saturation",
            Criterion::Chatter => "chatter",
            Criterion::Drift => "drift",
            Criterion::Timing => "timing",
            Criterion::Finished => "finished",
        }
    }

    /// The unit of its measured value and threshold ("" for a fraction or a norm).
    pub fn unit(self) -> &'static str {
        match self {
            Criterion::Reached | Criterion::Overshoot => "px",
            Criterion::Settled | Criterion::Timing | Criterion::Finished => "s",
            Criterion::Chatter => "1/s",
            Criterion::Saturation | Criterion::Drift => "",
        }
    }

    /// Whether the threshold is a lower bound on the measured value (`settled`, `timing`,
    /// `finished`: at least), else an upper bound (at most); see [`Check::threshold`]. (A
    /// run that stopped early fails `finished`, and `timing` is then not held against it.)
    pub fn at_least(self) -> bool {
        match self {
            Criterion::Settled | Criterion::Timing | Criterion::Finished => true,
            Criterion::Reached
            | Criterion::Overshoot
            | Criterion::Saturation
            | Criterion::Chatter
            | Criterion::Drift => false,
        }
    }

    /// What is measured, for tables (`amca compare`, the viewer).
    pub fn measures(self) -> &'static str {
        match self {
            Criterion::Reached => "final distance to y_f",
            Criterion::Settled => "time within the tolerance at the end",
            Criterion::Overshoot => "largest distance past y_f along the move",
            Criterion::Saturation => "fraction of steps saturated",
            Criterion::Chatter => "sign changes of ΔV per second",
            Criterion::Drift => "max ‖θ̂‖",
            Criterion::Timing => "end of the run",
            Criterion::Finished => "simulated time",
        }
    }
}

impl std::fmt::Display for Criterion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl PartialEq<&str> for Criterion {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == *other
    }
}

/// One criterion judged: what was measured, the threshold it was held to, and whether it
/// holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Check {
    /// The criterion.
    pub criterion: Criterion,
    /// The measured value (unit: [`Criterion::unit`]; NaN when it could not be measured,
    /// `null` in JSON, read back as NaN).
    #[serde(deserialize_with = "number_or_nan")]
    pub measured: f64,
    /// The threshold: a bound on `measured` (at most, or for `settled`, `timing` and
    /// `finished`, at least).
    #[serde(deserialize_with = "number_or_nan")]
    pub threshold: f64,
    /// Whether the criterion holds.
    pub holds: bool,
}

/// A number, or NaN for JSON's `null` (what serde_json writes for NaN and ±∞).
fn number_or_nan<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl Check {
    /// The warning `amca run` prints when it fails: one plain sentence.
    pub fn message(&self, c: &VerdictCriteria) -> String {
        let (m, t) = (self.measured, self.threshold);
        match self.criterion {
            Criterion::Reached => format!(
                "target not reached: the final distance to y_f is {m:.3} px (tolerance {t} px)"
            ),
            Criterion::Settled => format!(
                "not settled: the distance to y_f is under {} px only for the last {m:.3} s (at least {t:.3} s required)",
                c.tolerance
            ),
            Criterion::Overshoot => format!(
                "the target overshoots: the feature goes {m:.3} px past y_f along the move (at most {t} px)"
            ),
            Criterion::Saturation => format!(
                "the command saturated {:.1} % of the time (at most {:.1} % tolerated)",
                100.0 * m,
                100.0 * t
            ),
            Criterion::Chatter => format!(
                "the command chatters: ΔV changes sign {m:.0} times per second (threshold {t:.0}/s, i.e. {:.0} % of the control steps)",
                100.0 * c.max_chatter_fraction
            ),
            Criterion::Drift => format!(
                "θ̂ drifts: max ‖θ̂‖ = {m:.4} is beyond {t:.4}, {} times max(‖θ‖, ‖θ̂(0)‖)",
                c.drift_ratio
            ),
            Criterion::Timing if m == 0.0 => {
                "no control step was simulated (the duration is shorter than one control period)"
                    .to_string()
            }
            Criterion::Timing => format!(
                "the run ends at {m:.3} s, before the path does (t_f = {t} s): the target cannot be judged"
            ),
            Criterion::Finished => format!("the run stopped early, at {m:.3} s"),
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
    /// Judge the distance to the target on the measured feature y instead of the true
    /// projection y_true (a robot run, where the truth is not seen).
    pub measured_position: bool,
    /// A tracking path (any but the quintic): the distance judged is to y_d(t) at each step
    /// (reached, settled: the tracking error), and the overshoot is not judged.
    pub tracking: bool,
}

/// The task verdict of one run (`summary.json` → `verdict`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Verdict {
    /// Every criterion holds and the run finished: the one success predicate of a run
    /// (the paper's claims check is [`Summary::claims_hold`](crate::Summary::claims_hold)).
    pub pass: bool,
    /// The criteria that failed, in the order of [`Verdict::checks`].
    pub failed: Vec<Criterion>,
    /// One plain sentence per failed criterion (what `amca run` prints as a warning).
    pub warnings: Vec<String>,
    /// Every criterion judged, in order: reached, settled (only when reached), overshoot, saturation,
    /// chatter, drift, timing, finished. Without steps only what can be judged.
    pub checks: Vec<Check>,
    /// The settling time: the time after which ‖y_true − y_f‖ ≤ tolerance until the end, s
    /// (None if the last step is outside). The one settling time of a run.
    pub settling_time: Option<f64>,
    /// The criteria used.
    pub criteria: VerdictCriteria,
}

impl Verdict {
    /// The check of `criterion`, if it was judged.
    pub fn check(&self, criterion: Criterion) -> Option<&Check> {
        self.checks.iter().find(|c| c.criterion == criterion)
    }

    /// The measured value of `criterion` (NaN if it was not judged).
    pub fn measured(&self, criterion: Criterion) -> f64 {
        self.check(criterion).map_or(f64::NAN, |c| c.measured)
    }

    /// The failed criteria's names joined by `sep` (empty when it passes).
    pub fn failed_names(&self, sep: &str) -> String {
        let names: Vec<&str> = self.failed.iter().map(|c| c.as_str()).collect();
        names.join(sep)
    }

    /// Whether `criterion` was judged and failed.
    pub fn fails(&self, criterion: Criterion) -> bool {
        self.failed.contains(&criterion)
    }

    /// Whether none of `criteria` failed (a partial success, e.g. the tuning study's
    /// "reached, no saturation, no chatter").
    pub fn holds(&self, criteria: &[Criterion]) -> bool {
        !criteria.iter().any(|c| self.fails(*c))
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
    /// The unit direction of the move, (y_f − y(0)) / ‖y_f − y(0)‖ (zero for no move),
    /// from the first step.
    direction: Option<[f64; 2]>,
    /// The largest (y − y_f) · direction so far, px (0 at least).
    overshoot: f64,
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
            direction: None,
            overshoot: 0.0,
            last_u: None,
            last_sign: [0; 2],
            sign_changes: [0; 2],
            theta_norm_max: ctx.theta_hat0_norm,
        }
    }

    /// Adds one control step.
    #[inline]
    pub fn add(&mut self, s: &StepRecord) {
        let y = if self.ctx.measured_position {
            s.y
        } else {
            s.y_true
        };
        let end = if self.ctx.tracking {
            s.y_d
        } else {
            self.ctx.target
        };
        let d0 = y[0] - end[0];
        let d1 = y[1] - end[1];
        let dist = (d0 * d0 + d1 * d1).sqrt();
        // NaN counts as outside.
        if dist.is_nan() || dist > self.criteria.tolerance {
            self.last_outside = Some(s.t);
        }
        self.last_distance = dist;
        let dir = *self.direction.get_or_insert_with(|| {
            let (m0, m1) = (-d0, -d1);
            let n = (m0 * m0 + m1 * m1).sqrt();
            if n > 0.0 { [m0 / n, m1 / n] } else { [0.0; 2] }
        });
        let past = d0 * dir[0] + d1 * dir[1];
        // NaN counts as an overshoot.
        if past.is_nan() || past > self.overshoot {
            self.overshoot = past;
        }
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
        let steps = self.steps;
        let n = steps.max(1) as f64;
        let end = steps as f64 * h;
        let mut checks = Vec::with_capacity(8);
        let mut check = |criterion, measured: f64, threshold, holds| {
            checks.push(Check {
                criterion,
                measured,
                threshold,
                holds,
            });
        };
        let settling_time = match (steps, self.last_outside) {
            (0, _) => None,
            (_, None) => Some(0.0),
            (_, Some(t)) if t < self.last_t => Some(t + h),
            _ => None,
        };
        if steps > 0 {
            let d = self.last_distance;
            let reached = d <= c.tolerance;
            check(Criterion::Reached, d, c.tolerance, reached);
            // Not reached implies not settled: judged only when reached.
            if reached {
                let hold = c.hold.min(0.5 * end);
                let held = settling_time.map_or(0.0, |ts| end - ts);
                check(Criterion::Settled, held, hold, held >= hold - 1e-9);
            }
        }
        if steps > 0 && !ctx.tracking {
            let o = self.overshoot;
            check(
                Criterion::Overshoot,
                o,
                c.max_overshoot,
                o <= c.max_overshoot,
            );
        }
        let saturated_fraction = self.saturated_steps as f64 / n;
        check(
            Criterion::Saturation,
            saturated_fraction,
            c.max_saturated_fraction,
            saturated_fraction <= c.max_saturated_fraction,
        );
        let changes = self.sign_changes[0].max(self.sign_changes[1]) as f64;
        let chatter_rate = if end > 0.0 { changes / end } else { 0.0 };
        let chatter_threshold = c.max_chatter_fraction / h;
        check(
            Criterion::Chatter,
            chatter_rate,
            chatter_threshold,
            chatter_rate <= chatter_threshold,
        );
        let bound = c.drift_ratio * ctx.theta_norm.max(ctx.theta_hat0_norm);
        let drifts = self.theta_norm_max.is_nan() || self.theta_norm_max > bound;
        check(Criterion::Drift, self.theta_norm_max, bound, !drifts);
        let timely = steps > 0 && !(finished && end < ctx.t_f - 1e-9);
        check(Criterion::Timing, end, ctx.t_f, timely);
        check(Criterion::Finished, end, ctx.duration, finished);
        let failed: Vec<Criterion> = checks
            .iter()
            .filter(|k| !k.holds)
            .map(|k| k.criterion)
            .collect();
        let warnings = checks
            .iter()
            .filter(|k| !k.holds)
            .map(|k| k.message(&c))
            .collect();
        Verdict {
            pass: failed.is_empty(),
            failed,
            warnings,
            checks,
            settling_time,
            criteria: c,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_criterion_is_listed_in_the_order_checks_judge_them() {
        for (i, c) in Criterion::ALL.into_iter().enumerate() {
            // Exhaustive: a new criterion fails to compile here until it is in ALL.
            let k = match c {
                Criterion::Reached => 0,
                Criterion::Settled => 1,
                Criterion::Overshoot => 2,
                Criterion::Saturation => 3,
                Criterion::Chatter => 4,
                Criterion::Drift => 5,
                Criterion::Timing => 6,
                Criterion::Finished => 7,
            };
            assert_eq!(k, i);
            assert_eq!(Criterion::parse(c.as_str()), Some(c));
        }
        assert_eq!(Criterion::parse("passed"), None);
    }

    fn ctx() -> VerdictContext {
        VerdictContext {
            target: [100.0, 200.0],
            t_f: 1.0,
            duration: 2.0,
            period: 0.01,
            v_max: 10.0,
            theta_norm: 1.0,
            theta_hat0_norm: 0.0,
            measured_position: false,
            tracking: false,
        }
    }

    fn step(k: u64, y: [f64; 2], u: [f64; 2], theta: f64) -> StepRecord {
        let mut theta_hat = [0.0; 8];
        theta_hat[0] = theta;
        StepRecord {
            t: k as f64 * 0.01,
            y,
            y_true: y,
            y_d: y,
            u,
            saturated: [u[0].abs() >= 10.0, false],
            theta_hat: crate::ThetaHat::from_slice(&theta_hat),
            new_frame: true,
            // q, q̇, e, τ: zero
            ..StepRecord::default()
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
        // Every criterion judged, in the order of Criterion::ALL.
        let judged: Vec<Criterion> = v.checks.iter().map(|c| c.criterion).collect();
        assert_eq!(judged, Criterion::ALL);
        assert!(v.holds(&[
            Criterion::Reached,
            Criterion::Saturation,
            Criterion::Chatter
        ]));
        assert_eq!(v.measured(Criterion::Chatter), 0.0);
        // Distance 58.3 a ≤ 1 px from a ≤ 1/58.3: k ≥ 20 ln(58.3) = 81.3 → 82 → t = 0.82 s.
        let ts = v.settling_time.unwrap();
        assert!((ts - 0.82).abs() < 1e-9, "{ts}");
    }

    #[test]
    fn each_criterion_fails_on_its_own() {
        // Never reaches: 5 px away at the end.
        let v = judge(|k| step(k, [105.0, 200.0], [0.0; 2], 0.5), 200);
        assert_eq!(v.failed, ["reached"]);
        assert!((v.measured(Criterion::Reached) - 5.0).abs() < 1e-12);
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
        assert!(v.failed.contains(&Criterion::Saturation), "{:?}", v.failed);
        assert!((v.measured(Criterion::Saturation) - 0.1).abs() < 1e-12);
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
            (v.measured(Criterion::Chatter) - 198.0 / 2.0).abs() < 1e-9,
            "{}",
            v.measured(Criterion::Chatter)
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
    fn the_direction_of_each_threshold_is_the_one_judged() {
        // In a run that reached its duration, a check holds when its measured value is on
        // the side of the threshold at_least names (the runs above: clean, and each
        // criterion failing on its own; a run shorter than its path, scheduled so).
        let short = {
            let mut acc = VerdictAccumulator::new(
                VerdictCriteria::default(),
                VerdictContext {
                    duration: 0.5,
                    ..ctx()
                },
            );
            for k in 0..50 {
                acc.add(&step(k, [100.0, 200.0], [0.0; 2], 0.5));
            }
            acc.finish(true)
        };
        let runs = [
            judge(|k| step(k, [105.0, 200.0], [0.0; 2], 0.5), 200),
            judge(|k| step(k, [100.0, 200.0], [0.0; 2], 0.5), 200),
            judge(|k| step(k, [100.0, 200.0], [0.0; 2], 0.03 * k as f64), 200),
            judge(
                |k| {
                    step(
                        k,
                        [if k < 199 { 103.0 } else { 100.0 }, 200.0],
                        [0.0, if k % 2 == 0 { 1.0 } else { -1.0 }],
                        0.5,
                    )
                },
                200,
            ),
            short,
        ];
        let mut seen = std::collections::HashSet::new();
        for v in &runs {
            for c in &v.checks {
                let (m, t) = (c.measured, c.threshold);
                let side = if c.criterion.at_least() {
                    m >= t - 1e-9
                } else {
                    m <= t
                };
                assert_eq!(side, c.holds, "{c:?}");
                seen.insert((c.criterion, c.holds));
            }
        }
        // Both outcomes of the criteria failed above were seen.
        for c in [
            Criterion::Reached,
            Criterion::Settled,
            Criterion::Chatter,
            Criterion::Drift,
            Criterion::Timing,
        ] {
            assert!(
                seen.contains(&(c, true)) && seen.contains(&(c, false)),
                "{c}"
            );
        }
        // A run that stopped early: `finished` fails below its threshold.
        let mut acc = VerdictAccumulator::new(VerdictCriteria::default(), ctx());
        acc.add(&step(0, [100.0, 200.0], [0.0; 2], 0.5));
        let f = *acc.finish(false).check(Criterion::Finished).unwrap();
        assert!(!f.holds && f.measured < f.threshold, "{f:?}");
    }

    #[test]
    fn overshoot_is_measured_along_the_move() {
        // From (150, 200) to (100, 200): the move is −x. Going to x = 97 is 3 px past y_f;
        // a sideways excursion (y = 210) is not an overshoot.
        let path = |k: u64| {
            let x = match k {
                0..=49 => 150.0 - k as f64,
                50..=59 => 97.0,
                _ => 100.0,
            };
            let y = if (20..30).contains(&k) { 210.0 } else { 200.0 };
            step(k, [x, y], [0.0; 2], 0.5)
        };
        let v = judge(path, 200);
        assert_eq!(v.failed, ["overshoot"]);
        let o = v.check(Criterion::Overshoot).unwrap();
        assert!((o.measured - 3.0).abs() < 1e-12, "{o:?}");
        assert_eq!(o.threshold, 2.0);
        // Within the bound (1 px past), or with the bound raised: it passes.
        let v = judge(
            |k| {
                step(
                    k,
                    [if k < 50 { 150.0 - k as f64 } else { 99.0 }, 200.0],
                    [0.0; 2],
                    0.5,
                )
            },
            200,
        );
        assert!(v.check(Criterion::Overshoot).unwrap().holds);
        let mut acc = VerdictAccumulator::new(
            VerdictCriteria {
                max_overshoot: 3.5,
                ..VerdictCriteria::default()
            },
            ctx(),
        );
        for k in 0..200 {
            acc.add(&path(k));
        }
        assert!(acc.finish(true).pass);
    }

    #[test]
    fn a_nan_check_survives_summary_json() {
        // serde_json writes NaN as null; it reads back as NaN, not as a lost verdict.
        let v = judge(|k| step(k, [f64::NAN, 200.0], [0.0; 2], 0.5), 200);
        assert!(v.fails(Criterion::Reached));
        let json = serde_json::to_string(&v).unwrap();
        assert!(json.contains("null"), "{json}");
        let back: Verdict = serde_json::from_str(&json).unwrap();
        assert!(back.measured(Criterion::Reached).is_nan());
        assert_eq!(back.failed, v.failed);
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
        assert!(acc.finish(false).failed.contains(&Criterion::Finished));
    }
}
