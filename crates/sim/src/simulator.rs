//! The closed loop of spec 2.2: camera frames on their own clock, the controller at h, the
//! plant integrated under a held command.

use crate::SimError;
use crate::camera::{CameraClock, FramePipeline, TrueImage};
use crate::law_loop::{LawInLoop, Truth};
use crate::plant::{JointState, Scheme, TruePlant};
use crate::record::{Recorder, StepRecord};
use crate::summary::{Summary, SummaryAccumulator};
use amca::{Measurement, Task};
use camera_model::Camera;
use nalgebra::Vector2;
use robot_model::Geometry;
use std::time::Instant;
use trajectory::{PathSpec, TaskPath};

/// What the closed loop runs besides its law and camera pipeline: the true plant and
/// camera, the clocks, the initial state, the task and the stop limit. A scenario builds it
/// (crate `scenario`); the loop knows nothing else of where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopSetup {
    /// The true plant (arm, amplifier, disturbances).
    pub plant: TruePlant,
    /// The true arm's geometry (link lengths), for the camera's projection.
    pub geometry: Geometry,
    /// The true camera.
    pub camera: Camera,
    /// The control period h, s.
    pub period: f64,
    /// Control steps of the run (its duration over h, rounded).
    pub steps: u64,
    /// RK4 (or Euler) substeps of the plant per control period.
    pub substeps: u32,
    /// The plant's scheme under a held command.
    pub scheme: Scheme,
    /// Camera frames per second.
    pub frame_rate: f64,
    /// Frames of latency between exposure and delivery.
    pub latency_frames: u32,
    /// Encoder quantum, rad (0: exact).
    pub encoder_resolution: f64,
    /// Initial joint positions, rad.
    pub q0: Vector2<f64>,
    /// Initial joint velocities, rad/s.
    pub qd0: Vector2<f64>,
    /// The desired path ([`PathSpec::start`] anchors it at the first frame received).
    pub path: PathSpec<2>,
    /// Where the path ends, px (the quintic's target y_f; the last point of waypoints and
    /// splines; a Fourier path's y_d at the run's end), for the summary and the verdict.
    pub target: Vector2<f64>,
    /// When the path ends, s (t_f of the quintic, the last point's time, one period of a
    /// Fourier path).
    pub t_f: f64,
    /// The run stops when a joint is faster, rad/s.
    pub max_joint_speed: f64,
    /// The true parameters in the law's parameterisation (for the record's truth columns
    /// and the summary's θ).
    pub true_theta: Vec<f64>,
}

/// A closed-loop simulation in progress: step it, or run it to the end.
///
/// The order at each control instant t_k = k h is the spec's (section 2.2): read q, q̇; take
/// a frame if one is due (the camera sees the true plant, its pipeline measures the
/// feature, and it is delivered after the configured latency); evaluate the reference;
/// step the law; integrate the plant over [t_k, t_k + h] with the command held. The law is
/// behind one virtual call per control step.
#[derive(Debug)]
pub struct Simulation<'a> {
    sc: &'a LoopSetup,
    k: u64,
    x: JointState,
    law: Box<dyn LawInLoop>,
    task: Task,
    camera: CameraClock,
    /// The record of the last step (reused: no copy per step).
    record: StepRecord,
}

impl<'a> Simulation<'a> {
    /// A simulation of `setup` at t = 0 with `law`, whose frames are measured by `pipeline`
    /// on the setup's camera clock (its rate and latency).
    pub fn new(
        setup: &'a LoopSetup,
        law: Box<dyn LawInLoop>,
        pipeline: Box<dyn FramePipeline>,
    ) -> Self {
        Self {
            sc: setup,
            k: 0,
            x: JointState {
                q: setup.q0,
                qd: setup.qd0,
            },
            law,
            task: Task::following(setup.path.clone()),
            camera: CameraClock::new(setup.frame_rate, setup.latency_frames, pipeline),
            record: StepRecord::default(),
        }
    }

    /// What this simulation runs.
    pub fn setup(&self) -> &'a LoopSetup {
        self.sc
    }

    /// The time of the next control instant, t_k = k h (from the integer k, never
    /// accumulated).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.sc.period
    }

    /// Control steps taken.
    pub fn steps_taken(&self) -> u64 {
        self.k
    }

    /// Whether the run's duration is reached.
    pub fn is_done(&self) -> bool {
        self.k >= self.sc.steps
    }

    /// The true joint state (q, q̇).
    pub fn state(&self) -> JointState {
        self.x
    }

    /// The desired path (known after the first step).
    pub fn path(&self) -> Option<&TaskPath<2>> {
        self.task.path()
    }

    /// One control step at t_k; returns what happened at t_k. After an error the
    /// simulation must not be stepped again.
    pub fn step(&mut self) -> Result<&StepRecord, SimError> {
        let sc = self.sc;
        let h = sc.period;
        let t = self.time();
        let (q, qd) = (self.x.q, self.x.qd);
        // 1. Read q, q̇; take a frame if due (frame n at the first t_k ≥ n/f − 1e-9).
        let new_frame = self.camera.due(t);
        // The true projection at t_k: the camera's frame (when due) and the record.
        let geometry = sc.geometry;
        // One set of sines and cosines of the true q for the step: the projection, the
        // frame's image velocity and the law's truth.
        let trig = robot_model::Trig::new(&q);
        let y_true = sc.camera.project(&geometry.forward_kinematics_trig(&trig));
        if new_frame {
            if !sc.camera.contains(&y_true) {
                return Err(SimError::LeftFieldOfView {
                    t,
                    y: [y_true[0], y_true[1]],
                });
            }
            let truth = TrueImage {
                y: y_true,
                y_dot: sc
                    .camera
                    .scaling
                    .image_velocity(&(geometry.jacobian_trig(&trig) * qd)),
            };
            self.camera.capture(t, &truth)?;
        }
        let (frame_time, y) = self.camera.delivered();
        let res = sc.encoder_resolution;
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
            plant: &sc.plant,
            t,
            x: self.x,
            trig,
            theta: &sc.true_theta,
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
        let path = self.task.path().ok_or(SimError::Unsupported {
            what: "the desired path was not started",
        })?;
        self.law.integrate(
            &sc.plant,
            &mut self.x,
            &cmd,
            &m,
            path,
            t,
            h,
            sc.substeps,
            sc.scheme,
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
        let limit = sc.max_joint_speed;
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

    /// Steps until t ≥ `t_end` or the run's end, passing each record to `rec`.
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

/// Runs a simulation from t = 0 to the end of `setup`, feeding every step to `rec` and
/// to `acc` (the summary and verdict); a divergence stops the run with an error naming the
/// time and cause, keeping everything recorded so far. `start` is the simulation as built
/// (`Err` when it could not be: the outcome then carries that error);
/// `progress(steps_done, steps_total)` is called every 1000 steps (for a progress bar).
pub fn run_loop(
    start: Result<Simulation<'_>, SimError>,
    setup: &LoopSetup,
    mut acc: SummaryAccumulator,
    rec: &mut impl Recorder,
    mut progress: impl FnMut(u64, u64),
) -> RunOutcome {
    let clock = Instant::now();
    let mut error = None;
    match start {
        Ok(mut sim) => {
            debug_assert!(
                std::ptr::eq(sim.setup(), setup),
                "the simulation of another setup"
            );
            while !sim.is_done() {
                match sim.step() {
                    Ok(r) => {
                        acc.add(r);
                        if let Err(e) = rec.record(r) {
                            error = Some(RunError::Io(e));
                            break;
                        }
                        if sim.steps_taken() % 1000 == 0 {
                            progress(sim.steps_taken(), setup.steps);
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
        setup.period,
        setup.true_theta.clone(),
        sim_err,
        clock.elapsed().as_secs_f64(),
    );
    RunOutcome { summary, error }
}
