//! What a run records: one [`StepRecord`] per control step, recorders that keep or write
//! them, and the figures of merit ([`Summary`]).

use crate::FailureCause;
use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::path::Path;

/// The largest number of parameters any controller estimates (voltage mode: 11).
pub const MAX_THETA: usize = 11;

/// Everything recorded at one control instant t_k (before the plant moves on).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    /// t_k, s.
    pub t: f64,
    /// True joint positions, rad.
    pub q: [f64; 2],
    /// True joint velocities, rad/s.
    pub qd: [f64; 2],
    /// The image feature the controller received (held frame), px.
    pub y: [f64; 2],
    /// The true projection of f_R(q(t_k)), px.
    pub y_true: [f64; 2],
    /// y_d(t_k), px.
    pub y_d: [f64; 2],
    /// e = y − y_d of the received frame, px.
    pub e: [f64; 2],
    /// Commanded volts after saturation, V.
    pub u: [f64; 2],
    /// Whether each axis saturated.
    pub saturated: [bool; 2],
    /// The torque applied to the plant at t_k (amplifier plus disturbances), N·m.
    pub tau: [f64; 2],
    /// θ̂ used by this step's command (first `n_theta` entries).
    pub theta_hat: [f64; MAX_THETA],
    /// Number of valid entries of `theta_hat`.
    pub n_theta: usize,
    /// Whether a new frame arrived at this instant.
    pub new_frame: bool,
}

impl StepRecord {
    /// θ̂ as a slice.
    pub fn theta(&self) -> &[f64] {
        &self.theta_hat[..self.n_theta]
    }
}

/// Receives every step of a run.
pub trait Recorder {
    /// Called once per control step, in order.
    fn record(&mut self, step: &StepRecord) -> io::Result<()>;
}

/// Records nothing.
impl Recorder for () {
    #[inline]
    fn record(&mut self, _: &StepRecord) -> io::Result<()> {
        Ok(())
    }
}

/// Keeps every `decimation`-th step in memory.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// The kept steps.
    pub rows: Vec<StepRecord>,
    decimation: u64,
    seen: u64,
}

impl Series {
    /// Keeps every `decimation`-th step (1 = all); reserves room for `capacity` rows.
    pub fn new(decimation: u32, capacity: usize) -> Self {
        Self {
            rows: Vec::with_capacity(capacity),
            decimation: u64::from(decimation.max(1)),
            seen: 0,
        }
    }
}

impl Recorder for Series {
    #[inline]
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        if self.seen.is_multiple_of(self.decimation) {
            self.rows.push(*step);
        }
        self.seen += 1;
        Ok(())
    }
}

/// Both recorders at once.
impl<A: Recorder, B: Recorder> Recorder for (A, B) {
    fn record(&mut self, step: &StepRecord) -> io::Result<()> {
        self.0.record(step)?;
        self.1.record(step)
    }
}

/// The CSV header for `n_theta` parameters: `t,q1,q2,qd1,qd2,y1,y2,yd1,yd2,e1,e2,u1,u2,
/// tau1,tau2,theta1,…,thetaN,yt1,yt2,sat1,sat2,frame` (`yt` is the true projection at t,
/// `y` the received frame; `sat1`, `sat2`, `frame` are 0/1 flags, appended last so that
/// readers of the older columns keep working). Units: README, section "run.csv".
pub fn csv_header(n_theta: usize) -> String {
    let mut h = String::from("t,q1,q2,qd1,qd2,y1,y2,yd1,yd2,e1,e2,u1,u2,tau1,tau2");
    for i in 1..=n_theta {
        h.push_str(&format!(",theta{i}"));
    }
    h.push_str(",yt1,yt2,sat1,sat2,frame");
    h
}

/// Streams every `decimation`-th step as a CSV row: floats in shortest round-trip form,
/// byte-identical to `{}` ([`crate::shortest`]), flags as `0`/`1`; each row is built in
/// one reused buffer and written with one `write_all` (no allocation per step).
pub struct CsvRecorder<W: Write> {
    out: W,
    decimation: u64,
    seen: u64,
    header_written: bool,
    n_theta: usize,
    row: Vec<u8>,
}

impl<W: Write> CsvRecorder<W> {
    /// A recorder writing to `out`.
    pub fn new(out: W, n_theta: usize, decimation: u32) -> Self {
        Self {
            out,
            decimation: u64::from(decimation.max(1)),
            seen: 0,
            header_written: false,
            n_theta,
            row: Vec::with_capacity(1024),
        }
    }

    fn write_header(&mut self) -> io::Result<()> {
        self.header_written = true;
        writeln!(self.out, "{}", csv_header(self.n_theta))
    }

    /// Writes the header if no row came, flushes and returns the writer.
    pub fn finish(mut self) -> io::Result<W> {
        if !self.header_written {
            self.write_header()?;
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

/// Appends `x` and a comma.
#[inline]
fn field(row: &mut Vec<u8>, x: f64) {
    crate::shortest::push(row, x);
    row.push(b',');
}

impl<W: Write> Recorder for CsvRecorder<W> {
    fn record(&mut self, s: &StepRecord) -> io::Result<()> {
        if !self.header_written {
            self.write_header()?;
        }
        if self.seen.is_multiple_of(self.decimation) {
            let row = &mut self.row;
            row.clear();
            field(row, s.t);
            for pair in [s.q, s.qd, s.y, s.y_d, s.e, s.u, s.tau] {
                field(row, pair[0]);
                field(row, pair[1]);
            }
            for th in s.theta() {
                field(row, *th);
            }
            field(row, s.y_true[0]);
            field(row, s.y_true[1]);
            let flag = |b: bool| if b { b'1' } else { b'0' };
            row.extend_from_slice(&[
                flag(s.saturated[0]),
                b',',
                flag(s.saturated[1]),
                b',',
                flag(s.new_frame),
                b'\n',
            ]);
            self.out.write_all(row)?;
        }
        self.seen += 1;
        Ok(())
    }
}

/// Whether a run reached its end (`status` in summary.json: `"ok"` or `"failed"`).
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
    /// `"ok"` or `"failed"`.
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
    /// Wall-clock time of the run, s (the only non-deterministic field).
    pub wall_time: f64,
    /// The task verdict (reached, settled, saturation, chatter, drift, timing, finished)
    /// and the settling time ([`Verdict::settling_time`](crate::Verdict::settling_time)).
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

    /// Writes the summary as pretty JSON to `path`, atomically.
    pub fn write_json(&self, path: &Path) -> io::Result<()> {
        let json = serde_json::to_string_pretty(self).map_err(io::Error::other)?;
        crate::write_atomic(path, format!("{json}\n").as_bytes())
    }
}

/// Accumulates the figures of merit and the verdict step by step (constant memory): what
/// [`crate::run`] returns, and what `amca drive` computes from a robot's records.
#[derive(Debug, Clone)]
pub struct SummaryAccumulator {
    t_f: f64,
    target: [f64; 2],
    steps: u64,
    last: Option<StepRecord>,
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
            max_abs_error: [0.0; 2],
            max_abs_error_after_tf: [0.0; 2],
            sum_sq: 0.0,
            max_abs_volts: [0.0; 2],
            saturated_steps: 0,
            verdict: None,
        }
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
        self.last = Some(*s);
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
            final_abs_error: last.map_or([f64::NAN; 2], |l| [l.e[0].abs(), l.e[1].abs()]),
            rms_error: (self.sum_sq / n).sqrt(),
            max_abs_error_after_tf: self.max_abs_error_after_tf,
            final_position_error: last.map_or([f64::NAN; 2], |l| {
                [
                    (l.y_true[0] - self.target[0]).abs(),
                    (l.y_true[1] - self.target[1]).abs(),
                ]
            }),
            max_abs_volts: self.max_abs_volts,
            saturated_fraction: self.saturated_steps as f64 / n,
            final_theta_hat: last.map_or_else(Vec::new, |l| l.theta().to_vec()),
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
