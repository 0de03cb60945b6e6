//! The runner's core, without I/O: the safety limits, the watchdogs and the deadline
//! bookkeeping as pure steps from (now, what the hardware said) to (a command or an end).
//! [`crate::Runner`] drives it from a thin loop over a [`crate::Clock`]; tests drive the same
//! loop on a virtual clock, so every limit and watchdog is checked exactly.
//!
//! One control step k, at the deadline start + k h:
//!
//! 1. [`Core::observe`] (after the hardware was polled): the hardware watchdog (control
//!    periods since the last new joint reading, by the clock), the end of the run, the joint
//!    position, speed and singularity limits, the camera watchdog; gives the law's
//!    [`amca::Measurement`] or the end;
//! 2. the law (called by the loop, which times it);
//! 3. [`Core::command`]: the voltage and slew limits on the law's output;
//! 4. [`Core::written`] (after the command was written): the step's record, and the next
//!    deadline (deadlines already passed are skipped and counted as misses).

use crate::hardware::{Frame, HardwareError, Joints};
use nalgebra::Vector2;
use scenario::{RuntimeSection, ServoCommand};
use serde::{Deserialize, Serialize};
use sim::{StepRecord, ThetaHat};
use std::time::Duration;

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
    /// |q̇| above `runtime.stop_joint_speed`.
    JointSpeed,
    /// |sin q₂| below `min_abs_sin_q2`.
    Singularity,
    /// |V| above `max_volts` (or not finite).
    VoltageLimit,
    /// |ΔV|/h above `max_slew`.
    SlewLimit,
    /// The law refused (e.g. a singular model matrix).
    LawError,
    /// The hardware reported a fault (or the robot stopped on its own).
    HardwareFault,
    /// SIGINT, SIGTERM or SIGHUP (`amca drive`): zero volts, the session stopped, the
    /// record committed.
    Signal,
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

/// How often the connect phase polls, on the loop's clock.
pub const CONNECT_POLL: Duration = Duration::from_micros(50);

/// What the connect phase says after a poll.
#[derive(Debug, Clone, PartialEq)]
pub enum Connect {
    /// Not yet: poll again at this time.
    PollAt(Duration),
    /// The first reading came: the control steps start at [`Core::deadline`].
    Started,
    /// Give up.
    Stop(SafetyStop),
}

/// What [`Core::observe`] says.
#[derive(Debug, Clone, PartialEq)]
pub enum Observed {
    /// Call the law with this measurement.
    Law(Step),
    /// The run's duration is reached (or the record is full): end without a stop.
    Done,
    /// A limit or watchdog stopped the run.
    Stop(SafetyStop),
}

/// The step in progress: what the law sees and what the record keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// The law's input.
    pub measurement: amca::Measurement,
    joints: Joints,
    frame: Frame,
}

/// The runner's state between steps (a value: the loop owns it).
#[derive(Debug, Clone)]
pub struct Core {
    config: RuntimeSection,
    h: f64,
    period: Duration,
    duration: f64,
    frame_period: f64,
    latency_frames: u32,
    v_max: f64,
    connect_deadline: Duration,
    start: Duration,
    k: u64,
    fresh_at: Duration,
    k_fresh: u64,
    last_frame: u64,
    prev_cmd: Option<[f64; 2]>,
    misses: u64,
    steps: u64,
    last_volts: [f64; 2],
}

impl Core {
    /// A core for a run of `duration` s (robot time) at period `h`, camera period
    /// `frame_period` delivered `latency_frames` late, commands within ±`v_max`; `now` is the
    /// clock at the start of the connect phase.
    pub fn new(
        config: RuntimeSection,
        h: f64,
        duration: f64,
        frame_period: f64,
        latency_frames: u32,
        v_max: f64,
        now: Duration,
    ) -> Self {
        Self {
            connect_deadline: now + Duration::from_secs_f64(config.connect_timeout),
            config,
            h,
            period: Duration::from_secs_f64(h),
            duration,
            frame_period,
            latency_frames,
            v_max,
            start: now,
            k: 0,
            fresh_at: now,
            k_fresh: 0,
            last_frame: u64::MAX,
            prev_cmd: None,
            misses: 0,
            steps: 0,
            last_volts: [0.0; 2],
        }
    }

    /// Control steps the run may take (the duration, bounded by [`MAX_RECORDED_STEPS`]).
    pub fn max_steps(&self) -> u64 {
        ((self.duration / self.h).ceil() as u64).min(MAX_RECORDED_STEPS)
    }

    /// The connect phase: after a poll at `now` (`ready`: joints and a frame are there).
    pub fn connecting(
        &mut self,
        now: Duration,
        polled: Result<bool, HardwareError>,
        ready: bool,
        signal: Option<i32>,
    ) -> Connect {
        let stop = |cause, detail| {
            Connect::Stop(SafetyStop {
                cause,
                t: 0.0,
                step: 0,
                detail,
            })
        };
        if let Some(s) = signal {
            return stop(StopCause::Signal, signal_detail(s));
        }
        match polled {
            Err(e) => return stop(StopCause::HardwareFault, e.0),
            Ok(true) if ready => {
                // The deadlines start a quarter period after the first reading, so a robot
                // ticking at the same rate is read a quarter period old.
                self.start = now + self.period / 4;
                self.fresh_at = now;
                return Connect::Started;
            }
            Ok(_) => {}
        }
        if now > self.connect_deadline {
            return stop(
                StopCause::NoConnection,
                format!(
                    "no reading from the robot within {} s",
                    self.config.connect_timeout
                ),
            );
        }
        Connect::PollAt(now + CONNECT_POLL)
    }

    /// The deadline of the current step, start + k h.
    pub fn deadline(&self) -> Duration {
        self.at(self.k)
    }

    fn at(&self, k: u64) -> Duration {
        self.start + self.period.mul_f64(k as f64)
    }

    /// The current step's index k.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// Step 1: after the poll at `now`.
    pub fn observe(
        &mut self,
        now: Duration,
        polled: Result<bool, HardwareError>,
        joints: Option<Joints>,
        frame: Option<Frame>,
        signal: Option<i32>,
    ) -> Observed {
        let k = self.k;
        let halt = |cause, t, detail: String| {
            Observed::Stop(SafetyStop {
                cause,
                t,
                step: k,
                detail,
            })
        };
        match polled {
            Ok(true) => {
                self.k_fresh = k;
                self.fresh_at = now;
            }
            Ok(false) => {}
            Err(e) => return halt(StopCause::HardwareFault, f64::NAN, e.0),
        }
        let (Some(j), Some(f)) = (joints, frame) else {
            return halt(StopCause::HardwareFault, f64::NAN, "no reading".into());
        };
        let c = &self.config;
        let h = self.h;
        // Control periods since the last new reading, by the clock (not by deadline
        // indices: a loop that woke late and skipped deadlines has drained what came
        // meanwhile, and must not blame the robot for it).
        let since =
            (now.saturating_sub(self.fresh_at).as_nanos() / self.period.as_nanos().max(1)) as u64;
        // Robot time of this step: the reading's, advanced by the periods since.
        let t = j.t + since as f64 * h;
        if let Some(s) = signal {
            return halt(StopCause::Signal, t, signal_detail(s));
        }
        if since > c.hardware_timeout_periods {
            return halt(
                StopCause::HardwareWatchdog,
                t,
                format!(
                    "no new joint reading for {} control periods (limit {})",
                    since, c.hardware_timeout_periods
                ),
            );
        }
        if t >= self.duration - 1e-9 || self.steps >= MAX_RECORDED_STEPS {
            return Observed::Done;
        }
        if let Some((cause, detail)) = self.check_joints(&j.q, &j.qd) {
            return halt(cause, t, detail);
        }
        let age = j.t - f.capture_time;
        let max_age =
            (c.camera_timeout_frames + f64::from(self.latency_frames)) * self.frame_period;
        if age > max_age {
            return halt(
                StopCause::CameraWatchdog,
                t,
                format!(
                    "frame {} is {:.1} ms old (limit {:.1} ms)",
                    f.number,
                    age * 1e3,
                    max_age * 1e3
                ),
            );
        }
        Observed::Law(Step {
            measurement: amca::Measurement {
                t,
                q: Vector2::from(j.q),
                qd: Vector2::from(j.qd),
                y: Vector2::from(f.y),
                frame_time: f.capture_time,
            },
            joints: j,
            frame: f,
        })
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
            if qd[i].is_nan() || qd[i].abs() > c.stop_joint_speed {
                return Some((
                    StopCause::JointSpeed,
                    format!(
                        "|qd{}| = {} rad/s above runtime.stop_joint_speed = {}",
                        i + 1,
                        qd[i].abs(),
                        c.stop_joint_speed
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

    /// Step 3: the law's output for `step`, checked against the voltage and slew limits.
    pub fn command(
        &mut self,
        step: &Step,
        out: Result<ServoCommand, amca::Error>,
    ) -> Result<([f64; 2], ServoCommand), SafetyStop> {
        let t = step.measurement.t;
        let halt = |cause, detail| SafetyStop {
            cause,
            t,
            step: self.k,
            detail,
        };
        let cmd = match out {
            Ok(cmd) => cmd,
            Err(e) => return Err(halt(StopCause::LawError, e.to_string())),
        };
        let v = [cmd.volts[0], cmd.volts[1]];
        if !v.iter().all(|x| x.is_finite() && x.abs() <= self.v_max) {
            return Err(halt(
                StopCause::VoltageLimit,
                format!("V = {v:?} beyond ±{} V", self.v_max),
            ));
        }
        if let Some(p) = self.prev_cmd {
            let slew = (v[0] - p[0]).abs().max((v[1] - p[1]).abs()) / self.h;
            if slew > self.config.max_slew {
                return Err(halt(
                    StopCause::SlewLimit,
                    format!("|dV/dt| = {slew:.1} V/s above {}", self.config.max_slew),
                ));
            }
        }
        self.prev_cmd = Some(v);
        Ok((v, cmd))
    }

    /// Step 4: the command `v` was written at `done` (with `written`'s outcome); the record
    /// of the step, the next deadline set.
    pub fn written(
        &mut self,
        done: Duration,
        step: &Step,
        cmd: &ServoCommand,
        theta_hat: ThetaHat,
        v: [f64; 2],
        written: Result<(), HardwareError>,
    ) -> Result<StepRecord, SafetyStop> {
        if let Err(e) = written {
            return Err(SafetyStop {
                cause: StopCause::HardwareFault,
                t: step.measurement.t,
                step: self.k,
                detail: e.0,
            });
        }
        self.last_volts = v;
        let (j, f) = (&step.joints, &step.frame);
        let r = cmd.reference;
        let record = StepRecord {
            t: step.measurement.t,
            q: j.q,
            qd: j.qd,
            y: f.y,
            y_d: [r.y_d[0], r.y_d[1]],
            e: [f.y[0] - r.y_d[0], f.y[1] - r.y_d[1]],
            u: v,
            saturated: cmd.saturated,
            theta_hat,
            new_frame: f.number != self.last_frame,
            ..StepRecord::without_truth()
        };
        self.last_frame = f.number;
        self.steps += 1;
        // Next deadline; deadlines already passed are skipped (and counted), the grid
        // start + k h is kept.
        self.k += 1;
        while done > self.at(self.k) {
            self.k += 1;
            self.misses += 1;
        }
        Ok(record)
    }

    /// The safe hold was written (zero volts).
    pub fn held(&mut self) {
        self.last_volts = [0.0; 2];
    }

    /// Deadline misses so far (steps whose work ended after the next deadline, plus
    /// deadlines skipped because of them).
    pub fn misses(&self) -> u64 {
        self.misses
    }

    /// Control step of the last new joint reading.
    pub fn last_fresh_step(&self) -> u64 {
        self.k_fresh
    }

    /// The last command written, V.
    pub fn last_volts(&self) -> [f64; 2] {
        self.last_volts
    }
}

/// "SIGTERM" and the like.
fn signal_detail(s: i32) -> String {
    let name = match s {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        libc::SIGHUP => "SIGHUP",
        _ => "a signal",
    };
    format!("{name} ({s}) received: zero volts commanded, the session stopped")
}
