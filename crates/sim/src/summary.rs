//! The figures of merit of a run ([`Summary`], `summary.json`) and their accumulator,
//! fed every [`StepRecord`] in constant memory, with the verdict.

use crate::FailureCause;
use crate::record::StepRecord;
use serde::{Deserialize, Serialize};

/// Whether a run reached its end (`status` in summary.json: `"ok"`, `"failed"` or, for a
/// robot run, `"safety-stop"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunStatus {
    /// The run reached its duration.
    Ok,
    /// The run stopped early (diverged, or the controller refused).
    Failed,
    /// The real-time runner stopped the robot (`amca drive`).
    SafetyStop,
}

impl RunStatus {
    /// Every status, in declaration order (held to the enum by a test).
    pub const ALL: [RunStatus; 3] = [RunStatus::Ok, RunStatus::Failed, RunStatus::SafetyStop];

    /// The status named `name` (as [`RunStatus::as_str`] writes it), if any.
    pub fn parse(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.as_str() == name)
    }

    /// `"ok"`, `"failed"` or `"safety-stop"`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Failed => "failed",
            RunStatus::SafetyStop => "safety-stop",
        }
    }
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Figures of merit of one run (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Whether the run reached its end.
    pub status: RunStatus,
    /// Why the run stopped early, if it did.
    pub failure: Option<String>,
    /// The cause, if it failed.
    pub failure_cause: Option<FailureCause>,
    /// When it failed, s.
    pub failure_time: Option<f64>,
    /// Control steps completed.
    pub steps: u64,
    /// Simulated time, s.
    pub simulated_time: f64,
    /// max_t |e_i(t)| per axis, px.
    pub max_abs_error: [f64; 2],
    /// |e_i| at the last step, px.
    pub final_abs_error: [f64; 2],
    /// RMS over the run of ‖e(t)‖, px.
    pub rms_error: f64,
    /// max_t |e_i(t)| per axis for t ≥ t_f, px (the regulation phase).
    pub max_abs_error_after_tf: [f64; 2],
    /// |y_true − y_f| per axis at the end: distance to the target, px.
    pub final_position_error: [f64; 2],
    /// max_t |u_i(t)| per axis, V.
    pub max_abs_volts: [f64; 2],
    /// Fraction of steps in which any axis saturated.
    pub saturated_fraction: f64,
    /// θ̂ at the end: the estimate the last step's command used (the last Euler update,
    /// h θ̂̇, is not applied to any command and is not included).
    pub final_theta_hat: Vec<f64>,
    /// The true parameters in the controller's parameterisation (θ, or θ_v in voltage
    /// mode with the true K_a), for comparison.
    pub true_theta: Vec<f64>,
    /// Wall-clock time of the run's loop, s (from its first step; building the law and the
    /// camera pipeline is not counted; the only non-deterministic field).
    pub wall_time: f64,
    /// The task verdict (every [`Criterion`](crate::Criterion) judged, with its measured
    /// value and threshold) and the settling time
    /// ([`Verdict::settling_time`](crate::Verdict::settling_time)).
    #[serde(default)]
    pub verdict: crate::verdict::Verdict,
}

/// The final error below which the paper's claim "the final position is reached" holds, px.
pub const CLAIM_FINAL_ERROR_PX: f64 = 1.0;

impl Summary {
    /// Whether the run finished.
    pub fn is_ok(&self) -> bool {
        self.status == RunStatus::Ok
    }

    /// Whether the paper's claims hold in this run — the one definition used by sweeps,
    /// studies and the reproduction: it finished, the final max |Δy| is below
    /// [`CLAIM_FINAL_ERROR_PX`] and the amplifiers never saturated.
    pub fn claims_hold(&self) -> bool {
        self.is_ok()
            && self
                .final_abs_error
                .iter()
                .all(|e| *e < CLAIM_FINAL_ERROR_PX)
            && self.saturated_fraction == 0.0
    }
}

/// Accumulates the figures of merit and the verdict step by step (constant memory): what
/// [`crate::run_loop`] returns, and what `amca drive` computes from a robot's records.
#[derive(Debug, Clone)]
pub struct SummaryAccumulator {
    t_f: f64,
    target: [f64; 2],
    steps: u64,
    /// e, y_true − the end point of the last step (None before any).
    last: Option<([f64; 2], [f64; 2])>,
    /// The final position error is to y_d of the last step, not to `target`.
    tracking: bool,
    /// θ̂ of the last step (its buffer reused: no allocation per step).
    last_theta: Vec<f64>,
    max_abs_error: [f64; 2],
    max_abs_error_after_tf: [f64; 2],
    sum_sq: f64,
    max_abs_volts: [f64; 2],
    saturated_steps: u64,
    verdict: Option<crate::verdict::VerdictAccumulator>,
}

impl SummaryAccumulator {
    /// An accumulator for a run towards `target` along a path of duration `t_f`, without a
    /// verdict (see [`SummaryAccumulator::with_verdict`]).
    pub fn new(t_f: f64, target: [f64; 2]) -> Self {
        Self {
            t_f,
            target,
            steps: 0,
            last: None,
            tracking: false,
            last_theta: Vec::new(),
            max_abs_error: [0.0; 2],
            max_abs_error_after_tf: [0.0; 2],
            sum_sq: 0.0,
            max_abs_volts: [0.0; 2],
            saturated_steps: 0,
            verdict: None,
        }
    }

    /// A run along a tracking path (not the quintic): the final position error is
    /// |y_true − y_d| at the last step instead of the distance to `target`.
    pub fn tracking(mut self, tracking: bool) -> Self {
        self.tracking = tracking;
        self
    }

    /// Also judges the run by `criteria` (the [`crate::Verdict`] of the summary).
    pub fn with_verdict(
        mut self,
        criteria: crate::verdict::VerdictCriteria,
        ctx: crate::verdict::VerdictContext,
    ) -> Self {
        self.verdict = Some(crate::verdict::VerdictAccumulator::new(criteria, ctx));
        self
    }

    /// Adds one control step.
    #[inline]
    pub fn add(&mut self, s: &StepRecord) {
        for i in 0..2 {
            let e = s.e[i].abs();
            self.max_abs_error[i] = self.max_abs_error[i].max(e);
            if s.t >= self.t_f - 1e-9 {
                self.max_abs_error_after_tf[i] = self.max_abs_error_after_tf[i].max(e);
            }
            self.max_abs_volts[i] = self.max_abs_volts[i].max(s.u[i].abs());
        }
        self.sum_sq += s.e[0] * s.e[0] + s.e[1] * s.e[1];
        if s.saturated[0] || s.saturated[1] {
            self.saturated_steps += 1;
        }
        self.steps += 1;
        let end = if self.tracking { s.y_d } else { self.target };
        self.last = Some((s.e, [s.y_true[0] - end[0], s.y_true[1] - end[1]]));
        self.last_theta.clear();
        self.last_theta.extend_from_slice(s.theta());
        if let Some(v) = &mut self.verdict {
            v.add(s);
        }
    }

    /// The summary of what was added: `failure` is why the run stopped early, if it did
    /// (the message, its cause and when).
    pub fn finish(
        &self,
        period: f64,
        true_theta: Vec<f64>,
        failure: Option<(String, FailureCause, f64)>,
        wall_time: f64,
    ) -> Summary {
        let last = self.last;
        let n = self.steps.max(1) as f64;
        let finished = failure.is_none();
        let (failure, failure_cause, failure_time) = match failure {
            Some((message, cause, t)) => (Some(message), Some(cause), Some(t)),
            None => (None, None, None),
        };
        Summary {
            status: if finished {
                RunStatus::Ok
            } else {
                RunStatus::Failed
            },
            failure,
            failure_cause,
            failure_time,
            steps: self.steps,
            simulated_time: self.steps as f64 * period,
            max_abs_error: self.max_abs_error,
            final_abs_error: last.map_or([f64::NAN; 2], |(e, _)| [e[0].abs(), e[1].abs()]),
            rms_error: (self.sum_sq / n).sqrt(),
            max_abs_error_after_tf: self.max_abs_error_after_tf,
            final_position_error: last.map_or([f64::NAN; 2], |(_, d)| [d[0].abs(), d[1].abs()]),
            max_abs_volts: self.max_abs_volts,
            saturated_fraction: self.saturated_steps as f64 / n,
            final_theta_hat: if last.is_some() {
                self.last_theta.clone()
            } else {
                Vec::new()
            },
            true_theta,
            wall_time,
            verdict: self
                .verdict
                .as_ref()
                .map(|v| v.finish(finished))
                .unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_status_is_listed_and_parses_back() {
        for (i, s) in RunStatus::ALL.into_iter().enumerate() {
            // Exhaustive: a new status fails to compile here until it is in ALL.
            let k = match s {
                RunStatus::Ok => 0,
                RunStatus::Failed => 1,
                RunStatus::SafetyStop => 2,
            };
            assert_eq!(k, i);
            assert_eq!(RunStatus::parse(s.as_str()), Some(s));
        }
        assert_eq!(RunStatus::parse("invalid"), None);
    }
}
