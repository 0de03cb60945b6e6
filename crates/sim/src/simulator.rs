//! The closed loop of spec 2.2: camera frames on their own clock, the controller at h, the
//! plant integrated under a held command.

use crate::SimError;
use crate::camera::{CameraClock, FramePipeline, TrueImage};
use crate::laws::{LawInLoop, Truth};
use crate::plant::JointState;
use crate::record::{Recorder, StepRecord, Summary, SummaryAccumulator};
use crate::scenario::Scenario;
use amca::{Measurement, Task};
use std::time::Instant;
use trajectory::Quintic;

/// A closed-loop simulation in progress: step it, or run it to the end.
///
/// The order at each control instant t_k = k h is the spec's (section 2.2): read q, q̇; take
/// a frame if one is due (the camera sees the true plant, its pipeline measures the
/// feature, and it is delivered after the configured latency); evaluate the reference;
/// step the law; integrate the plant over [t_k, t_k + h] with the command held. The law is
/// the scenario's, behind one virtual call per control step.
#[derive(Debug)]
pub struct Simulation<'a> {
    sc: &'a Scenario,
    k: u64,
    x: JointState,
    law: Box<dyn LawInLoop>,
    task: Task,
    camera: CameraClock,
    /// The true parameters in the law's parameterisation.
    true_theta: Vec<f64>,
    /// The record of the last step (reused: no copy per step).
    record: StepRecord,
}

impl<'a> Simulation<'a> {
    /// A simulation at t = 0 with the scenario's initial state and camera pipeline.
    pub fn new(sc: &'a Scenario) -> Result<Self, SimError> {
        Self::with_pipeline(sc, sc.frame_pipeline()?)
    }

    /// A simulation at t = 0 whose frames are measured by `pipeline` (on the scenario's
    /// camera clock: its rate and latency) instead of the scenario's own: a seam for other
    /// cameras, and for observing the frames (`amca render` wraps the scenario's).
    pub fn with_pipeline(
        sc: &'a Scenario,
        pipeline: Box<dyn FramePipeline>,
    ) -> Result<Self, SimError> {
        Ok(Self {
            sc,
            k: 0,
            x: JointState {
                q: sc.q0(),
                qd: sc.qd0(),
            },
            law: sc.law_in_loop()?,
            task: Task::new(sc.target(), sc.t_f()),
            camera: sc.camera_clock_with(pipeline),
            true_theta: sc.true_parameters(),
            record: StepRecord::default(),
        })
    }

    /// The time of the next control instant, t_k = k h (from the integer k, never
    /// accumulated).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.sc.period()
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.k
    }

    /// Whether the scenario's duration is reached.
    pub fn is_done(&self) -> bool {
        self.k >= self.sc.steps()
    }

    /// The true joint state (q, q̇).
    pub fn state(&self) -> JointState {
        self.x
    }

    /// The desired path (known after the first step).
    pub fn path(&self) -> Option<&Quintic<2>> {
        self.task.path()
    }

    /// One control step at t_k; returns what happened at t_k. After an error the
    /// simulation must not be stepped again.
    pub fn step(&mut self) -> Result<&StepRecord, SimError> {
        let sc = self.sc;
        let h = sc.period();
        let t = self.time();
        let (q, qd) = (self.x.q, self.x.qd);
        // 1. Read q, q̇; take a frame if due (frame n at the first t_k ≥ n/f − 1e-9).
        let new_frame = self.camera.due(t);
        // The true projection at t_k: the camera's frame (when due) and the record.
        let geometry = sc.geometry();
        // One set of sines and cosines of the true q for the step: the projection, the
        // frame's image velocity and the law's truth.
        let trig = robot_model::Trig::new(&q);
        let y_true = sc
            .camera()
            .project(&geometry.forward_kinematics_trig(&trig));
        if new_frame {
            if !sc.camera().contains(&y_true) {
                return Err(SimError::LeftFieldOfView {
                    t,
                    y: [y_true[0], y_true[1]],
                });
            }
            let truth = TrueImage {
                y: y_true,
                y_dot: sc
                    .camera()
                    .scaling
                    .image_velocity(&(geometry.jacobian_trig(&trig) * qd)),
            };
            self.camera.capture(t, &truth)?;
        }
        let (frame_time, y) = self.camera.delivered();
        let res = sc.encoder_resolution();
        let q_meas = if res > 0.0 {
            q.map(|v| (v / res).round() * res)
        } else {
            q
        };
        // 2. The reference; the path starts at the first frame the controller receives.
        let reference = self.task.reference(t, &y)?;
        // 3.–4. The law.
        let m = Measurement {
            t,
            q: q_meas,
            qd,
            y,
            frame_time,
        };
        let truth = Truth {
            plant: sc.plant(),
            t,
            x: self.x,
            trig,
            theta: &self.true_theta,
        };
        self.record = StepRecord {
            t,
            q: [q[0], q[1]],
            qd: [qd[0], qd[1]],
            y: [y[0], y[1]],
            y_true: [y_true[0], y_true[1]],
            y_d: [reference.y_d[0], reference.y_d[1]],
            e: [y[0] - reference.y_d[0], y[1] - reference.y_d[1]],
            new_frame,
            // u, sat, τ, θ̂ and the analysis columns: the law's part, filled by the law
            ..StepRecord::default()
        };
        let cmd = self.law.command(&m, &reference, &truth, &mut self.record)?;
        // 5. The plant over [t_k, t_k + h] with V held.
        let path = self.task.path().copied().ok_or(SimError::Unsupported {
            what: "the desired path was not started",
        })?;
        self.law.integrate(
            sc.plant(),
            &mut self.x,
            &cmd,
            &m,
            &path,
            t,
            h,
            sc.substeps(),
            sc.scheme(),
        )?;
        self.k += 1;
        let t_next = self.time();
        let (q, qd) = (self.x.q, self.x.qd);
        if !(q.iter().chain(qd.iter()).all(|v| v.is_finite())) {
            return Err(SimError::NonFiniteState {
                t: t_next,
                q: [q[0], q[1]],
                qd: [qd[0], qd[1]],
            });
        }
        let limit = sc.max_joint_speed();
        for i in 0..2 {
            if qd[i].abs() > limit {
                return Err(SimError::JointSpeed {
                    t: t_next,
                    joint: i + 1,
                    speed: qd[i].abs(),
                    limit,
                });
            }
        }
        Ok(&self.record)
    }

    /// Steps until t ≥ `t_end` or the scenario's end, passing each record to `rec`.
    pub fn run_until(&mut self, t_end: f64, rec: &mut impl Recorder) -> Result<(), RunError> {
        while !self.is_done() && self.time() < t_end - 1e-12 {
            let r = self.step()?;
            rec.record(r)?;
        }
        Ok(())
    }
}

/// Why [`Simulation::run_until`] stopped early.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation diverged or the controller refused.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The recorder could not write.
    #[error("recording failed: {0}")]
    Io(#[from] std::io::Error),
}

/// The outcome of a whole run: the summary always, the error if it stopped early (the
/// recorder has everything up to it).
#[derive(Debug)]
pub struct RunOutcome {
    /// Figures of merit of what was simulated.
    pub summary: Summary,
    /// Why the run stopped early, if it did.
    pub error: Option<RunError>,
}

impl RunOutcome {
    /// Whether the run reached its end.
    pub fn is_ok(&self) -> bool {
        self.error.is_none()
    }
}

/// Runs a scenario from t = 0 to its duration, feeding every step to `rec` and to the
/// summary; a divergence stops the run with an error naming the time and cause, keeping
/// everything recorded so far.
pub fn run(sc: &Scenario, rec: &mut impl Recorder) -> RunOutcome {
    run_with_progress(sc, rec, |_, _| {})
}

/// [`run`], calling `progress(steps_done, steps_total)` every 1000 steps (for a progress
/// bar).
pub fn run_with_progress(
    sc: &Scenario,
    rec: &mut impl Recorder,
    progress: impl FnMut(u64, u64),
) -> RunOutcome {
    run_logged(sc, rec, progress, None)
}

/// [`run_with_progress`], logging the camera's frames into `log` when given.
pub fn run_logged(
    sc: &Scenario,
    rec: &mut impl Recorder,
    mut progress: impl FnMut(u64, u64),
    log: Option<&crate::FrameLog>,
) -> RunOutcome {
    let start = Instant::now();
    let target = sc.target();
    let mut acc = SummaryAccumulator::new(sc.t_f(), [target[0], target[1]])
        .with_verdict(*sc.verdict_criteria(), sc.verdict_context());
    let mut error = None;
    let sim = sc.frame_pipeline().and_then(|p| {
        let p = match log {
            Some(log) => log.wrap(p),
            None => p,
        };
        Simulation::with_pipeline(sc, p)
    });
    match sim {
        Ok(mut sim) => {
            while !sim.is_done() {
                match sim.step() {
                    Ok(r) => {
                        acc.add(r);
                        if let Err(e) = rec.record(r) {
                            error = Some(RunError::Io(e));
                            break;
                        }
                        if sim.steps_taken() % 1000 == 0 {
                            progress(sim.steps_taken(), sc.steps());
                        }
                    }
                    Err(e) => {
                        error = Some(RunError::Sim(e));
                        break;
                    }
                }
            }
        }
        Err(e) => error = Some(RunError::Sim(e)),
    }
    let sim_err = match &error {
        Some(RunError::Sim(e)) => Some((e.to_string(), e.cause(), e.time())),
        _ => None,
    };
    let summary = acc.finish(
        sc.period(),
        sc.true_parameters(),
        sim_err,
        start.elapsed().as_secs_f64(),
    );
    RunOutcome { summary, error }
}
