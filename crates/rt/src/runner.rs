//! The fixed-period loop: absolute deadlines, safety checks, the law, the command.

use crate::hardware::{FaultCounters, Hardware};
use crate::os::{RealtimeSetup, make_normal, make_realtime};
use crate::timing::{Histogram, Timing};
use nalgebra::Vector2;
use scenario::DynServo;
use scenario::RuntimeSection;
use serde::{Deserialize, Serialize};
use sim::{StepRecord, ThetaHat};
use std::time::{Duration, Instant};

/// Most control steps a run records (10 min at 1 kHz, ~150 MB; the record buffer is
/// allocated, and locked with mlockall, before the loop). A longer run ends there.
pub const MAX_RECORDED_STEPS: u64 = 600_000;

/// Why the runner stopped early (summary.json `safety_stop.cause`, kebab-case).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopCause {
    /// No first reading within `connect_timeout`.
    NoConnection,
    /// No new joint reading for `hardware_timeout_periods` control periods.
    HardwareWatchdog,
    /// The delivered frame is older than `camera_timeout_frames` camera periods.
    CameraWatchdog,
    /// q outside [q_min, q_max].
    JointPosition,
    /// |q̇| above `max_joint_speed`.
    JointSpeed,
    /// |sin q₂| below `min_abs_sin_q2`.
    Singularity,
    /// |V| above `max_volts` (or not finite).
    VoltageLimit,
    /// |ΔV|/h above `max_slew`.
    SlewLimit,
    /// The law refused (e.g. a singular model matrix).
    LawError,
    /// The hardware reported a fault.
    HardwareFault,
}

/// A safety stop: why, when (robot time and control step) and the values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafetyStop {
    /// The cause.
    pub cause: StopCause,
    /// Robot time of the step that stopped, s.
    pub t: f64,
    /// Control step (k of start + k h) that stopped.
    pub step: u64,
    /// What was seen.
    pub detail: String,
}

/// Everything a run produced.
#[derive(Debug)]
pub struct RunReport {
    /// One record per control step (as `amca run` writes them; the truth columns y_true
    /// and τ are NaN: the controller does not see them).
    pub records: Vec<StepRecord>,
    /// Why it stopped early, if it did.
    pub stop: Option<SafetyStop>,
    /// Timing statistics.
    pub timing: Timing,
    /// What the OS granted.
    pub realtime: RealtimeSetup,
    /// The transport's counters at the end.
    pub faults: FaultCounters,
    /// Control step of the last new joint reading.
    pub last_fresh_step: u64,
    /// The last command written, V (zero after a stop: the safe hold).
    pub last_volts: [f64; 2],
    /// θ̂ at the end.
    pub final_theta_hat: Vec<f64>,
}

/// The runner: a law called at a fixed period on absolute deadlines, with the limits of
/// [`RuntimeSection`].
#[derive(Debug, Clone)]
pub struct Runner {
    config: RuntimeSection,
    period: f64,
    duration: f64,
    frame_period: f64,
    latency_frames: u32,
    v_max: f64,
}

/// Sleeps until `deadline`, the last `spin` busy-waiting.
#[inline]
pub fn sleep_until(deadline: Instant, spin: Duration) {
    let now = Instant::now();
    if deadline > now + spin {
        std::thread::sleep(deadline - now - spin);
    }
    while Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

impl Runner {
    /// A runner for `scenario` (period, camera rate and latency, v_max) over `duration` s.
    pub fn new(config: RuntimeSection, scenario: &scenario::Scenario, duration: f64) -> Self {
        Self {
            v_max: config.max_volts.unwrap_or(scenario.v_max()),
            config,
            period: scenario.period(),
            duration,
            frame_period: 1.0 / scenario.frame_rate(),
            latency_frames: scenario.latency_frames(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &RuntimeSection {
        &self.config
    }

    fn check_joints(&self, q: &[f64; 2], qd: &[f64; 2]) -> Option<(StopCause, String)> {
        let c = &self.config;
        for i in 0..2 {
            if !(q[i] >= c.q_min[i] && q[i] <= c.q_max[i]) {
                return Some((
                    StopCause::JointPosition,
                    format!(
                        "q{} = {} rad outside [{}, {}]",
                        i + 1,
                        q[i],
                        c.q_min[i],
                        c.q_max[i]
                    ),
                ));
            }
            if qd[i].is_nan() || qd[i].abs() > c.max_joint_speed {
                return Some((
                    StopCause::JointSpeed,
                    format!(
                        "|qd{}| = {} rad/s above {}",
                        i + 1,
                        qd[i].abs(),
                        c.max_joint_speed
                    ),
                ));
            }
        }
        let s = q[1].sin().abs();
        if s < c.min_abs_sin_q2 {
            return Some((
                StopCause::Singularity,
                format!("|sin q2| = {s} below {}", c.min_abs_sin_q2),
            ));
        }
        None
    }

    /// Runs the loop until the duration (robot time) is reached or a safety stop. Makes
    /// the calling thread real-time for the run (when allowed) and normal again after.
    pub fn run<H: Hardware>(&self, hw: &mut H, servo: &mut dyn DynServo) -> RunReport {
        let c = &self.config;
        let h = self.period;
        let period = Duration::from_secs_f64(h);
        let spin = Duration::from_micros(c.spin_us);
        let steps = ((self.duration / h).ceil() as u64).min(MAX_RECORDED_STEPS);
        let mut records = Vec::with_capacity(usize::try_from(steps).unwrap_or(0) + 2);
        let (mut jitter, mut period_jitter, mut law_time, mut io_time) = (
            Histogram::new(),
            Histogram::new(),
            Histogram::new(),
            Histogram::new(),
        );
        let mut last_wake: Option<(u64, Instant)> = None;
        let mut misses = 0u64;
        let realtime = make_realtime(c.realtime, c.priority, c.cpu);
        let mut stop: Option<SafetyStop> = None;
        let mut last_volts = [0.0; 2];
        let mut k_fresh = 0u64;
        let mut fresh_at = Instant::now();
        let mut k = 0u64;
        // Connect: poll until the first reading; the deadlines start a quarter period
        // after it, so a robot ticking at the same rate is read a quarter period old.
        let connect_deadline = Instant::now() + Duration::from_secs_f64(c.connect_timeout);
        let start = loop {
            match hw.poll() {
                Ok(true) if hw.joints().is_some() && hw.camera().is_some() => {
                    break Some(Instant::now() + period / 4);
                }
                Ok(_) => {}
                Err(e) => {
                    stop = Some(SafetyStop {
                        cause: StopCause::HardwareFault,
                        t: 0.0,
                        step: 0,
                        detail: e.0,
                    });
                    break None;
                }
            }
            if Instant::now() > connect_deadline {
                stop = Some(SafetyStop {
                    cause: StopCause::NoConnection,
                    t: 0.0,
                    step: 0,
                    detail: format!("no reading from the robot within {} s", c.connect_timeout),
                });
                break None;
            }
            std::thread::sleep(Duration::from_micros(50));
        };
        let mut last_frame = u64::MAX;
        let mut prev_cmd: Option<[f64; 2]> = None;
        if let Some(start) = start {
            loop {
                let deadline = start + period.mul_f64(k as f64);
                sleep_until(deadline, spin);
                let woke = Instant::now();
                jitter.add(woke - deadline);
                if let Some((k_prev, w)) = last_wake
                    && k_prev + 1 == k
                {
                    let dt = woke - w;
                    period_jitter.add(dt.abs_diff(period));
                }
                last_wake = Some((k, woke));
                let polled = hw.poll();
                let after_poll = Instant::now();
                let mut io = after_poll - woke;
                let halt = |cause, t, detail: String| SafetyStop {
                    cause,
                    t,
                    step: k,
                    detail,
                };
                match polled {
                    Ok(true) => {
                        k_fresh = k;
                        fresh_at = after_poll;
                    }
                    Ok(false) => {}
                    Err(e) => {
                        stop = Some(halt(StopCause::HardwareFault, f64::NAN, e.0));
                        break;
                    }
                }
                let (Some(j), Some(f)) = (hw.joints(), hw.camera()) else {
                    stop = Some(halt(
                        StopCause::HardwareFault,
                        f64::NAN,
                        "no reading".into(),
                    ));
                    break;
                };
                // Control periods since the last new reading, by the clock (not by deadline
                // indices: a runner that woke late and skipped deadlines has drained what
                // came meanwhile, and must not blame the robot for it).
                let since = ((after_poll - fresh_at).as_secs_f64() / h).floor() as u64;
                // Robot time of this step: the reading's, advanced by the periods since.
                let t = j.t + since as f64 * h;
                if since > c.hardware_timeout_periods {
                    stop = Some(halt(
                        StopCause::HardwareWatchdog,
                        t,
                        format!(
                            "no new joint reading for {} control periods (limit {})",
                            since, c.hardware_timeout_periods
                        ),
                    ));
                    break;
                }
                if t >= self.duration - 1e-9 || records.len() as u64 >= MAX_RECORDED_STEPS {
                    break;
                }
                if let Some((cause, detail)) = self.check_joints(&j.q, &j.qd) {
                    stop = Some(halt(cause, t, detail));
                    break;
                }
                let age = j.t - f.capture_time;
                let max_age =
                    (c.camera_timeout_frames + f64::from(self.latency_frames)) * self.frame_period;
                if age > max_age {
                    stop = Some(halt(
                        StopCause::CameraWatchdog,
                        t,
                        format!(
                            "frame {} is {:.1} ms old (limit {:.1} ms)",
                            f.number,
                            age * 1e3,
                            max_age * 1e3
                        ),
                    ));
                    break;
                }
                let m = amca::Measurement {
                    t,
                    q: Vector2::from(j.q),
                    qd: Vector2::from(j.qd),
                    y: Vector2::from(f.y),
                    frame_time: f.capture_time,
                };
                let theta_hat = ThetaHat::from_slice(servo.parameters());
                let law_start = Instant::now();
                let out = servo.step(&m, &mut |_, _| {});
                law_time.add(law_start.elapsed());
                let cmd = match out {
                    Ok(cmd) => cmd,
                    Err(e) => {
                        stop = Some(halt(StopCause::LawError, t, e.to_string()));
                        break;
                    }
                };
                let v = [cmd.volts[0], cmd.volts[1]];
                if !v.iter().all(|x| x.is_finite() && x.abs() <= self.v_max) {
                    stop = Some(halt(
                        StopCause::VoltageLimit,
                        t,
                        format!("V = {v:?} beyond ±{} V", self.v_max),
                    ));
                    break;
                }
                if let Some(p) = prev_cmd {
                    let slew = (v[0] - p[0]).abs().max((v[1] - p[1]).abs()) / h;
                    if slew > c.max_slew {
                        stop = Some(halt(
                            StopCause::SlewLimit,
                            t,
                            format!("|dV/dt| = {slew:.1} V/s above {}", c.max_slew),
                        ));
                        break;
                    }
                }
                prev_cmd = Some(v);
                let write_start = Instant::now();
                let written = hw.write_volts(v);
                let done = Instant::now();
                io += done - write_start;
                io_time.add(io);
                if let Err(e) = written {
                    stop = Some(halt(StopCause::HardwareFault, t, e.0));
                    break;
                }
                last_volts = v;
                let r = cmd.reference;
                records.push(StepRecord {
                    t,
                    q: j.q,
                    qd: j.qd,
                    y: f.y,
                    y_d: [r.y_d[0], r.y_d[1]],
                    e: [f.y[0] - r.y_d[0], f.y[1] - r.y_d[1]],
                    u: v,
                    saturated: cmd.saturated,
                    theta_hat,
                    new_frame: f.number != last_frame,
                    ..StepRecord::without_truth()
                });
                last_frame = f.number;
                // Next deadline; deadlines already passed are skipped (and counted), the
                // grid start + k h is kept.
                k += 1;
                if done > start + period.mul_f64(k as f64) {
                    misses += 1;
                    while done > start + period.mul_f64(k as f64) {
                        k += 1;
                        misses += 1;
                    }
                }
            }
        }
        // The safe hold: zero volts, then close the session.
        if hw.write_volts([0.0; 2]).is_ok() {
            last_volts = [0.0; 2];
        }
        hw.close();
        if c.realtime {
            make_normal();
        }
        RunReport {
            records,
            stop,
            timing: Timing {
                period_us: h * 1e6,
                jitter: jitter.stats(),
                period_jitter: period_jitter.stats(),
                deadline_misses: misses,
                law: law_time.stats(),
                io: io_time.stats(),
            },
            realtime,
            faults: hw.faults(),
            last_fresh_step: k_fresh,
            last_volts,
            final_theta_hat: servo.parameters().to_vec(),
        }
    }
}
