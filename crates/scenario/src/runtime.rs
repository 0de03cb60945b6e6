//! The `[runtime]` section: the safety limits, watchdogs and real-time setup of the runner
//! that drives a robot (`amca drive`, crate `rt`). A simulation does not read it.

use crate::report::Report;
use serde::{Deserialize, Serialize};

/// The `[runtime]` section of a scenario (every field optional; defaults below).
///
/// Every limit, when violated, makes the runner command zero volts (the safe hold), stop
/// and record the cause; `amca drive` then exits with code 5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuntimeSection {
    /// |V_i| the law may command, V (none: the scenario's `amplifier.v_max`).
    pub max_volts: Option<f64>,
    /// |V_i(t_k) − V_i(t_{k−1})| / h allowed, V/s.
    pub max_slew: f64,
    /// Lower joint position limits, rad.
    pub q_min: [f64; 2],
    /// Upper joint position limits, rad.
    pub q_max: [f64; 2],
    /// |q̇_i| above which the runner stops the robot, rad/s (a safety stop; not
    /// `limits.max_joint_speed`, the simulation's divergence guard).
    pub stop_joint_speed: f64,
    /// Camera watchdog: a frame older than this many camera periods (beyond the scenario's
    /// latency) stops the run.
    pub camera_timeout_frames: f64,
    /// Hardware watchdog: this many control periods without a new joint reading stop the run.
    pub hardware_timeout_periods: u64,
    /// The robot's own watchdog (the virtual robot, and what docs/deploy.md asks of a real
    /// arm's side): after this many control periods without a valid command the robot
    /// commands zero volts and latches the stop until a new session.
    pub robot_timeout_periods: u64,
    /// Singularity guard: |sin q₂| below this stops the run (the Jacobian loses rank at 0).
    pub min_abs_sin_q2: f64,
    /// Try SCHED_FIFO, mlockall and CPU pinning (each recorded as granted or refused).
    pub realtime: bool,
    /// SCHED_FIFO priority (1–99).
    pub priority: i32,
    /// CPU to pin the control thread to (none: the last CPU the process may use).
    pub cpu: Option<usize>,
    /// The final busy-wait before each deadline, µs (the rest is slept).
    pub spin_us: u64,
    /// How long to wait for the first state of the robot, s.
    pub connect_timeout: f64,
}

impl Default for RuntimeSection {
    fn default() -> Self {
        Self {
            max_volts: None,
            max_slew: 20_000.0,
            q_min: [-3.2, -3.2],
            q_max: [3.2, 3.2],
            stop_joint_speed: 10.0,
            camera_timeout_frames: 5.0,
            hardware_timeout_periods: 5,
            robot_timeout_periods: 5,
            min_abs_sin_q2: 0.05,
            realtime: true,
            priority: 80,
            cpu: None,
            spin_us: 150,
            connect_timeout: 2.0,
        }
    }
}

impl RuntimeSection {
    /// Checks every range under `r` (the scenario's `runtime` section): every problem,
    /// each under its field's path.
    pub(crate) fn validate(&self, r: &mut Report<'_>) {
        if let Some(v) = self.max_volts
            && !(v.is_finite() && v > 0.0)
        {
            r.bad("max_volts", format_args!("{v}: must be finite and > 0"));
        }
        for (key, v) in [
            ("max_slew", self.max_slew),
            ("stop_joint_speed", self.stop_joint_speed),
        ] {
            if v.is_nan() || v <= 0.0 {
                r.bad(key, format_args!("{v}: must be > 0 (or inf for no limit)"));
            }
        }
        for i in 0..2 {
            let (lo, hi) = (self.q_min[i], self.q_max[i]);
            if !lo.is_finite() {
                r.bad_at("q_min", i, format_args!("{lo}: must be finite"));
            }
            if !hi.is_finite() {
                r.bad_at("q_max", i, format_args!("{hi}: must be finite"));
            }
            if lo.is_finite() && hi.is_finite() && lo >= hi {
                r.bad_at(
                    "q_min",
                    i,
                    format_args!("{lo} rad: must be below q_max[{i}] = {hi} rad"),
                );
            }
        }
        let c = self.camera_timeout_frames;
        if !(c.is_finite() && c >= 1.0) {
            r.bad(
                "camera_timeout_frames",
                format_args!("{c}: must be finite and >= 1"),
            );
        }
        for (key, n) in [
            ("hardware_timeout_periods", self.hardware_timeout_periods),
            ("robot_timeout_periods", self.robot_timeout_periods),
        ] {
            if !(1..=10_000).contains(&n) {
                r.bad(key, format_args!("{n}: must be in 1..=10000"));
            }
        }
        let s = self.min_abs_sin_q2;
        if !(0.0..1.0).contains(&s) {
            r.bad("min_abs_sin_q2", format_args!("{s}: must be in [0, 1)"));
        }
        if !(1..=99).contains(&self.priority) {
            r.bad(
                "priority",
                format_args!("{}: must be in 1..=99", self.priority),
            );
        }
        if self.spin_us > 10_000 {
            r.bad(
                "spin_us",
                format_args!("{}: must be <= 10000", self.spin_us),
            );
        }
        let t = self.connect_timeout;
        if !(t.is_finite() && t > 0.0 && t <= 600.0) {
            r.bad(
                "connect_timeout",
                format_args!("{t}: must be in (0, 600] s"),
            );
        }
    }
}
